# E2 on Panda (as Justin's E2, Sect. 5): a human pulls the TCP forward, then lets go.
#   wbimp run diagrams/panda_e2.yaml --out out/panda_e2
#   wbimp run diagrams/panda_e2.yaml --set impedance.compensation=false --out out/panda_e2_off
extends: panda.yaml
description: "Panda E2: pull at the TCP, then release"
push:
  force: [20.0, 0.0, 0.0]
  start: 0.5
  duration: 0.8
  ramp: 0.2
simulation:
  duration: 8.0
