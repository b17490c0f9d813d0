# E1 on UR5 (as Justin's E1, Sect. 5): a smooth 0.2 m forward trajectory of the
# TCP; the base follows through the admittance.
#   wbimp run diagrams/ur5_e1.yaml --out out/ur5_e1
#   wbimp run diagrams/ur5_e1.yaml --set impedance.compensation=false --out out/ur5_e1_off
extends: ur5.yaml
description: "UR5 E1: 0.2 m forward TCP trajectory"
tcp_motion:
  displacement: [0.2, 0.0, 0.0]
  start: 0.5
  duration: 2.0
simulation:
  duration: 6.0
