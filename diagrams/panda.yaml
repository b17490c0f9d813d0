# Franka Emika Panda from the stock panda.urdf of the example-robot-data package,
# with no edits and no wrapper file, on a planar base: pip install wbimp-drake[robots]
#   wbimp robot diagrams/panda.yaml
#   wbimp polemap diagrams/panda.yaml --out out/panda_map
description: "Panda (example-robot-data), stock URDF on a planar base"
robot:
  model: package://example-robot-data/robots/panda_description/urdf/panda.urdf
  # The arm's root link on a planar joint (x, y, yaw): a mobile Panda.
  base: {kind: planar, link: panda_link0}
  # panda_finger_joint2 <mimic>s panda_finger_joint1: locking the leader locks both
  # fingers (the parser's warning says so).
  locked_joints: ["panda_finger_joint1"]
  tcp_frame: panda_hand_tcp
  # Franka's "ready" posture. Unnamed coordinates are 0.
  posture_by_joint: {panda_joint2: -0.785, panda_joint4: -2.356, panda_joint6: 1.571,
                     panda_joint7: 0.785}
  # Torque limits: the URDF's <limit effort> (87 Nm on joints 1-4, 12 Nm on 5-7).
  joint_groups:
    arm: [panda_joint1, panda_joint2, panda_joint3, panda_joint4, panda_joint5,
          panda_joint6, panda_joint7]
# Gains as TIAGo's (diagrams/tiago.yaml), an arm of similar reach and loads:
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
  # joints 1-4, 5-7 (Nms/rad)
  joint_damping: [0.5, 0.5, 0.5, 0.5, 0.1, 0.1, 0.1]
  compensation: true
polemap:
  m_adm: {lo: 0.5, hi: 30.0, n: 21, log: true}
  d_adm: {lo: 1.0, hi: 100.0, n: 21, log: true}
simulation:
  duration: 6.0
  plot_joint: panda_joint2   # the shoulder pitch, which carries the arm's weight
