# E2 (Sect. 5, Fig. 9): a human pulls the TCP forward, about 4 cm off its
# equilibrium, then lets go.
#   wbimp run diagrams/justin_e2.yaml --out out/e2
preset: justin
description: "E2: pull at the TCP, then release"
push:
  force: [80.0, 0.0, 0.0]
  start: 0.5
  duration: 0.8
  ramp: 0.2
simulation:
  duration: 8.0
