# Beyond E2: the operator's hand pulls the TCP 6 cm sideways, and the base turns to
# follow (up to about 2 rad/s), so the centrifugal and Coriolis coupling C_qr rd of
# eq. (17) matters, where E1-E3 barely turn the base. The null-space tasks are off
# (case (ii) of Sect. 4.3: damping only in the null space), so that with compensation
# the storage function (24) gains nothing beyond its balance (25); uncompensated,
# C_qr rd does work on the upper body (tests/test_experiment_mutations.py).
#   wbimp run diagrams/justin_base_turn.yaml --out out/base_turn
extends: justin.yaml
description: "Base turn: the hand pulls the TCP 6 cm sideways, null-space tasks off"
impedance:
  nullspace:
    torso_joints: []
    torso_stiffness: []
    torso_damping: []
    manipulability_joints: []
    manipulability_gain: 0.0
operator_hand:
  stiffness: 4000.0   # N/m, as E2's
  damping: 100.0      # N s/m
  displacement: [0.0, 0.06, 0.0]
  start: 0.3
  move: 0.4
  hold: 0.3
simulation:
  duration: 4.0
  log_period: 0.001   # the balance integrates logged powers: 1 ms, as the controller
