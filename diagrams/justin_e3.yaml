# E3 (Sect. 5, Figs. 10-11): the critical admittance, 2 % of the platform's mass,
# touched lightly at the TCP. With compensation the TCP returns in about 1.5 s;
# without it the loop is unstable.
#   wbimp run diagrams/justin_e3.yaml --out out/e3
#   wbimp run diagrams/justin_e3.yaml --set impedance.compensation=false --out out/e3_off
preset: justin
description: "E3: critical admittance diag(3, 3, 1), diag(21, 21, 7)"
admittance:
  mass: [3.0, 3.0, 1.0]
  damping: [21.0, 21.0, 7.0]
push:
  force: [20.0, 0.0, 0.0]
  start: 0.3
  duration: 0.5
  ramp: 0.15
simulation:
  duration: 5.0
