# diagrams/justin_window.yaml with Drake's compliant point contact in the plant
# (environment.contact: point, docs/contact.md): the pane a box, the wiper's pad a
# 2 cm sphere whose front point is the TCP; Hunt-Crossley with the pane's 2000 N/m
# and c = 3 s/m, which at the rest penetration of 7.5 mm (15 N) damps like
# k c delta = 45 N s/m (the SurfaceContact window's 50).
#   wbimp run diagrams/justin_window_point.yaml --out out/justin_window_point
extends: justin_window.yaml
description: "Rollin' Justin wiping a 1.6 m x 1.0 m window pane at 15 N, Drake's point contact (k = 2000 N/m)"
environment:
  contact: point
  pad_radius: 0.02
  surface:
    damping: 0.0
    dissipation: 3.0
