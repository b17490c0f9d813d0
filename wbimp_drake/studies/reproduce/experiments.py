"""E1-E3 of the reproduction: each experiment with and without compensation, on each
platform model, and the paper's view of the two runs overlaid."""

import copy
import dataclasses

import numpy as np

from wbimp_drake.output import plots
from wbimp_drake.platforms.presets import platform_overrides
from wbimp_drake.output.files import write_atomically
from wbimp_drake.studies.reproduce.claims import ExperimentRuns, Run
from wbimp_drake.studies.reproduce.manifest import scenario_file
from wbimp_drake.studies.reproduce.page import Entry
from wbimp_drake.scenario.overrides import apply_overrides
from wbimp_drake.studies.whole_body_run import run_scenario

# E2: without compensation the paper's base "changes its moving direction
# repeatedly" after the release; slower base motion than this does not count.
BASE_SPEED_FLOOR = 0.005  # m/s
RUN_FIGURES = ("tcp.png", "energy.png", "joint.png", "base.png", "snapshots.png")


@dataclasses.dataclass
class PlatformExperiments:
    """What the experiments on all platforms produced."""

    entries: dict  # platform -> [Entry], in the order of the page
    last_postures: dict  # (scenario file, platform) -> the last q of the run with compensation


def base_reversals(log, after):
    """How often the base's forward velocity changes sign after ``after`` (s) (E2)."""
    moving = (log.time > after) & (np.abs(log.v[:, 0]) > BASE_SPEED_FLOOR)
    signs = np.sign(log.v[moving, 0])
    return int(np.sum(signs[1:] != signs[:-1]))


def _release(scenario):
    return scenario.push.start + scenario.push.duration if scenario.push.is_active() else 0.0


def _run_caption(scenario, platform, label, summary, reversals):
    verdict = {"stable": "stable", "unstable": "NOT stable"}.get(summary["verdict"], "undetermined")
    stopped = ""
    if summary["diverged"]:
        stopped = f", stopped at {summary['diverged_at']:.2f} s ({summary['diverged_because']})"
    return (
        f"{scenario.description} ({platform} platform), {label} compensation: {verdict}{stopped}; "
        f"max TCP error {100 * summary['tcp_error_max']:.1f} cm; "
        f"base reversals after release {reversals}."
    )


def _log_arrays(result):
    """A run's arrays as its log.npz holds them (what plot_comparison reads)."""
    return {**result.log.arrays(), **{f"analysis_{k}": v for k, v in result.analysis.arrays().items()}}


def _comparison_entry(out_dir, stem, platform, scenario, results, claims):
    """The paper's view of an experiment: with and without compensation overlaid."""
    logs = {f"{label} compensation": _log_arrays(result) for label, result in results.items()}
    target = out_dir / "experiments" / f"{stem}_{platform}_comparison.png"
    joint = scenario.simulation.plot_joint or str(next(iter(logs.values()))["joint_names"][0])
    write_atomically(
        target,
        lambda tmp: plots.plot_comparison(
            logs, tmp, title=f"{scenario.description} ({platform} platform)", joint_name=joint
        ),
    )
    return Entry(
        section=f"Experiments on the {platform} platform",
        caption=f"{scenario.description}: with and without compensation overlaid "
        "(TCP, energy of eq. (24), base, torso pitch joint).",
        figures=[str(target.relative_to(out_dir))],
        claims=claims,
    )


def _experiment(manifest, experiment, platform, out_dir, meshcat):
    """One experiment on one platform: (its entries, the RunResult with compensation)."""
    scenario = manifest.sized(
        apply_overrides(scenario_file(experiment.scenario), platform_overrides(platform))
    )
    stem = experiment.scenario.removesuffix(".yaml").removeprefix("justin_")
    entries, results, runs = [], {}, {}
    for compensation in (True, False):
        run = apply_overrides(
            copy.deepcopy(scenario), [f"impedance.compensation={str(compensation).lower()}"]
        )
        label = "with" if compensation else "without"
        target = out_dir / "experiments" / f"{stem}_{platform}_{label}"
        meshcat.Delete()
        results[label] = run_scenario(run, target, meshcat=meshcat)
        runs[compensation] = Run(results[label].summary, base_reversals(results[label].log, _release(run)))
        entries.append(Entry(
            section=f"Experiments on the {platform} platform",
            caption=_run_caption(run, platform, label, runs[compensation].summary,
                                 runs[compensation].base_reversals),
            figures=[str((target / name).relative_to(out_dir)) for name in RUN_FIGURES],
            claims=[],
            recording=str((target / "recording.html").relative_to(out_dir)),
        ))
    outcome = ExperimentRuns(scenario, runs)
    claims = [claim(outcome) for claim in experiment.claims]
    entries.append(_comparison_entry(out_dir, stem, platform, scenario, results, claims))
    return entries, results["with"]


def experiment_entries(manifest, out_dir):
    """E1-E3 with and without compensation on each platform model of the manifest."""
    from pydrake.geometry import Meshcat

    meshcat = Meshcat()  # one server for every recording
    done = PlatformExperiments(entries={}, last_postures={})
    for platform in manifest.experiments.platforms:
        done.entries[platform] = []
        for experiment in manifest.experiments.experiments:
            entries, with_compensation = _experiment(manifest, experiment, platform, out_dir, meshcat)
            done.entries[platform] += entries
            done.last_postures[experiment.scenario, platform] = with_compensation.log.q[-1].copy()
    return done
