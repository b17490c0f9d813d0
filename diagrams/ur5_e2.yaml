# E2 on UR5 (as Justin's E2, Sect. 5): a human pulls the TCP forward, then lets go.
#   wbimp run diagrams/ur5_e2.yaml --out out/ur5_e2
#   wbimp run diagrams/ur5_e2.yaml --set impedance.compensation=false --out out/ur5_e2_off
extends: ur5.yaml
description: "UR5 E2: pull at the TCP, then release"
push:
  force: [20.0, 0.0, 0.0]
  start: 0.5
  duration: 0.8
  ramp: 0.2
simulation:
  duration: 8.0
