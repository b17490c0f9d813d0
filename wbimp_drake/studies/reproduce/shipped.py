"""The scenario and sweep files of diagrams/ as the reproduction reads them.

A sweep's variants are applied over its base scenario without the sweep file's
``overrides`` (which coarsen the shipped sweeps' grids), so every map has its
scenario's own grid.
"""

import copy

from wbimp_drake.common.errors import ConfigError
from wbimp_drake.scenario.loading import load_scenario, preset, shipped_scenario
from wbimp_drake.scenario.overrides import apply_overrides
from wbimp_drake.scenario.schema import Scenario
from wbimp_drake.studies.sweep.spec import load_sweep_config


def scenario_file(name: str) -> Scenario:
    """The scenario of a file in diagrams/."""
    return load_scenario(shipped_scenario(name))


def sweep_variants(name: str, labels: tuple = ()) -> list[tuple[str, Scenario]]:
    """[(label, scenario)] of the variants of a sweep file in diagrams/, by label.

    Each variant's overrides apply over the sweep's base scenario; the sweep file's
    ``overrides`` do not (see the module docstring). ``labels`` selects variants (all
    if empty); a label the file does not have is a ConfigError.
    """
    config = load_sweep_config(shipped_scenario(name))
    base = load_scenario(config.scenario) if config.scenario else preset(config.model)
    variants = dict(zip(config.variant_labels(), config.variants))
    for label in labels:
        if label not in variants:
            raise ConfigError(
                f"{name}: no variant labelled {label!r} (labels: {', '.join(variants)})"
            )
    return [
        (label, apply_overrides(copy.deepcopy(base), assignments))
        for label, assignments in variants.items()
        if not labels or label in labels
    ]
