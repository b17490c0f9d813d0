# E2 without the whole null-space stack that justin_e2.yaml runs with: no
# self-collision avoidance, and the torso impedance and the singularity avoidance
# summed and projected once into the TCP's null space (docs/architecture.md, section 2).
#   wbimp run diagrams/justin_e2_no_stack.yaml --out out/e2_no_stack
extends: justin_e2.yaml
description: "E2: the operator's hand moves the TCP about 4 cm, then lets go, without the null-space stack"
impedance:
  nullspace:
    hierarchy: single
    self_collision:
      gain: 0.0
