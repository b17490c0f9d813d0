# E2 with the whole null-space stack of justin_stack.yaml: the self-collision
# avoidance on and the strict hierarchy (docs/architecture.md, section 2).
#   wbimp run diagrams/justin_e2_stack.yaml --out out/e2_stack
extends: justin_e2.yaml
description: "E2: the operator's hand moves the TCP about 4 cm, then lets go, with the whole null-space stack"
impedance:
  nullspace:
    hierarchy: strict
    self_collision:
      gain: 10000.0   # N/m, as justin_stack.yaml
