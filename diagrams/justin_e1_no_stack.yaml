# E1 without the whole null-space stack that justin_e1.yaml runs with: no
# self-collision avoidance, and the torso impedance and the singularity avoidance
# summed and projected once into the TCP's null space (docs/architecture.md, section 2).
#   wbimp run diagrams/justin_e1_no_stack.yaml --out out/e1_no_stack
extends: justin_e1.yaml
description: "E1: 0.3 m forward TCP trajectory, without the null-space stack"
impedance:
  nullspace:
    hierarchy: single
    self_collision:
      gain: 0.0
