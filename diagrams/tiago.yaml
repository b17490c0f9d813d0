# PAL Robotics' TIAGo from the stock tiago.urdf of the example-robot-data package,
# with no edits and no wrapper file: pip install wbimp-drake[robots]
#   wbimp robot diagrams/tiago.yaml
#   wbimp polemap diagrams/tiago.yaml --out out/tiago_map
description: "TIAGo (example-robot-data), stock URDF"
robot:
  model: package://example-robot-data/robots/tiago_description/robots/tiago.urdf
  # The URDF has no base joint: mount base_footprint on a planar joint (x, y, yaw).
  base: {kind: planar, link: base_footprint}
  # Wheels, head and the hand's fingers are not controlled: weld them.
  locked_joints: ["wheel_*", "head_*", "hand_*"]
  # Two antenna links have sub-milligram masses whose inertia fails the triangle
  # inequality; take Drake's nearest valid inertia (reported at load).
  repair_inertias: true
  tcp_frame: arm_tool_link
  # The arm's "home" posture, the torso lifted 15 cm. Unnamed coordinates are 0.
  posture_by_joint: {torso_lift_joint: 0.15, arm_1_joint: 0.2, arm_2_joint: -1.34,
                     arm_3_joint: -0.2, arm_4_joint: 1.94, arm_5_joint: -1.57,
                     arm_6_joint: 1.37, arm_7_joint: 0.0}
  # Torque limits: the URDF's <limit effort> (arm 39 / 39 / 17.9 / 17.9 / 3 / 6.6 /
  # 6.6 Nm, torso lift 2000 N), read by default.
  joint_groups:
    torso: [torso_lift_joint]
    arm: [arm_1_joint, arm_2_joint, arm_3_joint, arm_4_joint, arm_5_joint,
          arm_6_joint, arm_7_joint]
# Gains, scaled to TIAGo from Justin's Table 3:
# - the admittance keeps Table 3's values (7.5 kg, 24 kg/s per translation axis,
#   2.5 kg m^2, 8 kg m^2/s in yaw): the virtual base is what the map sweeps, and
#   the 28 kg PMB2 base is lighter than Justin's, so the same values are as gentle;
# - K_transl 500 N/m (half of Justin's): a 2 cm TCP error pulls with 10 N, about
#   6 Nm at the shoulder over TIAGo's 0.6 m reach, a sixth of its 39 Nm limit;
# - K_rot 20 Nm/rad: 0.1 rad of wrist error asks 2 Nm, under the wrist's 3 Nm limit
#   (Justin's 100 Nm/rad would saturate it);
# - null-space joint damping 20 Ns/m on the torso lift (a 7 kg column), 0.5 Nms/rad
#   on the shoulder and elbow, 0.1 on the wrist, in proportion to the link inertias;
# - xi = 0.7 as Table 3. The fastest closed-loop pole is then 71 rad/s, 0.07 of the
#   1 kHz control rate (wbimp robot diagrams/tiago.yaml), so sampling is harmless.
admittance:
  mass: [7.5, 7.5, 2.5]      # kg, kg, kg m^2
  damping: [24.0, 24.0, 8.0] # kg/s, kg/s, kg m^2/s
impedance:
  translation_axes: xyz
  rotation: true
  stiffness: [500, 500, 500, 20, 20, 20]  # N/m, Nm/rad
  damping: double_diagonalization
  damping_ratio: 0.7
  # torso lift (Ns/m), arm 1-4, arm 5-7 (Nms/rad)
  joint_damping: [20, 0.5, 0.5, 0.5, 0.5, 0.1, 0.1, 0.1]
  compensation: true
  nullspace:
    # Capsules fitted to the URDF's own collision geometry, one per link that no
    # larger one of its body contains; the pairs are the bodies not adjacent in
    # the tree (robot/collision_capsules.py). Gain 0: measured (wbimp robot lists
    # them), not avoided.
    self_collision: {from_model: true, gain: 0.0}
polemap:
  m_adm: {lo: 0.5, hi: 30.0, n: 21, log: true}
  d_adm: {lo: 1.0, hi: 100.0, n: 21, log: true}
simulation:
  duration: 6.0
  plot_joint: arm_2_joint   # the shoulder pitch, which carries the arm's weight
