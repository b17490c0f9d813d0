# Rollin' Justin with the gains of Table 3 (Dietrich et al. 2016, Sect. 5): the
# built-in scenario of `--model justin`, which the experiment files extend.
#   wbimp polemap --model justin --out out/justin_map
description: "Rollin' Justin, Table 3 gains"
robot:
  model: package://wbimp_models/rollin_justin/rollin_justin.urdf
  base_joints: [base_planar]
  tcp_frame: r_gripper_tool_frame
  # base x, y, theta | torso q1..q4 | right arm q1..q7 (models/rollin_justin/README.md)
  posture: [0, 0, 0, 0, -0.3, 0.8, -0.5, -0.2, -1.45, 2.35, -1.75, -1.0, -0.3, 1.0]
  # The passive torso joint keeps the chest upright: q4 = -(q2 + q3). The reference
  # model does not give the law; this one matches the robot's upright chest.
  couplings:
    - {joint: torso4_joint, leaders: [torso2_joint, torso3_joint], ratios: [-1.0, -1.0],
       stiffness: 20000.0, damping: 300.0}
  # Torso pitch 230 Nm (Sect. 5); the others as in the reference model.
  torque_limits: {torso1_joint: 150, torso2_joint: 230, torso3_joint: 150,
                  right_arm1_joint: 150, right_arm2_joint: 150, right_arm3_joint: 150,
                  right_arm4_joint: 150, right_arm5_joint: 150, right_arm6_joint: 150,
                  right_arm7_joint: 150}
  joint_groups:
    torso: [torso1_joint, torso2_joint, torso3_joint]
    arm: [right_arm1_joint, right_arm2_joint, right_arm3_joint, right_arm4_joint,
          right_arm5_joint, right_arm6_joint, right_arm7_joint]
admittance:
  mass: [7.5, 7.5, 2.5]      # kg, kg, kg m^2 (Table 3)
  damping: [24.0, 24.0, 8.0] # kg/s, kg/s, kg m^2/s (Table 3)
impedance:
  translation_axes: xyz
  rotation: true
  stiffness: [1000, 1000, 1000, 100, 100, 100]  # K_transl N/m, K_rot Nm/rad (Table 3)
  damping: double_diagonalization
  damping_ratio: 0.7                              # xi (Table 3)
  # Null-space share of D_qq: torso q1..q3, then the arm (Nms/rad).
  joint_damping: [2, 2, 2, 1, 1, 1, 1, 1, 1, 1]
  compensation: true
  nullspace:
    torso_joints: [torso1_joint, torso2_joint, torso3_joint]
    torso_stiffness: [50, 50, 50]
    torso_damping: [20, 20, 20]
    manipulability_joints: [right_arm1_joint, right_arm2_joint, right_arm3_joint,
                            right_arm4_joint, right_arm5_joint, right_arm6_joint,
                            right_arm7_joint]
    manipulability_threshold: 0.05   # the nominal posture has 0.11
    manipulability_gain: 1000.0
    # Capsules in the bodies' frames (m): the right hand and forearm against the
    # chest and the abdomen (control/self_collision.py; the hand's capsule is on
    # right_arm7, to which the palm is welded).
    self_collision:
      capsules:
        - {name: hand, body: right_arm7, a: [0, 0.13, -0.0115], b: [0, 0.25, -0.0115], radius: 0.06}
        - {name: forearm, body: right_arm4, a: [0, 0.08, 0], b: [0, 0.33, 0], radius: 0.06}
        - {name: chest, body: torso4, a: [0.13, 0.03, -0.09], b: [0.13, 0.03, 0.09], radius: 0.12}
        - {name: abdomen, body: torso3, a: [0.03, 0, 0], b: [0.27, 0, 0], radius: 0.09}
      pairs: [[hand, chest], [hand, abdomen], [forearm, chest], [forearm, abdomen]]
      gain: 0.0                  # N/m; off here, on in justin_self_collision.yaml
      activation_distance: 0.1   # m
      damping_ratio: 0.7
polemap:
  m_adm: {lo: 0.5, hi: 30.0, n: 41, log: true}
  d_adm: {lo: 1.0, hi: 100.0, n: 41, log: true}
simulation:
  duration: 6.0
  plot_joint: torso2_joint   # Fig. 8: the first horizontal (pitch) torso axis
