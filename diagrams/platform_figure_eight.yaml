# Platform-only study: a figure eight (1.2 m x 0.6 m, heading +-0.3 rad) run forwards
# for 8 s, then backwards along the same path: the direction of motion reverses at
# t = 8 s (the mobility eta changes sign; the wheels do not turn around). The wheels
# start steered along the first motion (initial_twist_direction = (a, 2 b, c)).
#   wbimp run diagrams/platform_figure_eight.yaml --out out/platform_figure_eight
description: "Type (1,2) platform alone: figure eight there and back (reversal at 8 s)"
study: platform
platform:
  kind: type12
  type12:
    initial_twist_direction: [0.6, 0.6, 0.3]
base_trajectory:
  kind: figure_eight
  a: 0.6
  b: 0.3
  c: 0.3
  period: 8.0
  settle: 2.0
simulation:
  duration: 17.0
