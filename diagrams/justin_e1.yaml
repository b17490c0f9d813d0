# E1 (Sect. 5, Figs. 6-8): a smooth 0.3 m forward trajectory of the right TCP.
#   wbimp run diagrams/justin_e1.yaml --out out/e1
#   wbimp run diagrams/justin_e1.yaml --set impedance.compensation=false --out out/e1_off
extends: justin.yaml
description: "E1: 0.3 m forward TCP trajectory"
tcp_motion:
  displacement: [0.3, 0.0, 0.0]
  start: 0.5
  duration: 2.0
simulation:
  duration: 6.0
