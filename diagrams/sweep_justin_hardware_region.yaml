# Beyond the paper (issue 14): the linear half of the map of platform models on which
# the paper's three observations of Justin hold together (wbimp_drake/studies/reproduce/
# hardware_region.py): (a) Table 3's admittance without compensation stable, (c) Table 3's
# and E3's admittances stable with compensation, and E3's without compensation unstable
# (the precondition of (b), the torso-pitch torque limit within 1.5-3 s, which only a
# simulation decides). Each variant is a lag platform (bandwidth x Pade delay); its grid
# is the 2 x 2 grid whose corners hold both admittances, (3, 21) of E3 and (7.5, 24) of
# Table 3 (both at Table 3's ratios), so every variant costs 4 x 2 eigenvalue problems.
#   wbimp sweep diagrams/sweep_justin_hardware_region.yaml --out out/sweep_hardware_region.h5
# hardware_region.linear_conditions_from_sweep reads the file.
description: "Rollin' Justin: Table 3 and E3 admittances on lag platforms, bandwidth x delay"
scenario: justin.yaml
overrides:
  - "polemap.m_adm.lo=3.0"
  - "polemap.m_adm.hi=7.5"
  - "polemap.m_adm.n=2"
  - "polemap.m_adm.log=false"
  - "polemap.d_adm.lo=21.0"
  - "polemap.d_adm.hi=24.0"
  - "polemap.d_adm.n=2"
  - "polemap.d_adm.log=false"
variants:
  - ["platform.kind=lag", "platform.lag.bandwidth=5", "platform.lag.delay=0"]
  - ["platform.kind=lag", "platform.lag.bandwidth=5", "platform.lag.delay=0.005"]
  - ["platform.kind=lag", "platform.lag.bandwidth=5", "platform.lag.delay=0.01"]
  - ["platform.kind=lag", "platform.lag.bandwidth=5", "platform.lag.delay=0.02"]
  - ["platform.kind=lag", "platform.lag.bandwidth=5", "platform.lag.delay=0.05"]
  - ["platform.kind=lag", "platform.lag.bandwidth=5", "platform.lag.delay=0.1"]
  - ["platform.kind=lag", "platform.lag.bandwidth=10", "platform.lag.delay=0"]
  - ["platform.kind=lag", "platform.lag.bandwidth=10", "platform.lag.delay=0.005"]
  - ["platform.kind=lag", "platform.lag.bandwidth=10", "platform.lag.delay=0.01"]
  - ["platform.kind=lag", "platform.lag.bandwidth=10", "platform.lag.delay=0.02"]
  - ["platform.kind=lag", "platform.lag.bandwidth=10", "platform.lag.delay=0.05"]
  - ["platform.kind=lag", "platform.lag.bandwidth=10", "platform.lag.delay=0.1"]
  - ["platform.kind=lag", "platform.lag.bandwidth=20", "platform.lag.delay=0"]
  - ["platform.kind=lag", "platform.lag.bandwidth=20", "platform.lag.delay=0.005"]
  - ["platform.kind=lag", "platform.lag.bandwidth=20", "platform.lag.delay=0.01"]
  - ["platform.kind=lag", "platform.lag.bandwidth=20", "platform.lag.delay=0.02"]
  - ["platform.kind=lag", "platform.lag.bandwidth=20", "platform.lag.delay=0.05"]
  - ["platform.kind=lag", "platform.lag.bandwidth=20", "platform.lag.delay=0.1"]
  - ["platform.kind=lag", "platform.lag.bandwidth=30", "platform.lag.delay=0"]
  - ["platform.kind=lag", "platform.lag.bandwidth=30", "platform.lag.delay=0.005"]
  - ["platform.kind=lag", "platform.lag.bandwidth=30", "platform.lag.delay=0.01"]
  - ["platform.kind=lag", "platform.lag.bandwidth=30", "platform.lag.delay=0.02"]
  - ["platform.kind=lag", "platform.lag.bandwidth=30", "platform.lag.delay=0.05"]
  - ["platform.kind=lag", "platform.lag.bandwidth=30", "platform.lag.delay=0.1"]
  - ["platform.kind=lag", "platform.lag.bandwidth=50", "platform.lag.delay=0"]
  - ["platform.kind=lag", "platform.lag.bandwidth=50", "platform.lag.delay=0.005"]
  - ["platform.kind=lag", "platform.lag.bandwidth=50", "platform.lag.delay=0.01"]
  - ["platform.kind=lag", "platform.lag.bandwidth=50", "platform.lag.delay=0.02"]
  - ["platform.kind=lag", "platform.lag.bandwidth=50", "platform.lag.delay=0.05"]
  - ["platform.kind=lag", "platform.lag.bandwidth=50", "platform.lag.delay=0.1"]
  - ["platform.kind=lag", "platform.lag.bandwidth=70", "platform.lag.delay=0"]
  - ["platform.kind=lag", "platform.lag.bandwidth=70", "platform.lag.delay=0.005"]
  - ["platform.kind=lag", "platform.lag.bandwidth=70", "platform.lag.delay=0.01"]
  - ["platform.kind=lag", "platform.lag.bandwidth=70", "platform.lag.delay=0.02"]
  - ["platform.kind=lag", "platform.lag.bandwidth=70", "platform.lag.delay=0.05"]
  - ["platform.kind=lag", "platform.lag.bandwidth=70", "platform.lag.delay=0.1"]
  - ["platform.kind=lag", "platform.lag.bandwidth=100", "platform.lag.delay=0"]
  - ["platform.kind=lag", "platform.lag.bandwidth=100", "platform.lag.delay=0.005"]
  - ["platform.kind=lag", "platform.lag.bandwidth=100", "platform.lag.delay=0.01"]
  - ["platform.kind=lag", "platform.lag.bandwidth=100", "platform.lag.delay=0.02"]
  - ["platform.kind=lag", "platform.lag.bandwidth=100", "platform.lag.delay=0.05"]
  - ["platform.kind=lag", "platform.lag.bandwidth=100", "platform.lag.delay=0.1"]
  - ["platform.kind=lag", "platform.lag.bandwidth=150", "platform.lag.delay=0"]
  - ["platform.kind=lag", "platform.lag.bandwidth=150", "platform.lag.delay=0.005"]
  - ["platform.kind=lag", "platform.lag.bandwidth=150", "platform.lag.delay=0.01"]
  - ["platform.kind=lag", "platform.lag.bandwidth=150", "platform.lag.delay=0.02"]
  - ["platform.kind=lag", "platform.lag.bandwidth=150", "platform.lag.delay=0.05"]
  - ["platform.kind=lag", "platform.lag.bandwidth=150", "platform.lag.delay=0.1"]
  - ["platform.kind=lag", "platform.lag.bandwidth=300", "platform.lag.delay=0"]
  - ["platform.kind=lag", "platform.lag.bandwidth=300", "platform.lag.delay=0.005"]
  - ["platform.kind=lag", "platform.lag.bandwidth=300", "platform.lag.delay=0.01"]
  - ["platform.kind=lag", "platform.lag.bandwidth=300", "platform.lag.delay=0.02"]
  - ["platform.kind=lag", "platform.lag.bandwidth=300", "platform.lag.delay=0.05"]
  - ["platform.kind=lag", "platform.lag.bandwidth=300", "platform.lag.delay=0.1"]
  - ["platform.kind=lag", "platform.lag.bandwidth=1000", "platform.lag.delay=0"]
  - ["platform.kind=lag", "platform.lag.bandwidth=1000", "platform.lag.delay=0.005"]
  - ["platform.kind=lag", "platform.lag.bandwidth=1000", "platform.lag.delay=0.01"]
  - ["platform.kind=lag", "platform.lag.bandwidth=1000", "platform.lag.delay=0.02"]
  - ["platform.kind=lag", "platform.lag.bandwidth=1000", "platform.lag.delay=0.05"]
  - ["platform.kind=lag", "platform.lag.bandwidth=1000", "platform.lag.delay=0.1"]
labels: [lag_5_delay_0, lag_5_delay_0.005, lag_5_delay_0.01, lag_5_delay_0.02,
         lag_5_delay_0.05, lag_5_delay_0.1, lag_10_delay_0, lag_10_delay_0.005,
         lag_10_delay_0.01, lag_10_delay_0.02, lag_10_delay_0.05, lag_10_delay_0.1,
         lag_20_delay_0, lag_20_delay_0.005, lag_20_delay_0.01, lag_20_delay_0.02,
         lag_20_delay_0.05, lag_20_delay_0.1, lag_30_delay_0, lag_30_delay_0.005,
         lag_30_delay_0.01, lag_30_delay_0.02, lag_30_delay_0.05, lag_30_delay_0.1,
         lag_50_delay_0, lag_50_delay_0.005, lag_50_delay_0.01, lag_50_delay_0.02,
         lag_50_delay_0.05, lag_50_delay_0.1, lag_70_delay_0, lag_70_delay_0.005,
         lag_70_delay_0.01, lag_70_delay_0.02, lag_70_delay_0.05, lag_70_delay_0.1,
         lag_100_delay_0, lag_100_delay_0.005, lag_100_delay_0.01, lag_100_delay_0.02,
         lag_100_delay_0.05, lag_100_delay_0.1, lag_150_delay_0, lag_150_delay_0.005,
         lag_150_delay_0.01, lag_150_delay_0.02, lag_150_delay_0.05, lag_150_delay_0.1,
         lag_300_delay_0, lag_300_delay_0.005, lag_300_delay_0.01, lag_300_delay_0.02,
         lag_300_delay_0.05, lag_300_delay_0.1, lag_1000_delay_0, lag_1000_delay_0.005,
         lag_1000_delay_0.01, lag_1000_delay_0.02, lag_1000_delay_0.05,
         lag_1000_delay_0.1]
