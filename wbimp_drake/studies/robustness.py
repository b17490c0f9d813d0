"""Robustness studies on the sweep machinery: model errors and random robots.

- **Model errors** (docs/robustness.md): a sweep whose variants are error levels eps
  times draws (``impedance.model_error``: masses and inertias within +/- eps, centres
  of mass within +/- ``com_per_eps`` eps); from its file, the Monte Carlo summary at
  each level (share of stable draws with and without compensation, the worst draw)
  and the map of the largest tolerable eps: at each grid point the largest level up
  to which every draw of every level is stable.
- **Random robots**: each robot a variant with a 1 x 1 grid at its own admittance,
  computed exactly (two Linearize calls) by the sweep backends (a process pool or
  Dask), without planning each variant in this process first.

The sweep file's variants go (level, draw) in order, so its maps reshape to
(levels, draws, N_m, N_d).
"""

from __future__ import annotations

import dataclasses
import typing
from pathlib import Path

import numpy as np

from wbimp_drake.analysis.stability import analyze, linearize
from wbimp_drake.scenario.schema import GridConfig, Scenario
from wbimp_drake.studies.sweep import SweepConfig, SweepPlan, backends

MODEL_ERROR_LEVELS = tuple(np.round(np.linspace(0.0, 0.5, 11), 2))
# A 50 % error shifts each centre of mass up to 5 cm per coordinate.
COM_PER_EPS = 0.1


def error_overrides(eps: float, seed: int, com_per_eps: float = COM_PER_EPS) -> list[str]:
    """The ``key=value`` overrides of one model-error draw at level ``eps``."""
    return [
        f"impedance.model_error.mass_scale={eps!r}",
        f"impedance.model_error.inertia_scale={eps!r}",
        f"impedance.model_error.com_shift={com_per_eps * eps!r}",
        f"impedance.model_error.seed={int(seed)}",
    ]


def model_error_sweep(*, model: str = "justin", scenario: str = "",
                      overrides: typing.Iterable[str] = (),
                      levels: typing.Iterable[float] = MODEL_ERROR_LEVELS, draws: int = 8,
                      com_per_eps: float = COM_PER_EPS, description: str = "") -> SweepConfig:
    """A SweepConfig of ``draws`` error draws (seeds 0..draws-1) at each level."""
    variants, labels = [], []
    for eps in levels:
        for seed in range(draws):
            variants.append(error_overrides(float(eps), seed, com_per_eps))
            labels.append(f"eps_{float(eps):.3f}_seed_{seed}")
    return SweepConfig(description=description or "model errors: levels x draws",
                       scenario=scenario, model=model, overrides=list(overrides),
                       variants=variants, labels=labels)


@dataclasses.dataclass
class ModelErrorResults:
    """A model-error sweep's maps by level and draw."""

    levels: np.ndarray  # (L,)
    m_adm: np.ndarray
    d_adm: np.ndarray
    max_real_compensated: np.ndarray  # (L, draws, N_m, N_d)
    max_real_uncompensated: np.ndarray
    tolerance: float

    @classmethod
    def from_sweep(cls, path: str | Path, levels: typing.Sequence[float]) -> ModelErrorResults:
        from wbimp_drake.studies.sweep import read_sweep

        data = read_sweep(path)
        if not data["done"].all():
            raise ValueError(f"{path}: {int((~data['done']).sum())} variants are not computed")
        n_levels = len(levels)

        def by_level(name: str) -> np.ndarray:
            maps = data[name]
            return maps.reshape(n_levels, maps.shape[0] // n_levels, *maps.shape[1:])

        return cls(levels=np.asarray(levels, float), m_adm=data["m_adm"][0], d_adm=data["d_adm"][0],
                   max_real_compensated=by_level("max_real_compensated"),
                   max_real_uncompensated=by_level("max_real_uncompensated"),
                   tolerance=float(data["marginal_tolerance"][0]))

    def max_real(self, compensated: bool) -> np.ndarray:
        return self.max_real_compensated if compensated else self.max_real_uncompensated

    def tolerable_eps(self, compensated: bool) -> np.ndarray:
        """(N_m, N_d): the largest level up to which every draw is stable; NaN where
        even the exact model (the first level) is not."""
        stable = np.all(self.max_real(compensated) <= self.tolerance, axis=1)  # (L, N_m, N_d)
        holds = np.logical_and.accumulate(stable, axis=0)
        count = holds.sum(axis=0)
        result = np.full(count.shape, np.nan)
        result[count > 0] = self.levels[count[count > 0] - 1]
        return result

    def monte_carlo(self, level_index: int, point: tuple[int, int] = (0, 0)) -> dict:
        """At one level and grid point: stable shares and the worst draw, both modes."""
        summary = {"eps": float(self.levels[level_index])}
        for name, compensated in (("compensated", True), ("uncompensated", False)):
            values = self.max_real(compensated)[level_index, :, point[0], point[1]]
            worst = int(np.argmax(values))
            summary[name] = {"stable_share": float(np.mean(values <= self.tolerance)),
                             "worst_max_real": float(values[worst]), "worst_seed": worst}
        summary["draws"] = int(self.max_real_compensated.shape[1])
        return summary


def robot_tolerance(A: np.ndarray, tolerance: float = 1e-8) -> float:
    """The marginal tolerance scaled to A: eigenvalue errors grow with |A|."""
    return max(tolerance, 1e-9 * float(np.abs(A).max()))


def random_robot_verdict(scenario: Scenario) -> dict[str, float | str]:
    """max_real of the remaining poles with and without compensation at the
    scenario's admittance (NaN, with the reason in ``unresolved_*``, where double
    precision does not resolve it), and the tolerance scaled to the loop (in this process)."""
    from wbimp_drake.analysis.admittance_sweep import AdmittanceSweep

    sweep = AdmittanceSweep(scenario)
    m_adm, d_adm = scenario.admittance.mass[0], scenario.admittance.damping[0]
    verdict, scale = {}, 1e-8
    for compensation in (True, False):
        sweep.set_point(m_adm, d_adm, compensation)
        A = linearize(sweep.loop, sweep.context)
        scale = max(scale, robot_tolerance(A, scenario.polemap.marginal_tolerance))
        name = "compensated" if compensation else "uncompensated"
        report = analyze(A, sweep.pole_filter)
        verdict[f"max_real_{name}"] = report.max_real
        verdict[f"unresolved_{name}"] = report.unresolved_because
    verdict["tolerance"] = scale
    return verdict


def random_robot_plan(directory: Path, count: int, seed: int = 0) -> SweepPlan:
    """A SweepPlan of ``count`` random robots (URDFs written to ``directory``), each on a
    1 x 1 grid at its own admittance, computed exactly; not planned per variant here
    (each worker builds its loop once, which checks it)."""
    from pydrake.common.yaml import yaml_dump_typed

    from wbimp_drake.studies.random_robots import draw_robot

    rng = np.random.default_rng(seed)
    labels, scenarios = [], []
    for k in range(count):
        robot = draw_robot(rng)
        path = directory / f"robot_{k:05d}.urdf"
        path.write_text(robot.urdf())
        scenario = robot.apply_to(Scenario(), path.resolve())
        scenario.description = f"random robot {k} of seed {seed} (scripts/random_robots.py)"
        scenario.polemap.m_adm = GridConfig(lo=robot.m_adm[0], hi=robot.m_adm[0], n=1)
        scenario.polemap.d_adm = GridConfig(lo=robot.d_adm[0], hi=robot.d_adm[0], n=1)
        labels.append(f"robot_{k:05d}")
        scenarios.append(yaml_dump_typed(scenario))
    config = SweepConfig(description="random robots", exact=True)
    return SweepPlan(config=config, spec=yaml_dump_typed(config), labels=labels,
                     scenarios=scenarios, grids=[], shape=(1, 1), stiffness_size=3)


def random_robot_results(plan: SweepPlan, *, workers: int = 1,
                         client: backends.DaskClient | None = None, address: str = "",
                         timeout: float = 10.0
                         ) -> typing.Iterator[tuple[int, float, float, float]]:
    """(label, max_real compensated, max_real uncompensated, tolerance) per robot, as
    the variants finish, on this process, a spawned pool or a Dask ``client`` (of the
    scheduler at ``address``, waiting at most ``timeout`` s for a worker)."""
    pending = list(range(len(plan.labels)))
    if client is not None:
        results = backends.dask_results(client, plan, pending, address, timeout)
    elif workers > 1:
        results = backends.pool_results(plan, pending, workers)
    else:
        results = backends.local_results(plan, pending)
    for index, arrays in results:
        yield (index, float(arrays["max_real_compensated"].max()),
               float(arrays["max_real_uncompensated"].max()), float(arrays["marginal_tolerance"]))
