# E1 with the whole null-space stack of justin_stack.yaml: the self-collision
# avoidance on and the strict hierarchy (docs/architecture.md, section 2).
#   wbimp run diagrams/justin_e1_stack.yaml --out out/e1_stack
extends: justin_e1.yaml
description: "E1: 0.3 m forward TCP trajectory, with the whole null-space stack"
impedance:
  nullspace:
    hierarchy: strict
    self_collision:
      gain: 10000.0   # N/m, as justin_stack.yaml
