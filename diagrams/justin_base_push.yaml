# Issue 15.3: someone pushes Rollin' Justin's base (30 N forward at the platform's
# origin for 1 s) while the TCP holds its pose. The admittance gets no tau_r^ext
# (the paper's Justin has no sensor for it), so the platform's velocity loop rejects
# the push: the base resists. Compare justin_base_push_observer.yaml.
#   wbimp run diagrams/justin_base_push.yaml --out out/base_push
extends: justin.yaml
description: "Base push (30 N, 1 s), no momentum observer: the base resists"
base_push:
  force: [30.0, 0.0, 0.0]
  start: 0.5
  duration: 1.0
  ramp: 0.2
simulation:
  duration: 4.0
