"""Planning a sweep: every variant resolved and checked before anything is computed.

Each variant's scenario is the base with the sweep's ``overrides`` and then the
variant's own applied by ``apply_overrides`` (the same code as ``wbimp run --set``),
so its grid, its model and its values are exactly what a worker will compute.

Variants whose computation is the same (:func:`computation_key`: the eps = 0 draws of
a model-error study, say) are computed once per run and their arrays written to each
of them (:meth:`SweepPlan.to_compute`, :meth:`SweepPlan.shared`); the file keeps every
variant, with its own resolved scenario.
"""

import copy
import dataclasses
import hashlib
import re
import typing
from pathlib import Path

import numpy as np

from wbimp_drake.common.errors import ConfigError
from wbimp_drake.scenario.schema import Scenario
from wbimp_drake.studies.sweep.inputs import InputFile, variant_inputs
from wbimp_drake.studies.sweep.spec import SweepConfig


@dataclasses.dataclass
class SweepPlan:
    """A validated sweep: each variant's resolved scenario, as workers receive it."""

    config: SweepConfig  # with an absolute scenario path
    spec: str  # the sweep specification (YAML), stored in and checked against the file
    labels: list[str]
    scenarios: list[str]  # resolved scenario YAML per variant
    grids: list[tuple[np.ndarray, np.ndarray]]  # (m_adm values, d_adm values) per variant
    shape: tuple[int, int]  # (N_m, N_d), the same for every variant
    stiffness_size: int
    # Per variant, the first variant of equal computation_key (its own index if none
    # before it has it): variants of one computed_as compute the same arrays. None
    # (a plan made in code, as studies/robustness.py's random robots): none shared.
    computed_as: list[int] | None = None
    # Per variant, the files it reads (inputs.InputFile); None: none checked.
    inputs: list[list[InputFile]] | None = None

    def __post_init__(self):
        if self.computed_as is None:
            self.computed_as = list(range(len(self.labels)))
        if self.inputs is None:
            self.inputs = [[] for _ in self.labels]

    def to_compute(self, pending: typing.Iterable[int]) -> list[int]:
        """The variants to compute for ``pending``: its first of each computation."""
        first = {}
        for index in pending:
            first.setdefault(self.computed_as[index], index)
        return list(first.values())

    def shared(self, results: typing.Iterable[tuple[int, dict]], pending: typing.Iterable[int]
               ) -> typing.Iterator[tuple[int, dict]]:
        """Each (index, arrays) of the results of :meth:`to_compute` as (j, arrays)
        for every variant j of ``pending`` that computes the same."""
        alike = {}
        for index in pending:
            alike.setdefault(self.computed_as[index], []).append(index)
        for index, arrays in results:
            for twin in alike[self.computed_as[index]]:
                yield twin, arrays


def sha256(data: bytes | str) -> str:
    """Hex digest of bytes or text (UTF-8), as the sweep file stores it."""
    if isinstance(data, str):
        data = data.encode()
    return hashlib.sha256(data).hexdigest()


def plan_sweep(config: SweepConfig, *, max_points: int | None = None) -> SweepPlan:
    """Resolves and checks every variant (keys, values, grid size, model) up front.

    Args:
        max_points: the largest N_m x N_d accepted for a variant (None: the default
            of ``wbimp_drake.analysis.polemap.MAX_GRID_POINTS``).
    """
    from pydrake.common.yaml import yaml_dump_typed

    from wbimp_drake.analysis.polemap import MAX_GRID_POINTS

    max_points = MAX_GRID_POINTS if max_points is None else max_points
    config = copy.deepcopy(config).validate()
    if config.scenario:
        config.scenario = str(Path(config.scenario).expanduser().resolve())
    labels = config.variant_labels()
    base = _base_scenario(config)
    scenarios, grids = [], []
    for label, variant in zip(labels, config.variants):
        try:
            scenario = _variant_scenario(base, list(config.overrides) + list(variant),
                                         max_points, len(labels))
        except ConfigError as error:
            raise ConfigError(f"variant {label!r}: {error}") from None
        grid = (scenario.polemap.m_adm.values(), scenario.polemap.d_adm.values())
        shape, first = _shape(grid), _shape(grids[0]) if grids else None
        if first is not None and shape != first:
            raise ConfigError(
                f"variant {label!r}: its grid is {shape[0]} x {shape[1]}, the first variant's "
                f"{first[0]} x {first[1]}; one sweep file holds maps of one shape"
            )
        scenarios.append(scenario)
        grids.append(grid)
    return SweepPlan(
        config=config,
        spec=yaml_dump_typed(config),
        labels=labels,
        scenarios=[yaml_dump_typed(scenario) for scenario in scenarios],
        grids=grids,
        shape=_shape(grids[0]),
        stiffness_size=max(len(scenario.impedance.stiffness) for scenario in scenarios),
        computed_as=_computed_as([computation_key(scenario) for scenario in scenarios]),
        inputs=[variant_inputs(config.scenario, scenario) for scenario in scenarios],
    )


def computation_key(scenario: Scenario) -> str:
    """What a variant computes: its resolved scenario as YAML, with the parts that
    cannot change its pole maps normalized (two variants of one key give the same
    arrays bit for bit).

    The one such part: an inactive model error draws nothing, so its seed (and
    draw) are the defaults'. The scenario itself is left as it is.
    """
    from pydrake.common.yaml import yaml_dump_typed

    scenario = copy.deepcopy(scenario)
    scenario.impedance.model_error = scenario.impedance.model_error.canonical()
    return yaml_dump_typed(scenario)


def _computed_as(keys):
    first = {}
    return [first.setdefault(key, index) for index, key in enumerate(keys)]


def _variant_scenario(base, assignments, max_points, n_variants):
    """The variant's resolved scenario, its model built once to check it."""
    from wbimp_drake.analysis.polemap import check_grid_size
    from wbimp_drake.loop.closed_loop import build_closed_loop
    from wbimp_drake.scenario.overrides import apply_overrides

    try:
        scenario = apply_overrides(copy.deepcopy(base), assignments)
    except ConfigError as error:
        # apply_overrides speaks of --set; in a sweep file the entries are overrides.
        raise ConfigError(re.sub(r"^--set:? ?", "", str(error))) from None
    if scenario.polemap.sampled:
        raise ConfigError("polemap.sampled is true, but a sweep stores the continuous maps only "
                          "(map the sampled verdict with wbimp polemap --sampled)")
    if not scenario.robot.model.startswith("package://"):
        # Workers may run elsewhere: name the model file as this process finds it.
        scenario.robot.model = str(Path(scenario.robot.model).expanduser().resolve())
    build_closed_loop(scenario)
    check_grid_size(scenario, max_points, variants=n_variants)
    return scenario


def _shape(grid):
    return len(grid[0]), len(grid[1])


def _base_scenario(config):
    from wbimp_drake.scenario.loading import load_scenario, preset

    if not config.scenario:
        return preset(config.model, field="model")
    return load_scenario(config.scenario)
