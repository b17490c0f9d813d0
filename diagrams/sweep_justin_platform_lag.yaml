# Beyond the paper (docs/architecture.md, section 3.2, 9): Rollin' Justin's pole maps (Table 3 gains and
# ratios, nominal posture) on the ideal platform and on velocity-controlled platforms
# whose base follows rd_des through a first-order lag of 20, 5 and 2 rad/s, and at
# 20 rad/s behind a 0.1 s and a 0.2 s delay (Pade), on a 21 x 21 grid, into one
# resumable HDF5 file. Where does compensation stop being enough, and how much larger
# does the unstable region grow without it?
#   wbimp sweep diagrams/sweep_justin_platform_lag.yaml --out out/sweep_platform_lag.h5
description: "Rollin' Justin: pole maps on the ideal and on lag platforms"
model: justin
overrides:
  - "polemap.m_adm.n=21"
  - "polemap.d_adm.n=21"
variants:
  - []
  - ["platform.kind=lag", "platform.lag.bandwidth=20"]
  - ["platform.kind=lag", "platform.lag.bandwidth=5"]
  - ["platform.kind=lag", "platform.lag.bandwidth=2"]
  - ["platform.kind=lag", "platform.lag.bandwidth=20", "platform.lag.delay=0.1"]
  - ["platform.kind=lag", "platform.lag.bandwidth=20", "platform.lag.delay=0.2"]
labels: [ideal, lag_20, lag_5, lag_2, lag_20_delay_0.1, lag_20_delay_0.2]
