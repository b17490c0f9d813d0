# Fig. 4 of Dietrich et al. (2016): the 3-DOF linear robot of Sect. 3.5 (Fig. 3,
# Table 1), mapped over the admittance parameters.
#   wbimp polemap diagrams/fig4_linear3dof.yaml --out out/fig4
description: "Fig. 4: 3-DOF linear robot, K = 1 N/m"
robot:
  model: package://wbimp_models/linear3dof/linear3dof.urdf
  base_joints: [r]
  tcp_frame: tcp
  posture: [0.0, 0.5, 0.5]
  gravity: [0.0, 0.0, -9.81]
admittance:
  mass: [1.0]
  damping: [1.0]
impedance:
  translation_axes: x
  rotation: false
  stiffness: [1.0]       # K, N/m (illegible in our copy of Table 1)
  joint_damping: [1.0, 1.0]   # D_qq, kg/s
  compensation: true
platform:
  kind: ideal
  ideal: {kp: 400.0, kd: 50.0}
polemap:
  m_adm: {lo: 0.01, hi: 10.0, n: 81, log: true}
  d_adm: {lo: 0.01, hi: 10.0, n: 81, log: true}
