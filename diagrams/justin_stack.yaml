# Rollin' Justin with the experiments' whole null-space stack (Sect. 4): the torso
# impedance, the self-collision avoidance of justin.yaml switched on and the
# singularity avoidance, in a strict hierarchy below the TCP impedance
# (docs/architecture.md, section 2). justin.yaml has the avoidance off.
#   wbimp polemap diagrams/justin_stack.yaml --out out/stack_map
#   wbimp run diagrams/justin_e1.yaml --set impedance.nullspace.self_collision.gain=10000 --set impedance.nullspace.hierarchy=strict
extends: justin.yaml
description: "Rollin' Justin, Table 3 gains, with the whole null-space stack"
impedance:
  nullspace:
    hierarchy: strict
    self_collision:
      gain: 10000.0   # N/m, as justin_self_collision.yaml
