# Rollin' Justin with the experiments' whole null-space stack (Sect. 4): the torso
# impedance, the self-collision avoidance of justin.yaml switched on and the
# singularity avoidance, in a strict hierarchy below the TCP impedance
# (docs/architecture.md, section 2). justin.yaml, which the maps of the paper use,
# has the avoidance off; the experiments E1-E3 extend this file. The switch is
# these two keys: hierarchy single and gain 0 turn the stack off
# (justin_e{1,2,3}_no_stack.yaml).
#   wbimp polemap diagrams/justin_stack.yaml --out out/stack_map
extends: justin.yaml
description: "Rollin' Justin, Table 3 gains, with the whole null-space stack"
impedance:
  nullspace:
    hierarchy: strict
    self_collision:
      gain: 10000.0   # N/m, as justin_self_collision.yaml
