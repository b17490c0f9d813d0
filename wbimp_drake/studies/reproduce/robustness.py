"""Beyond the paper: robustness of Justin's loop to errors in the
controller's model (docs/robustness.md).

- **Monte Carlo** at Table 3's and E3's admittances (diagrams/sweep_justin_model_error_mc.yaml):
  per error level, the share of stable draws with and without compensation and the
  worst draw; from it, the largest tolerable eps at both admittances.
- **The map of the largest tolerable eps** over the admittance grid
  (diagrams/sweep_justin_model_error.yaml), with and without compensation.

Both run on the sweep machinery (``run_sweep``: a process pool, resumable files).
The reproduction runs the first draws of each level (``monte_carlo_draws``,
``grid_map_draws``) and the map on a coarser grid (``grid_map_points``); the page
says so and gives the commands that run the sweep files in full.
"""

from __future__ import annotations

import dataclasses
import typing
from pathlib import Path

import numpy as np

from wbimp_drake.studies.reproduce.claims import REGRESSION, Claim
from wbimp_drake.studies.reproduce.page import Entry
from wbimp_drake.studies.robustness import ModelErrorResults

SECTION = "Beyond the paper: errors in the controller's model"


@dataclasses.dataclass(frozen=True)
class RobustnessStudy:
    """What the section runs: the first draws per level of each sweep file (0: all of
    them) and the map's points per axis (0: the sweep file's); ``quick_draws`` draws
    per level and manifest.quick_grid_points with manifest.quick."""

    monte_carlo: str = "sweep_justin_model_error_mc.yaml"  # 16 draws per level
    grid_map: str = "sweep_justin_model_error.yaml"  # 4 draws per level, 15 x 15
    monte_carlo_draws: int = 4
    grid_map_draws: int = 2
    grid_map_points: int = 9
    quick_draws: int = 2
    workers: int = 2

    def draws(self, key: str, quick: bool, full: bool = False) -> int:
        """Draws per level the reproduction runs of sweep ``key`` (0: all)."""
        if quick or full:
            return self.quick_draws if quick else 0
        return {"monte_carlo": self.monte_carlo_draws, "grid_map": self.grid_map_draws}[key]

    def full_command(self, key: str) -> str:
        """The command that runs sweep ``key`` in full."""
        name = {"monte_carlo": self.monte_carlo, "grid_map": self.grid_map}[key]
        return f"wbimp sweep diagrams/{name} --out {Path(name).stem.removeprefix('sweep_')}.h5"


class Reproduction(typing.Protocol):
    """What the section reads of the reproduction's Manifest (manifest.py imports this
    module)."""

    robustness: RobustnessStudy
    quick: bool
    full: bool
    quick_grid_points: int


@dataclasses.dataclass
class RobustnessResult:
    monte_carlo: ModelErrorResults  # on the 2 x 2 grid (E3, Table 3 at the diagonal)
    grid_map: ModelErrorResults  # on the admittance grid


def _levels_and_config(key, manifest, study):
    """The sweep file's config (its first draws per level, the map on a coarser grid:
    RobustnessStudy) and its levels."""
    from wbimp_drake.scenario.loading import shipped_scenario
    from wbimp_drake.studies.sweep import load_sweep_config

    config = load_sweep_config(shipped_scenario(getattr(study, key)))
    labels = config.variant_labels()
    levels = sorted({float(label.split("_")[1]) for label in labels})
    draws = study.draws(key, manifest.quick, manifest.full)
    keep = [i for i, label in enumerate(labels) if not draws or int(label.rsplit("_", 1)[1]) < draws]
    overrides = list(config.overrides)
    points = manifest.quick_grid_points if manifest.quick else 0 if manifest.full else study.grid_map_points
    if key == "grid_map" and points:  # the Monte Carlo's 2 x 2 grid is already small
        overrides += [f"polemap.m_adm.n={points}", f"polemap.d_adm.n={points}"]
    config = dataclasses.replace(
        config, variants=[config.variants[i] for i in keep], labels=[labels[i] for i in keep],
        overrides=overrides)
    return config, levels


SWEEPS = ("monte_carlo", "grid_map")  # the section's two sweeps, by key


def robustness_sweep(manifest: Reproduction, directory: Path, key: str,
                     workers: int | None = None) -> ModelErrorResults:
    """The sweep ``key`` of SWEEPS into directory/<key>.h5 (resumed if it is there,
    nothing computed if it is whole), on ``workers`` processes (the study's if None);
    its ModelErrorResults."""
    from wbimp_drake.studies.sweep import run_sweep

    study = manifest.robustness
    config, levels = _levels_and_config(key, manifest, study)
    path = directory / f"{key}.h5"
    run_sweep(config, path, workers=workers or study.workers, show_progress=False)
    return ModelErrorResults.from_sweep(path, levels)


def robustness_study(manifest: Reproduction, directory: Path) -> RobustnessResult:
    """Both sweeps of the section (run, resumed or read from directory): a RobustnessResult."""
    return RobustnessResult(**{key: robustness_sweep(manifest, directory, key) for key in SWEEPS})


# The Monte Carlo's grid is (m_adm 3 or 7.5) x (d_adm 21 or 24): E3 and Table 3 on its diagonal.
E3_POINT, TABLE3_POINT = (0, 0), (1, 1)


def _claim(name, text, holds, ours, unit="", bound=None, sense=None):
    return Claim(name=name, text=text, holds=bool(holds), kind=REGRESSION, ours=ours, unit=unit,
                 bound=bound, sense=sense)


def compensation_tolerates_more_error_at_e3(result: RobustnessResult) -> Claim:
    """At E3's admittance the compensated loop tolerates every drawn error the
    uncompensated one (unstable even with the exact model) does not."""
    mc = result.monte_carlo
    with_comp = mc.tolerable_eps(True)[E3_POINT]
    return _claim("compensation_tolerates_more_error_at_e3",
                  "E3's admittance: with compensation every drawn model error up to the "
                  "tolerable eps keeps the loop stable; without it even the exact model is "
                  "unstable (regression check)",
                  np.isfinite(with_comp) and np.isnan(mc.tolerable_eps(False)[E3_POINT]),
                  100 * float(with_comp) if np.isfinite(with_comp) else None, "%")


CLAIMS = (compensation_tolerates_more_error_at_e3,)


def _plot(result, path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    grid = result.grid_map
    figure, axes = plt.subplots(1, 3, figsize=(15, 4.6))
    for ax, compensated in zip(axes[:2], (True, False)):
        values = 100 * grid.tolerable_eps(compensated)
        mesh = ax.pcolormesh(grid.d_adm, grid.m_adm, np.where(np.isnan(values), -10, values),
                             vmin=-10, vmax=50, shading="nearest", cmap="viridis")
        ax.set_xscale("log"), ax.set_yscale("log")
        ax.set_xlabel("d_adm (kg/s)"), ax.set_ylabel("m_adm (kg)")
        ax.set_title(f"largest tolerable eps (%), {'with' if compensated else 'without'} "
                     "compensation\n(-10: unstable with the exact model)", fontsize=9)
        figure.colorbar(mesh, ax=ax)
    mc, ax = result.monte_carlo, axes[2]
    for point, name in ((E3_POINT, "E3"), (TABLE3_POINT, "Table 3")):
        for compensated, style in ((True, "-o"), (False, "--s")):
            share = np.mean(mc.max_real(compensated)[:, :, point[0], point[1]] <= mc.tolerance, axis=1)
            ax.plot(100 * mc.levels, 100 * share, style,
                    label=f"{name}, {'with' if compensated else 'without'} compensation")
    ax.set_xlabel("model error eps (%)"), ax.set_ylabel("stable draws (%)")
    ax.set_ylim(-5, 105), ax.legend(fontsize=8)
    figure.tight_layout()
    figure.savefig(path, dpi=110)
    plt.close(figure)


def _caption(result):
    mc, grid = result.monte_carlo, result.grid_map
    draws = mc.max_real_compensated.shape[1]
    parts = [f"Errors in the controller's model: masses and inertias within +/- eps, centres "
             f"of mass within +/- 0.1 eps m, drawn per link ({draws} draws per level, "
             f"eps = {', '.join(f'{100 * e:.0f}' for e in mc.levels)} %; gravity compensation "
             "exact)."]
    for point, name in ((TABLE3_POINT, "Table 3"), (E3_POINT, "E3")):
        top = mc.monte_carlo(len(mc.levels) - 1, point)
        tolerable = [mc.tolerable_eps(c)[point] for c in (True, False)]
        parts.append(
            f"{name}'s admittance: tolerable eps {_percent(tolerable[0])} with compensation, "
            f"{_percent(tolerable[1])} without; at {100 * top['eps']:.0f} % "
            f"{100 * top['compensated']['stable_share']:.0f} % of the draws are stable with "
            f"compensation (worst max Re {top['compensated']['worst_max_real']:.3g} 1/s), "
            f"{100 * top['uncompensated']['stable_share']:.0f} % without.")
    for compensated in (True, False):
        values = grid.tolerable_eps(compensated)
        parts.append(
            f"Over the {values.shape[0]} x {values.shape[1]} grid "
            f"{'with' if compensated else 'without'} compensation: "
            f"{100 * np.mean(values >= grid.levels[-1]):.0f} % of the points tolerate every "
            f"level up to {100 * grid.levels[-1]:.0f} %, {100 * np.mean(np.isnan(values)):.0f} % "
            "are unstable with the exact model.")
    return " ".join(parts)


def _resolution(manifest, grid):
    """What the section ran of its sweep files (``grid``: the map's ModelErrorResults),
    and the commands that run them in full."""
    from wbimp_drake.scenario.loading import load_scenario, preset, shipped_scenario
    from wbimp_drake.scenario.overrides import apply_overrides
    from wbimp_drake.studies.sweep import load_sweep_config

    study, parts = manifest.robustness, []
    for key, what in (("monte_carlo", "The Monte Carlo"), ("grid_map", "the map")):
        config = load_sweep_config(shipped_scenario(getattr(study, key)))
        full = len({label.rsplit("_", 1)[1] for label in config.variant_labels()})
        draws = min(study.draws(key, manifest.quick, manifest.full) or full, full)
        text = f"{what} ran {draws} of the {full} draws per level of its sweep file"
        if key == "grid_map":
            base = load_scenario(config.scenario) if config.scenario else preset(config.model)
            polemap = apply_overrides(base, config.overrides).polemap
            text += (f", on {len(grid.m_adm)} x {len(grid.d_adm)} points of its "
                     f"{polemap.m_adm.n} x {polemap.d_adm.n}")
        parts.append(f"{text} (in full: {study.full_command(key)})")
    return "; ".join(parts) + "."


def _percent(value):
    return "none (unstable with the exact model)" if np.isnan(value) else f"{100 * value:.0f} %"


def robustness_entries(manifest: Reproduction, out_dir: Path,
                       result: RobustnessResult | None = None) -> list[Entry]:
    """The section's entry: the figure, its caption and the regression claim;
    ``result``: the RobustnessResult of its sweeps, run here if None."""
    from wbimp_drake.output.files import make_directory

    directory = make_directory(out_dir / "robustness")
    if result is None:
        result = robustness_study(manifest, directory)
    _plot(result, directory / "model_error.png")
    return [Entry(section=SECTION, caption=f"{_caption(result)} {_resolution(manifest, result.grid_map)}",
                  figures=["robustness/model_error.png"],
                  claims=[claim(result) for claim in CLAIMS])]
