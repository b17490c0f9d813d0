# Platform-only study: the type (1,2) base (Rollin' Justin's four centred steerable
# wheels, docs/architecture.md, section 6) on a 1 m circle at 0.4 m/s, turning at half the rate it
# goes round, from rest (the speed ramps up over 2 s). At the default gains the
# tracking error stays within 5 mm once the wheels have converged (t >= settle).
#   wbimp run diagrams/platform_circle.yaml --out out/platform_circle
description: "Type (1,2) platform alone: 1 m circle at 0.4 m/s from rest"
study: platform
platform:
  kind: type12
base_trajectory:
  kind: circle
  radius: 1.0
  speed: 0.4
  ramp: 2.0
  yaw_ratio: 0.5
  settle: 4.0
simulation:
  duration: 12.0
