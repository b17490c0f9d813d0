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
      gain: 3000.0
operator_hand:
  stiffness: 4000.0
  damping: 100.0
  displacement: [-0.1, 0.0, 0.0]
  start: 0.3
  move: 0.5
  hold: 2.5
simulation:
  duration: 3.5
  stop_at_torque_limit: false   # the torques clip at the limits; the run goes on
