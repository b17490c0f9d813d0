# Rollin' Justin's pole maps (ideal platform, Table 3 gains and ratios) at the nominal
# posture and at two torso postures, on a coarse 15 x 15 grid, into one resumable
# HDF5 file. Posture: base x, y, theta | torso q1..q4 | right arm q1..q7; the passive
# torso q4 is set by its coupling, q4 = -(q2 + q3).
#   wbimp sweep diagrams/sweep_justin_postures.yaml --out out/sweep_justin_postures.h5
description: "Rollin' Justin: pole maps at the nominal and two torso postures"
model: justin
overrides:
  - "polemap.m_adm.n=15"
  - "polemap.d_adm.n=15"
variants:
  - []
  # Leaning forward: torso pitch q2 -0.3 -> -0.6, q3 0.8 -> 1.2.
  - ["robot.posture=[0, 0, 0, 0, -0.6, 1.2, -0.6, -0.2, -1.45, 2.35, -1.75, -1.0, -0.3, 1.0]"]
  # Upright: q2 -0.3 -> 0, q3 0.8 -> 0.4.
  - ["robot.posture=[0, 0, 0, 0, 0.0, 0.4, -0.4, -0.2, -1.45, 2.35, -1.75, -1.0, -0.3, 1.0]"]
labels: [nominal, torso_forward, torso_upright]
