# Rollin' Justin pressing on a wall in front of its TCP: the surface 15 mm before the
# TCP's desired position, so that K = 1000 N/m (Table 3) and the wall's 2000 N/m
# come to rest at 10 N; the run starts there and strokes 0.4 m along the wall. The admittance gets the contact force's base rows
# (rest_state: reaction, docs/contact.md).
#   wbimp run diagrams/justin_wall.yaml --out out/justin_wall
#   wbimp polemap diagrams/justin_wall.yaml --environment-stiffness 300:1e5:8 --sampled --out out/justin_wall_maps
extends: justin.yaml
description: "Rollin' Justin pressing 10 N on a wall (k = 2000 N/m)"
environment:
  surface:
    point: [0.5113, -0.2037, 1.2436]
    normal: [1.0, 0.0, 0.0]
    stiffness: 2000.0
    damping: 50.0
  rest_state: reaction
  force_band: [8.0, 12.0]
# One wiping stroke along the wall, planned in the TCP's Cartesian space only: the
# base follows through the admittance.
tcp_motion:
  displacement: [0.0, 0.4, 0.0]
  start: 0.5
  duration: 3.0
simulation:
  duration: 6.0  # the verdict judges 2 s after the stroke ends (3.5 s)
polemap:
  m_adm: {lo: 0.5, hi: 20.0, n: 6, log: true}
  d_adm: {lo: 2.0, hi: 60.0, n: 6, log: true}
