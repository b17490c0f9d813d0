# The operator's hand pushes the TCP toward the torso (control/operator_hand.py):
# with the self-collision avoidance (control/self_collision.py) the hand stays clear
# of the chest and the abdomen; with gain 0 it goes into them.
#   wbimp run diagrams/justin_self_collision.yaml --out out/self_collision
#   wbimp run diagrams/justin_self_collision.yaml --set impedance.nullspace.self_collision.gain=0 --out out/no_avoidance
extends: justin.yaml
description: "The operator's hand pushes the TCP toward the torso, with self-collision avoidance"
impedance:
  nullspace:
    self_collision:
      gain: 10000.0   # N/m: 1000 N at contact, against the hand's push
operator_hand:
  stiffness: 4000.0
  damping: 100.0
  displacement: [-0.25, 0.12, 0.0]   # toward the chest and the abdomen
  start: 0.3
  move: 0.5
  hold: 0.2
simulation:
  duration: 3.0
  stop_at_torque_limit: false   # the torques clip at the limits; the run goes on
