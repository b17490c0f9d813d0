# Platform-only study: the platform as a pure admittance (eq. (3), tau_virt = 0)
# pushed by a constant external force tau_ext = (30 N, 15 N, 2 Nm). r_des follows
# M_adm rdd_des + D_adm rd_des = tau_ext towards the steady twist tau_ext / D_adm =
# (0.5 m/s, 0.25 m/s, 0.1 rad/s), world frame; the type (1,2) platform tracks it,
# the wheels turning from straight ahead to the push's direction first.
#   wbimp run diagrams/platform_admittance_push.yaml --out out/platform_admittance_push
description: "Type (1,2) platform alone as an admittance pushed by a constant tau_ext"
study: platform
platform:
  kind: type12
base_trajectory:
  kind: admittance
  tau_ext: [30.0, 15.0, 2.0]
  mass: [30.0, 30.0, 10.0]
  damping: [60.0, 60.0, 20.0]
  settle: 2.0
simulation:
  duration: 6.0
