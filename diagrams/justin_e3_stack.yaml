# E3 with the whole null-space stack of justin_stack.yaml: the self-collision
# avoidance on and the strict hierarchy (docs/architecture.md, section 2).
#   wbimp run diagrams/justin_e3_stack.yaml --out out/e3_stack
extends: justin_e3.yaml
description: "E3: critical admittance diag(3, 3, 1), diag(21, 21, 7), with the whole null-space stack"
impedance:
  nullspace:
    hierarchy: strict
    self_collision:
      gain: 10000.0   # N/m, as justin_stack.yaml
