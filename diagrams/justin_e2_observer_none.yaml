# Issue 15.1: E2 (justin_e2.yaml) on a velocity-controlled platform of 20 rad/s behind
# a 0.1 s delay (Pade), without the disturbance observer: the reference for
# justin_e2_observer.yaml.
#   wbimp run diagrams/justin_e2_observer_none.yaml --out out/e2_delay
extends: justin_e2.yaml
description: "E2 on a 20 rad/s lag platform behind 0.1 s, no disturbance observer"
platform:
  kind: lag
  lag: {bandwidth: 20.0, delay: 0.1}
