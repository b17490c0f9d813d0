# Rollin' Justin wipes a window pane of 1.6 m x 1.0 m, wider than its arm reaches:
# the desired TCP meanders over the pane in four lanes, planned in the TCP's Cartesian
# space only, and the base follows through the admittance (rest_state: reaction,
# docs/contact.md). The desired TCP lies 22.5 mm behind the surface, so that K =
# 1000 N/m (Table 3) and the pane's 2000 N/m come to rest at 15 N.
#   wbimp run diagrams/justin_window.yaml --out out/justin_window
extends: justin.yaml
description: "Rollin' Justin wiping a 1.6 m x 1.0 m window pane at 15 N (k = 2000 N/m)"
environment:
  surface:
    point: [0.5038, -0.2037, 1.2436]  # the pane's centre
    normal: [1.0, 0.0, 0.0]
    stiffness: 2000.0
    damping: 50.0
    size: [1.6, 1.0]  # width along the floor, height
  rest_state: reaction
  force_band: [10.0, 20.0]
  wiping:
    lanes: 4
    wiper_radius: 0.15
    speed: 0.4
    start: 0.5
simulation:
  duration: 19.5  # the meander ends at 17.1 s; the verdict judges the 2 s after it
