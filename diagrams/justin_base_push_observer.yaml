# Issue 15.3: justin_base_push.yaml with the momentum observer (K_o = 20 1/s): its
# estimate of tau_r^ext drives the admittance, so the base yields to the push at
# about F / d_adm and stops when it ends.
#   wbimp run diagrams/justin_base_push_observer.yaml --out out/base_push_observer
extends: justin_base_push.yaml
description: "Base push (30 N, 1 s) with the momentum observer: the base yields"
momentum_observer:
  gain: 20.0
