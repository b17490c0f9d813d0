# Beyond the paper (issue 15.1, docs/observers.md): Rollin' Justin's pole maps (Table 3
# gains, nominal posture) on lag platforms with and without the disturbance observer
# on the velocity command: 20 rad/s and 5 rad/s without delay, 20 rad/s behind a 0.1 s
# and a 0.2 s delay (Pade), observer bandwidths 0 (none), 1, 2 and 5 rad/s.
#   wbimp sweep diagrams/sweep_justin_observer.yaml --out out/sweep_observer.h5
description: "Rollin' Justin: pole maps on lag platforms with and without the disturbance observer"
model: justin
overrides:
  - "polemap.m_adm.n=11"
  - "polemap.d_adm.n=11"
variants:
  - ["platform.kind=lag", "platform.lag.bandwidth=20"]
  - ["platform.kind=lag", "platform.lag.bandwidth=20", "platform.observer.bandwidth=2"]
  - ["platform.kind=lag", "platform.lag.bandwidth=5"]
  - ["platform.kind=lag", "platform.lag.bandwidth=5", "platform.observer.bandwidth=2"]
  - ["platform.kind=lag", "platform.lag.bandwidth=20", "platform.lag.delay=0.1"]
  - ["platform.kind=lag", "platform.lag.bandwidth=20", "platform.lag.delay=0.1", "platform.observer.bandwidth=1"]
  - ["platform.kind=lag", "platform.lag.bandwidth=20", "platform.lag.delay=0.1", "platform.observer.bandwidth=2"]
  - ["platform.kind=lag", "platform.lag.bandwidth=20", "platform.lag.delay=0.2"]
  - ["platform.kind=lag", "platform.lag.bandwidth=20", "platform.lag.delay=0.2", "platform.observer.bandwidth=1"]
labels: [lag_20, lag_20_obs_2, lag_5, lag_5_obs_2, lag_20_delay_0.1, lag_20_delay_0.1_obs_1,
         lag_20_delay_0.1_obs_2, lag_20_delay_0.2, lag_20_delay_0.2_obs_1]
