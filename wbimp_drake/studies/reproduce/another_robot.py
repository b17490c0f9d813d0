"""Beyond the paper: another robot, PAL Robotics' TIAGo from the stock URDF
of the example-robot-data package (diagrams/tiago*.yaml).

- **Maps**: TIAGo's pole map with and without compensation (diagrams/tiago.yaml).
- **E1 and E2**, each with and without compensation: E1 and E2 at the scenario's
  admittance (Table 3's values), and E2 at a light admittance inside the map's
  unstable region (``light``, from the comment of diagrams/tiago_e2.yaml), which
  diverges without compensation and settles with it.

With manifest.quick only the maps are made (on ``quick_grid_points`` per axis), and
the runs named in ``quick_runs`` (none by default), cut short as the manifest cuts them.

The package is an optional extra. Without it nothing runs: the section says how to
install it, and its claims are not run (no claim of the section is listed, none
holds and none fails).
"""

from __future__ import annotations

import copy
import dataclasses
import typing
from pathlib import Path

import numpy as np

from wbimp_drake.analysis.polemap import PoleMap, compute_polemap
from wbimp_drake.output.files import make_directory, write_atomically
from wbimp_drake.output.plots import plot_comparison, plot_polemap
from wbimp_drake.scenario.overrides import apply_overrides
from wbimp_drake.scenario.schema import Scenario
from wbimp_drake.studies.reproduce.claims import REGRESSION, Claim
from wbimp_drake.studies.reproduce.page import Entry
from wbimp_drake.studies.reproduce.shipped import scenario_file
from wbimp_drake.studies.whole_body_run import RunResult, run_scenario

SECTION = "Beyond the paper: another robot (TIAGo, stock URDF of example-robot-data)"
INSTALL = "pip install -e '.[robots]'"
# E2 at a light admittance: 2 kg and 5 kg/s (0.7 kg m^2, 1.7 kg m^2/s in yaw).
LIGHT = ("admittance.mass=[2.0, 2.0, 0.7]", "admittance.damping=[5.0, 5.0, 1.7]")


@dataclasses.dataclass(frozen=True)
class TiagoRun:
    """An experiment on TIAGo, run with and without compensation."""

    name: str  # of its output folder and its claims
    scenario: str
    overrides: tuple = ()  # --set assignments over the scenario file
    description: str = ""


@dataclasses.dataclass(frozen=True)
class AnotherRobot:
    """What the section runs."""

    package: str = "example-robot-data"
    scenario: str = "tiago.yaml"  # of the maps
    runs: tuple = (
        TiagoRun("e1", "tiago_e1.yaml", description="E1 at Table 3's admittance"),
        TiagoRun("e2", "tiago_e2.yaml", description="E2 at Table 3's admittance"),
        TiagoRun("e2_light", "tiago_e2.yaml", LIGHT,
                 "E2 at a light admittance (2 kg, 5 kg/s), inside the unstable region"),
    )
    quick_grid_points: int = 5
    quick_runs: tuple = ()  # the names of the runs made with manifest.quick: none


class Reproduction(typing.Protocol):
    """What the section reads of the reproduction's Manifest (manifest.py imports this
    module)."""

    another_robot: AnotherRobot
    quick: bool

    def sized(self, scenario: Scenario) -> Scenario: ...


@dataclasses.dataclass
class TiagoResult:
    """What the section found."""

    polemap: PoleMap  # of tiago.yaml
    runs: dict[str, dict[bool, RunResult]]  # {run name: {compensation: RunResult}}
    plot_joint: str  # the joint of the comparison figures' joint panels
    # {label: (m_adm, d_adm)} of the first base axis, marked on the map
    admittances: dict[str, tuple[float, float]] = dataclasses.field(default_factory=dict)


def package_missing(study: AnotherRobot) -> bool:
    """Whether the description package of TIAGo's URDF is not installed."""
    from wbimp_drake.robot import parsing

    return study.package not in parsing.installed_packages()


def _scenario(manifest, name, overrides=()):
    scenario = apply_overrides(scenario_file(name), list(overrides))
    if manifest.quick:
        scenario = manifest.sized(scenario)
        for axis in ("m_adm", "d_adm"):
            grid = getattr(scenario.polemap, axis)
            n = min(grid.n, manifest.another_robot.quick_grid_points)
            setattr(scenario.polemap, axis, dataclasses.replace(grid, n=n))
    return scenario


def _runs(manifest):
    study = manifest.another_robot
    return [run for run in study.runs if not manifest.quick or run.name in study.quick_runs]


def _admittance(scenario):
    return float(scenario.admittance.mass[0]), float(scenario.admittance.damping[0])


def another_robot_study(manifest: Reproduction, out_dir: Path) -> TiagoResult:
    """TIAGo's map and runs; each run's files go to out_dir/tiago/<name>_<with|without>."""
    study = manifest.another_robot
    polemap_scenario = _scenario(manifest, study.scenario)
    polemap = compute_polemap(polemap_scenario, show_progress=False)
    runs, admittances = {}, {"Table 3": _admittance(polemap_scenario)}
    for run in _runs(manifest):
        base = _scenario(manifest, run.scenario, run.overrides)
        if run.overrides:
            admittances[run.name] = _admittance(base)
        runs[run.name] = {
            compensation: run_scenario(
                apply_overrides(copy.deepcopy(base),
                                [f"impedance.compensation={str(compensation).lower()}"]),
                out_dir / "tiago" / f"{run.name}_{'with' if compensation else 'without'}",
                html=False, show_progress=False)
            for compensation in (True, False)
        }
    return TiagoResult(polemap=polemap, runs=runs,
                       plot_joint=polemap_scenario.simulation.plot_joint, admittances=admittances)


def _claim(name, text, holds, ours=None, unit="", bound=None, sense=None):
    return Claim(name=name, text=text, holds=bool(holds), kind=REGRESSION, ours=ours, unit=unit,
                 bound=bound, sense=sense)


def tiago_compensated_map_stable(result: TiagoResult) -> Claim:
    polemap = result.polemap
    return _claim("tiago_compensated_map_stable",
                  "TIAGo with compensation: the whole map is stable (regression check)",
                  np.all(polemap.max_real_compensated < -polemap.tolerance),
                  float(np.max(polemap.max_real_compensated)), "1/s", -polemap.tolerance, "below")


def tiago_uncompensated_map_unstable_region(result: TiagoResult) -> Claim:
    polemap = result.polemap
    share = polemap.unstable_share(False)
    return _claim("tiago_uncompensated_map_unstable_region",
                  "TIAGo without compensation: an unstable region exists (regression check)",
                  share > 0, 100 * share, "% of the grid", 0.0, "above")


def _verdicts(result, name):
    return {c: run.summary["verdict"] for c, run in result.runs[name].items()}


def _run_claim(result, name, wanted, text):
    """A claim that the runs of ``name`` end with the verdicts ``wanted``
    ({compensation: verdict}); never holds on an undetermined run."""
    verdicts = _verdicts(result, name)
    error = max(run.summary["tcp_error_max"] for run in result.runs[name].values())
    return _claim(f"tiago_{name}_verdicts", text + " (regression check)",
                  all(verdicts[c] == v for c, v in wanted.items()), 100 * error,
                  "cm, the larger max TCP error")


def tiago_e1_stable_either_way(result: TiagoResult) -> Claim:
    return _run_claim(result, "e1", {True: "stable", False: "stable"},
                      "TIAGo E1 at Table 3's admittance settles with and without compensation")


def tiago_e2_stable_either_way(result: TiagoResult) -> Claim:
    return _run_claim(result, "e2", {True: "stable", False: "stable"},
                      "TIAGo E2 at Table 3's admittance settles with and without compensation")


def tiago_e2_light_needs_compensation(result: TiagoResult) -> Claim:
    return _run_claim(result, "e2_light", {True: "stable", False: "unstable"},
                      "TIAGo E2 at 2 kg, 5 kg/s: diverges without compensation, settles with it")


MAP_CLAIMS = (tiago_compensated_map_stable, tiago_uncompensated_map_unstable_region)
RUN_CLAIMS = {"e1": (tiago_e1_stable_either_way,), "e2": (tiago_e2_stable_either_way,),
              "e2_light": (tiago_e2_light_needs_compensation,)}


def _run_text(run):
    summary = run.summary
    stopped = (f", stopped at {summary['diverged_at']:.2f} s ({summary['diverged_because']})"
               if summary["diverged"] else "")
    return f"{summary['verdict']}{stopped}, max TCP error {100 * summary['tcp_error_max']:.1f} cm"


def _missing_entry(study):
    from wbimp_drake.robot.parsing import INSTALL_HINTS

    claims = [claim.__name__ for claim in MAP_CLAIMS] + [
        claim.__name__ for run in study.runs for claim in RUN_CLAIMS.get(run.name, ())]
    hint = INSTALL_HINTS.get(study.package, f"pip install {study.package}")
    return Entry(section=SECTION, figures=[], claims=[], caption=(
        f"Not run: TIAGo's URDF comes from the {study.package} package, which is not "
        f"installed. Install it with {INSTALL} from the repository ({hint}), then run "
        f"wbimp reproduce again. Undetermined (not run): {', '.join(claims)}."))


def _map_entry(result, out_dir):
    polemap = result.polemap
    target = out_dir / "tiago" / "polemap.png"
    write_atomically(target, lambda tmp: plot_polemap(
        polemap, tmp, title="TIAGo (stock URDF)", markers=result.admittances))
    return Entry(section=SECTION, figures=[str(target.relative_to(out_dir))],
                 claims=[claim(result) for claim in MAP_CLAIMS], caption=(
        f"TIAGo's pole map ({len(polemap.m_adm)} x {len(polemap.d_adm)}, diagrams/tiago.yaml, "
        "stock tiago.urdf of example-robot-data, no edits): unstable on "
        f"{100 * polemap.unstable_share(False):.0f} % of the grid without compensation, "
        f"{100 * polemap.unstable_share(True):.0f} % with. Marked (m_adm, d_adm of the first "
        "base axis): " + ", ".join(f"{label} ({m:g} kg, {d:g} kg/s)"
                                   for label, (m, d) in result.admittances.items()) + "."))


def _run_entry(result, run, out_dir):
    results = result.runs[run.name]
    logs = {f"{'with' if c else 'without'} compensation": {
        **r.log.arrays(), **{f"analysis_{k}": v for k, v in r.analysis.arrays().items()}}
        for c, r in results.items()}
    target = out_dir / "tiago" / f"{run.name}_comparison.png"
    write_atomically(target, lambda tmp: plot_comparison(
        logs, tmp, title=f"TIAGo, {run.description}", joint_name=result.plot_joint))
    overrides = f" ({', '.join(run.overrides)})" if run.overrides else ""
    return Entry(section=SECTION, figures=[str(target.relative_to(out_dir))],
                 claims=[claim(result) for claim in RUN_CLAIMS.get(run.name, ())], caption=(
        f"TIAGo, {run.description}: diagrams/{run.scenario}{overrides}, with and without "
        f"compensation overlaid. With: {_run_text(results[True])}; without: "
        f"{_run_text(results[False])}."))


def another_robot_entries(manifest: Reproduction, out_dir: Path) -> list[Entry]:
    """The section's entries: the maps, then one per run; one entry saying how to
    install the package if it is missing."""
    study = manifest.another_robot
    if package_missing(study):
        return [_missing_entry(study)]
    make_directory(out_dir / "tiago")
    result = another_robot_study(manifest, out_dir)
    return [_map_entry(result, out_dir)] + [
        _run_entry(result, run, out_dir) for run in _runs(manifest)]
