# E1 (Sect. 5, Figs. 6-8): a smooth 0.3 m forward trajectory of the right TCP.
# The paper gives no duration; 1 s is ours (the page's study of 0.5, 1 and 2 s,
# wbimp_drake/studies/reproduce/experiment_choices.py, shows why).
#   wbimp run diagrams/justin_e1.yaml --out out/e1
#   wbimp run diagrams/justin_e1.yaml --set impedance.compensation=false --out out/e1_off
# With the whole null-space stack of justin_stack.yaml, as on the robot (Sect. 4);
# without it: justin_e1_no_stack.yaml, or --set impedance.nullspace.hierarchy=single
# --set impedance.nullspace.self_collision.gain=0.
extends: justin_stack.yaml
description: "E1: 0.3 m forward TCP trajectory, with the whole null-space stack"
tcp_motion:
  displacement: [0.3, 0.0, 0.0]
  start: 0.5
  duration: 1.0
simulation:
  duration: 6.0
