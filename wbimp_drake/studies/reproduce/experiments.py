"""E1-E3 of the reproduction: each experiment with and without compensation, on each
platform model, and the paper's view of the two runs overlaid."""

import copy

import numpy as np

from wbimp_drake.analysis.run_summary import SETTLE_BAND, settle_time, verdict_line
from wbimp_drake.analysis.stability import closed_loop_poles
from wbimp_drake.loop.closed_loop import build_closed_loop
from wbimp_drake.output import plots
from wbimp_drake.platforms.presets import platform_overrides
from wbimp_drake.output.files import write_atomically
from wbimp_drake.studies.reproduce.claims import ExperimentRuns, Run
from wbimp_drake.studies.reproduce.experiment_claims import E2_WINDOW
from wbimp_drake.studies.reproduce.shipped import scenario_file
from wbimp_drake.studies.reproduce.page import Entry
from wbimp_drake.scenario.overrides import apply_overrides
from wbimp_drake.studies.whole_body_run import run_scenario

# E2: without compensation the paper's base "changes its moving direction
# repeatedly" after the release; slower base motion than this does not count.
BASE_SPEED_FLOOR = 0.005  # m/s
ERROR_SWING = 0.002  # m: E2's TCP error oscillates when it rises and falls by more
FINE_BAND = 0.002  # m: E1's TCP settling, into 2 mm (both runs stay within 1 cm)
RUN_FIGURES = ("tcp.png", "energy.png", "joint.png", "base.png", "snapshots.png")


def base_reversals(log, after, before=np.inf):
    """How often the base's forward velocity changes sign in ``after`` < t < ``before`` (s) (E2)."""
    moving = (log.time > after) & (log.time < before) & (np.abs(log.v[:, 0]) > BASE_SPEED_FLOOR)
    signs = np.sign(log.v[moving, 0])
    return int(np.sum(signs[1:] != signs[:-1]))


def _disturbance(scenario):
    """(start, end) of the experiment's disturbance: the push, the hand or the trajectory (s)."""
    if scenario.push.is_active():
        return scenario.push.start, scenario.push.start + scenario.push.duration
    if scenario.operator_hand.is_active():
        return scenario.operator_hand.start, scenario.operator_hand.release_time()
    if scenario.tcp_motion.is_active():
        return scenario.tcp_motion.start, scenario.tcp_motion.start + scenario.tcp_motion.duration
    return 0.0, 0.0


def _release(scenario):
    return _disturbance(scenario)[1]


def error_peaks(error, floor=SETTLE_BAND, swing=ERROR_SWING):
    """How many peaks above ``floor`` the error has: rises and falls by over ``swing``
    each (m); a rise the run ends in does not count (E2)."""
    peaks, low, high, rising = 0, error[0], error[0], False
    for value in error:
        if rising and value > high:
            high = value
        elif rising and high - value > swing:
            peaks, rising, low = peaks + int(high > floor), False, value
        elif not rising and value < low:
            low = value
        elif not rising and value - low > swing:
            rising, high = True, value
    return peaks


def run_metrics(scenario, log, analysis):
    """The numbers the experiment claims read of one run (see claims.py)."""
    grip, release = _disturbance(scenario)
    time, error = analysis.time, analysis.tcp_error
    joint = log.joint_names.index(scenario.simulation.plot_joint or log.joint_names[0])
    pitch = log.q[:, log.joint_positions[joint]]
    out = np.flatnonzero(error > SETTLE_BAND)
    lo, hi = E2_WINDOW
    window = (time > lo) & (time < hi)
    at_release = min(int(np.searchsorted(time, release)), time.size - 1)
    fine = settle_time(time, error, band=FINE_BAND, after=grip)
    metrics = {
        "grip": grip, "release": release,
        "tcp_error_max": float(error.max()),
        "left_band_at": float(time[out[0]]) if out.size else None,
        "settle_fine": float(fine - grip) if np.isfinite(fine) else float("inf"),
        "pitch_swing": float(np.ptp(pitch)),
        "pitch_torque_swing": float(np.ptp(log.tau_q[:, joint])),
        "comp_torque_peak": float(np.abs(log.tau_comp[:, joint]).max()),
        "error_peaks": error_peaks(error[at_release:]),
        "rd_des_peak": np.abs(log.rd_des).max(axis=0).tolist(),
        "speed_limit": None,
        "growth_rate": float("nan"),
        "window_error_max": float("inf"), "window_reversals": 0,
        "window_base_back": 0.0, "window_base_offset": 0.0,
    }
    if scenario.admittance.max_force:
        limit = np.asarray(scenario.admittance.max_force) / np.asarray(scenario.admittance.damping)
        metrics["speed_limit"] = limit.tolist()
    if np.any(window):
        offset = np.abs(log.q[window, 0] - log.q[0, 0])
        metrics.update(
            window_error_max=float(error[window].max()),
            window_reversals=base_reversals(log, lo, hi),
            window_base_back=float(offset[0] - offset[-1]),
            window_base_offset=float(offset[0]),
        )
    return metrics


def growth_rate(scenario):
    """(the largest real part of the closed loop's poles at rest (1/s), linearized exactly,
    the platform linearized): a platform that is simulated only (type (1,2)) is
    linearized as the ideal platform."""
    if not scenario.platform.registered().traits.linearizable:
        scenario = apply_overrides(copy.deepcopy(scenario), ["platform.kind=ideal"])
    loop = build_closed_loop(scenario)
    return float(closed_loop_poles(loop, loop.create_context()).max_real), scenario.platform.kind


def _run_caption(scenario, platform, label, summary, reversals):
    return (
        f"{scenario.description} ({platform} platform), {label} compensation: {verdict_line(summary)}; "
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


def _variants(experiment, scenario):
    """[(key of ExperimentRuns.runs, label, scenario)] of the runs of an experiment."""
    variants = [
        (compensation, "with" if compensation else "without", apply_overrides(
            copy.deepcopy(scenario), [f"impedance.compensation={str(compensation).lower()}"]))
        for compensation in (True, False)
    ]
    if experiment.limited:  # with compensation and a velocity limit (admittance.max_force)
        variants.append(("limited", "limited", apply_overrides(copy.deepcopy(variants[0][2]),
                                                               list(experiment.limited))))
    return variants


def _experiment(manifest, experiment, platform, out_dir, meshcat):
    """One experiment on one platform: (its entries, the RunResult with compensation)."""
    scenario = manifest.sized(
        apply_overrides(scenario_file(experiment.scenario), platform_overrides(platform))
    )
    stem = experiment.scenario.removesuffix(".yaml").removeprefix("justin_")
    entries, results, runs = [], {}, {}
    for key, label, run in _variants(experiment, scenario):
        target = out_dir / "experiments" / f"{stem}_{platform}_{label}"
        meshcat.Delete()
        result = run_scenario(run, target, meshcat=meshcat, show_progress=False)
        if key != "limited":
            results[label] = result
        metrics = run_metrics(run, result.log, result.analysis)
        if experiment.linearize and key is False:
            metrics["growth_rate"], metrics["growth_platform"] = growth_rate(run)
        runs[key] = Run(result.summary, base_reversals(result.log, _release(run)), metrics)
        entries.append(Entry(
            section=f"Experiments on the {platform} platform",
            caption=_run_caption(run, platform, label if key != "limited" else "with (velocity-limited)",
                                 result.summary, runs[key].base_reversals),
            figures=[str((target / name).relative_to(out_dir)) for name in RUN_FIGURES],
            claims=[],
            recording=str((target / "recording.html").relative_to(out_dir)),
        ))
    outcome = ExperimentRuns(scenario, runs)
    claims = [claim(outcome) for claim in experiment.claims]
    entries.append(_comparison_entry(out_dir, stem, platform, scenario, results, claims))
    return entries, results["with"]


def experiment_study(manifest, out_dir, experiment_index, platform):
    """One experiment of the manifest on one platform model, as a reproduction task
    (studies/reproduce/schedule.py): (its entries, the last plant positions of the
    run with compensation). Its recordings come from a Meshcat of its own."""
    from pydrake.geometry import Meshcat

    experiment = manifest.experiments.experiments[experiment_index]
    entries, with_compensation = _experiment(manifest, experiment, platform, out_dir, Meshcat())
    return entries, with_compensation.log.q[-1].copy()
