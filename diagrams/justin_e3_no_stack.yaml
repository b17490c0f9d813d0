# E3 without the whole null-space stack that justin_e3.yaml runs with: no
# self-collision avoidance, and the torso impedance and the singularity avoidance
# summed and projected once into the TCP's null space (docs/architecture.md, section 2).
#   wbimp run diagrams/justin_e3_no_stack.yaml --out out/e3_no_stack
extends: justin_e3.yaml
description: "E3: critical admittance diag(3, 3, 1), diag(21, 21, 7), without the null-space stack"
impedance:
  nullspace:
    hierarchy: single
    self_collision:
      gain: 0.0
