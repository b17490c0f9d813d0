# E1 on Panda (as Justin's E1, Sect. 5): a smooth 0.2 m forward trajectory of the
# TCP; the base follows through the admittance.
#   wbimp run diagrams/panda_e1.yaml --out out/panda_e1
#   wbimp run diagrams/panda_e1.yaml --set impedance.compensation=false --out out/panda_e1_off
extends: panda.yaml
description: "Panda E1: 0.2 m forward TCP trajectory"
tcp_motion:
  displacement: [0.2, 0.0, 0.0]
  start: 0.5
  duration: 2.0
simulation:
  duration: 6.0
