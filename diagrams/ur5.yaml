# Universal Robots' UR5 from the stock ur5_robot.urdf of the example-robot-data
# package, with no edits and no wrapper file, on a planar base: pip install wbimp-drake[robots]
#   wbimp robot diagrams/ur5.yaml
#   wbimp polemap diagrams/ur5.yaml --out out/ur5_map
description: "UR5 (example-robot-data), stock URDF on a planar base"
robot:
  model: package://example-robot-data/robots/ur_description/urdf/ur5_robot.urdf
  # The URDF welds base_link to a 'world' link: robot.base removes that weld and
  # mounts base_link on a planar joint (x, y, yaw) instead (the load report says so).
  base: {kind: planar, link: base_link}
  tcp_frame: tool0
  # Elbow up, the tool pointing forward and down. Unnamed coordinates are 0.
  posture_by_joint: {shoulder_lift_joint: -1.2, elbow_joint: 1.5, wrist_1_joint: -1.87,
                     wrist_2_joint: -1.57}
  # Torque limits: the URDF's <limit effort> (150 Nm on the shoulder and elbow,
  # 28 Nm on the wrist).
  joint_groups:
    arm: [shoulder_pan_joint, shoulder_lift_joint, elbow_joint, wrist_1_joint,
          wrist_2_joint, wrist_3_joint]
# Gains as TIAGo's (diagrams/tiago.yaml), an arm of similar reach:
# Table 3's admittance, K_transl 500 N/m, K_rot 20 Nm/rad, xi = 0.7.
admittance:
  mass: [7.5, 7.5, 2.5]      # kg, kg, kg m^2
  damping: [24.0, 24.0, 8.0] # kg/s, kg/s, kg m^2/s
impedance:
  translation_axes: xyz
  rotation: true
  stiffness: [500, 500, 500, 20, 20, 20]  # N/m, Nm/rad
  damping: double_diagonalization
  damping_ratio: 0.7
  # shoulder and elbow, wrist (Nms/rad)
  joint_damping: [0.5, 0.5, 0.5, 0.1, 0.1, 0.1]
  compensation: true
polemap:
  # From 1 kg: below it, sampled at 1 kHz, the compensated loop is unstable at the
  # lightest dampings (docs/bring_your_own_robot.md, "Two stock arms").
  m_adm: {lo: 1.0, hi: 30.0, n: 21, log: true}
  d_adm: {lo: 1.0, hi: 100.0, n: 21, log: true}
simulation:
  duration: 6.0
  plot_joint: shoulder_lift_joint   # carries the arm's weight
