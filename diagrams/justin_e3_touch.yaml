# E3 without compensation (Sect. 5, Fig. 11): "only slightly touching the end-effector
# immediately destabilizes the system"; the torso-pitch limit (230 Nm) was reached at
# t = 1.5 s. The operator's hand (control/operator_hand.py, as E2's) moves the TCP
# 1 cm, the most a touch is here, and lets go 0.3 s after it grips. The page's touch
# study (wbimp_drake/studies/reproduce/experiment_choices.py) runs smaller touches too,
# and the same touch at Table 3's admittance, which stays below the limit.
#   wbimp run diagrams/justin_e3_touch.yaml --set impedance.compensation=false --out out/e3_touch
extends: justin_e3.yaml
description: "E3's touch: the hand moves the TCP 1 cm for 0.3 s"
operator_hand:
  displacement: [0.01, 0.0, 0.0]
  start: 0.3
  move: 0.2
  hold: 0.1
simulation:
  duration: 6.0
