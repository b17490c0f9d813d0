# E2 on TIAGo (as Justin's E2, Sect. 5): a human pulls the TCP forward, then lets go.
#   wbimp run diagrams/tiago_e2.yaml --out out/tiago_e2
#   wbimp run diagrams/tiago_e2.yaml --set impedance.compensation=false --out out/tiago_e2_off
# At Table 3's admittance both settle (the point lies outside the unstable region of
# wbimp polemap diagrams/tiago.yaml). A light admittance inside it, 2 kg and 5 kg/s,
# diverges without compensation (arm_2_joint reaches its 39 Nm limit at 2.2 s) and
# settles with it:
#   wbimp run diagrams/tiago_e2.yaml --set "admittance.mass=[2.0, 2.0, 0.7]" \
#     --set "admittance.damping=[5.0, 5.0, 1.7]" --set impedance.compensation=false --out out/tiago_e2_light_off
extends: tiago.yaml
description: "TIAGo E2: pull at the TCP, then release"
push:
  force: [20.0, 0.0, 0.0]
  start: 0.5
  duration: 0.8
  ramp: 0.2
simulation:
  duration: 8.0
