# E2 (Sect. 5, Fig. 9): the operator grips the TCP, moves it about 4 cm off its
# equilibrium, and lets go abruptly. The hand is a stiff spring and damper to a
# hand point (control/operator_hand.py): the displacement is the hand's, the force
# is what the robot resists with.
#   wbimp run diagrams/justin_e2.yaml --out out/e2
# With the whole null-space stack of justin_stack.yaml, as on the robot (Sect. 4);
# without it: justin_e2_no_stack.yaml, or --set impedance.nullspace.hierarchy=single
# --set impedance.nullspace.self_collision.gain=0.
extends: justin_stack.yaml
description: "E2: the operator's hand moves the TCP about 4 cm, then lets go, with the whole null-space stack"
operator_hand:
  stiffness: 4000.0   # N/m: a firm grip, 4x the TCP stiffness of Table 3
  damping: 100.0      # N s/m
  displacement: [0.04, 0.0, 0.0]
  start: 0.5
  move: 0.4
  hold: 0.6
simulation:
  duration: 8.0
