# The 3-DOF linear robot of Sect. 3.5 pushed at its TCP, then released: the
# time-domain view of one point of Fig. 4. Compare
#   wbimp run diagrams/linear3dof_push.yaml --out out/push
#   wbimp run diagrams/linear3dof_push.yaml --set impedance.compensation=false --out out/push_off
description: "3-DOF linear robot, push at the TCP (m_adm = d_adm = 0.1, K = 1 N/m)"
admittance:
  mass: [0.1]
  damping: [0.1]
impedance:
  stiffness: [1.0]
push:
  force: [0.05, 0.0, 0.0]
  start: 0.5
  duration: 1.0
  ramp: 0.2
simulation:
  duration: 10.0
