"""The small reproduction the end-to-end tests run: one map per map study, E3 on the
ideal platform (cut short by ``quick``), the hardware-region study on one grid point."""

import dataclasses

from wbimp_drake.studies.reproduce import MANIFEST

SMALL = dataclasses.replace(
    MANIFEST,
    fig4=dataclasses.replace(MANIFEST.fig4, labels=("K_1",)),
    justin_maps=dataclasses.replace(MANIFEST.justin_maps, run_postures=()),
    experiments=dataclasses.replace(
        MANIFEST.experiments,
        experiments=tuple(e for e in MANIFEST.experiments.experiments if e.scenario == "justin_e3.yaml"),
        platforms=("ideal",), e1_durations=(), e3_touches=(),
    ),
    lag_maps=dataclasses.replace(MANIFEST.lag_maps, labels=("lag_20_delay_0.2",)),
    hardware_region=dataclasses.replace(
        MANIFEST.hardware_region, quick_bandwidths=(20.0,), quick_delays=(0.0,)
    ),
)
