# Platform-only study: a sideways step of 0.5 m from rest, with the wheels at 0
# steering (pointing forward). The singular start: the feedback linearization is
# singular at standstill, so the wheels first turn across (at a bounded rate, the
# platform creeping) and then drive; the base must come to rest at the goal.
#   wbimp run diagrams/platform_sideways_step.yaml --out out/platform_sideways_step
description: "Type (1,2) platform alone: 0.5 m sideways from rest, wheels straight"
study: platform
platform:
  kind: type12
  type12:
    initial_twist_direction: [1.0, 0.0, 0.0]  # wheels at 0 steering
base_trajectory:
  kind: point_to_point
  goal: [0.0, 0.5, 0.0]
  duration: 3.0
  start: 0.5
  settle: 2.0
simulation:
  duration: 6.0
