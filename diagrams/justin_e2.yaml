# E2 (Sect. 5, Fig. 9): a human pulls the TCP forward, about 4 cm off its
# equilibrium, then lets go.
#   wbimp run diagrams/justin_e2.yaml --out out/e2
preset: justin
description: "E2: pull at the TCP, then release"
push:
  force: [45.0, 0.0, 0.0]
  start: 0.5
  duration: 2.0
  ramp: 0.3
simulation:
  duration: 10.0
