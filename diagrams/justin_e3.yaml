# E3 (Sect. 5, Figs. 10-11): the critical admittance, 2 % of the platform's mass.
# The operator grips the TCP, pulls it 5 cm and lets go (as E2's hand,
# control/operator_hand.py, for 1 s). With compensation "the whole transient only
# takes about 1.5 s"; without it, touching the TCP destabilizes the loop, and the
# robot reached the 230 Nm torso-pitch limit within 1.5 s.
#   wbimp run diagrams/justin_e3.yaml --out out/e3
#   wbimp run diagrams/justin_e3.yaml --set impedance.compensation=false --out out/e3_off
# With the whole null-space stack of justin_stack.yaml, as on the robot (Sect. 4);
# without it: justin_e3_no_stack.yaml, or --set impedance.nullspace.hierarchy=single
# --set impedance.nullspace.self_collision.gain=0.
extends: justin_stack.yaml
description: "E3: critical admittance diag(3, 3, 1), diag(21, 21, 7), with the whole null-space stack"
admittance:
  mass: [3.0, 3.0, 1.0]
  damping: [21.0, 21.0, 7.0]
operator_hand:
  stiffness: 4000.0   # N/m, as E2's
  damping: 100.0      # N s/m
  displacement: [0.05, 0.0, 0.0]
  start: 0.3
  move: 0.5
  hold: 0.5
simulation:
  duration: 10.0
