# Issue 15.1: E2 on the delayed platform of justin_e2_observer_none.yaml, with the
# disturbance observer on the velocity command (Q-filter 2 rad/s, docs/observers.md).
# Its Pade-delay margin at Table 3 is 0.12 s against 0.24 s without it: still stable
# behind 0.1 s, with less to spare.
#   wbimp run diagrams/justin_e2_observer.yaml --out out/e2_observer
extends: justin_e2_observer_none.yaml
description: "E2 on a 20 rad/s lag platform behind 0.1 s, disturbance observer 2 rad/s"
platform:
  observer: {bandwidth: 2.0}
