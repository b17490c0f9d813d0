"""E1-E3 of the reproduction: each experiment with and without compensation, on each
platform model, and the paper's view of the two runs overlaid."""

from __future__ import annotations

import copy
import dataclasses
from pathlib import Path
from typing import Protocol

import numpy as np

from wbimp_drake.analysis.energy import RunAnalysis
from wbimp_drake.analysis.run_summary import SETTLE_BAND, cumulative_integral, settle_time, verdict_line
from wbimp_drake.analysis.stability import closed_loop_poles
from wbimp_drake.control.admittance import AdmittanceConfig
from wbimp_drake.loop.closed_loop import build_closed_loop
from wbimp_drake.loop.simulation import SimulationLog
from wbimp_drake.output import plots
from wbimp_drake.platforms.presets import platform_overrides
from wbimp_drake.output.files import write_atomically
from wbimp_drake.studies.reproduce.claims import ExperimentRuns, Run
import wbimp_drake.studies.reproduce.experiment_claims as run_claims
from wbimp_drake.studies.reproduce.experiment_claims import E2_WINDOW
from wbimp_drake.studies.reproduce.shipped import scenario_file
from wbimp_drake.studies.reproduce.page import Entry
from wbimp_drake.scenario.overrides import apply_overrides
from wbimp_drake.scenario.schema import Scenario
from wbimp_drake.studies.whole_body_run import run_scenario

# E2: without compensation the paper's base "changes its moving direction
# repeatedly" after the release; slower base motion than this does not count.
BASE_SPEED_FLOOR = 0.005  # m/s
ERROR_SWING = 0.002  # m: E2's TCP error oscillates when it rises and falls by more
FINE_BAND = 0.002  # m: E3's whole transient ends when the TCP error stays within 2 mm
RUN_FIGURES = ("tcp.png", "energy.png", "joint.png", "base.png", "snapshots.png")


@dataclasses.dataclass(frozen=True)
class ExtraRun:
    """One more run of an experiment, for claims that read ExperimentRuns.runs[key]:
    the experiment's scenario, or ``scenario`` (a file of diagrams/), on the same
    platform, at the named admittance ``admittance`` (of Manifest.admittances) if
    given, with ``overrides``."""

    key: str
    overrides: tuple = ()
    scenario: str = ""
    admittance: str = ""


@dataclasses.dataclass(frozen=True)
class Experiment:
    """A scenario file simulated with and without compensation, and its claims.

    ``extra_runs``: ExtraRuns beside the two; ``linearize``: the claims read the run
    without compensation's growth rate; ``platforms``: the ones of Experiments.platforms
    it runs on (all if empty).
    """

    scenario: str
    claims: tuple
    extra_runs: tuple = ()
    linearize: bool = False
    platforms: tuple = ()

    def runs_on(self, platform: str) -> bool:
        return not self.platforms or platform in self.platforms


# E2's velocity-limited run: 0.5 m/s and 0.5 rad/s with Table 3's D_adm.
E2_SPEED_LIMIT = ("admittance.max_force=[12.0, 12.0, 4.0]",)
# E3's touch without compensation, at E3's admittance and at Table 3's.
E3_TOUCHES = (
    ExtraRun("touch", ("impedance.compensation=false",), scenario="justin_e3_touch.yaml"),
    ExtraRun("touch_table3", ("impedance.compensation=false",), scenario="justin_e3_touch.yaml",
             admittance="Table 3"),
)


# The whole null-space stack (justin_stack.yaml, which E1-E3 extend) off, for E3's touches
# as justin_e3_no_stack.yaml runs them.
NO_STACK = ("impedance.nullspace.hierarchy=single", "impedance.nullspace.self_collision.gain=0.0")
E1_CLAIMS = (run_claims.e1_reaches_target, run_claims.e1_stable_without_compensation,
             run_claims.e1_torso_pitch_swing, run_claims.e1_torso_pitch_torque_oscillation,
             run_claims.e1_tcp_oscillation, run_claims.e1_kinetic_energy_oscillation)
E2_CLAIMS = (run_claims.e2_converges_after_release, run_claims.e2_stable_without_compensation,
             run_claims.e2_base_moves_back_while_error_small, run_claims.e2_base_offset,
             run_claims.e2_more_base_reversals_without_compensation,
             run_claims.e2_error_oscillates_without_compensation, run_claims.e2_velocity_limit)
E3_CLAIMS = (run_claims.e3_transient_duration, run_claims.e3_back_fast_after_release,
             run_claims.e3_unstable_without_compensation, run_claims.e3_touch_limit_time,
             run_claims.e3_touch_below_limit_at_table3)


@dataclasses.dataclass(frozen=True)
class Experiments:
    """Every experiment on every platform model."""

    experiments: tuple = (
        Experiment("justin_e1.yaml", E1_CLAIMS),
        Experiment("justin_e2.yaml", E2_CLAIMS, extra_runs=(ExtraRun("limited", E2_SPEED_LIMIT),)),
        Experiment("justin_e3.yaml", E3_CLAIMS, extra_runs=E3_TOUCHES, linearize=True),
        # The storage balance (25) holds on the ideal platform only (rd = rd_des).
        Experiment("justin_base_turn.yaml", (run_claims.turn_storage_balance,), platforms=("ideal",)),
        # E1-E3 without the whole null-space stack, their claims as with it.
        Experiment("justin_e1_no_stack.yaml", E1_CLAIMS, platforms=("ideal",)),
        Experiment("justin_e2_no_stack.yaml", E2_CLAIMS, extra_runs=(ExtraRun("limited", E2_SPEED_LIMIT),),
                   platforms=("ideal",)),
        Experiment("justin_e3_no_stack.yaml", E3_CLAIMS, extra_runs=tuple(
            dataclasses.replace(touch, overrides=touch.overrides + NO_STACK) for touch in E3_TOUCHES),
            linearize=True, platforms=("ideal",)),
    )
    # platform kinds or presets (wbimp_drake/platforms/presets.py)
    platforms: tuple = ("ideal", "type12", "hardware_like")
    # E1's trajectory durations studied (s, experiment_choices.py)
    e1_durations: tuple = (0.5, 1.0, 2.0)
    # E3's touches studied (m) and the platform they run on (experiment_choices.py)
    e3_touches: tuple = (0.0025, 0.005, 0.01)
    e3_touch_platform: str = "hardware_like"
    # The mutation table's broken terms, labels of experiment_mutations.MUTATIONS; none: no table
    mutations: tuple = ("M_qr rdd dropped", "M_qr rdd halved", "C_qr rd dropped", "g_q dropped")


class Reproduction(Protocol):
    """What the experiments read of the reproduction's Manifest (manifest.py imports
    this module)."""

    experiments: Experiments

    def sized(self, scenario: Scenario) -> Scenario: ...

    def admittance_configs(self) -> list[tuple[str, AdmittanceConfig]]: ...


def base_reversals(log: SimulationLog, after: float, before: float = np.inf) -> int:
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


def error_peaks(error: np.ndarray, floor: float = SETTLE_BAND, swing: float = ERROR_SWING) -> int:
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


def balance_gain(analysis: RunAnalysis, after: float) -> float:
    """The most the storage function (24) gains beyond its balance (25) after ``after``
    (s; the operator's hand, whose stiff grip the logged samples resolve less well, has
    let go): the largest V(t) - V(after) - integral of (supply - dissipation), as a
    share of V's peak. Passivity allows no gain; energy the balance does not count
    (the passive torso joint's damping, the held controller) can only be lost."""
    kept = analysis.time >= after
    if np.count_nonzero(kept) < 2:
        return float("nan")
    storage, time = analysis.storage[kept], analysis.time[kept]
    residual = storage - storage[0] - cumulative_integral(analysis.power_balance[kept], time)
    peak = float(np.max(analysis.storage))
    return float(np.max(residual) / peak) if peak > 0 else float("nan")


def _rms(values):
    return float(np.sqrt(np.mean(values * values))) if values.size else float("nan")


def run_metrics(scenario: Scenario, log: SimulationLog, analysis: RunAnalysis) -> dict:
    """The numbers the experiment claims read of one run (see claims.py)."""
    grip, release = _disturbance(scenario)
    time, error = analysis.time, analysis.tcp_error
    joint = log.joint_names.index(scenario.simulation.plot_joint or log.joint_names[0])
    pitch = log.q[:, log.joint_positions[joint]]
    out = np.flatnonzero(error > SETTLE_BAND)
    lo, hi = E2_WINDOW
    window = (time > lo) & (time < hi)
    at_release = min(int(np.searchsorted(time, release)), time.size - 1)
    fine = settle_time(time, error, band=FINE_BAND, after=release)
    after = time >= release
    after_log = log.time >= release
    metrics = {
        "grip": grip, "release": release,
        "tcp_error_max": float(error.max()),
        "left_band_at": float(time[out[0]]) if out.size else None,
        # From the end of the disturbance (E1's trajectory, E3's release).
        "settle_fine": float(fine - release) if np.isfinite(fine) else float("inf"),
        "after_rms": _rms(error[after]),
        "after_kinetic_peak": float(analysis.kinetic[after].max()) if np.any(after) else float("nan"),
        "balance_gain": balance_gain(analysis, release),
        "yaw_rate_peak": float(np.abs(log.v[:, log.r_des.shape[1] - 1]).max()),
        "pitch_swing": float(np.ptp(pitch)),
        # Fig. 8: with compensation "only the inevitable peaks during the acceleration and
        # deceleration phase" of the trajectory; the oscillation is what comes after it,
        # about the torque the joint ends at.
        "pitch_torque_oscillation": _rms(log.tau_q[after_log, joint] - log.tau_q[-1, joint]),
        "pitch_torque_peak": float(np.abs(log.tau_q[:, joint]).max()),
        "pitch_torque_limit": float(scenario.robot.torque_limits.get(log.joint_names[joint], np.inf)),
        "touch": float(np.linalg.norm(scenario.operator_hand.displacement)),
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


def growth_rate(scenario: Scenario) -> tuple[float, str]:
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


def _on_platform(manifest, name, platform):
    return manifest.sized(apply_overrides(scenario_file(name), platform_overrides(platform)))


def _variants(manifest, experiment, scenario, platform):
    """[(key of ExperimentRuns.runs, label, scenario)] of the runs of an experiment."""
    variants = [
        (compensation, "with" if compensation else "without", apply_overrides(
            copy.deepcopy(scenario), [f"impedance.compensation={str(compensation).lower()}"]))
        for compensation in (True, False)
    ]
    admittances = dict(manifest.admittance_configs())
    for extra in experiment.extra_runs:
        run = (_on_platform(manifest, extra.scenario, platform) if extra.scenario
               else copy.deepcopy(scenario))
        if extra.admittance:
            run.admittance = copy.deepcopy(admittances[extra.admittance])
        variants.append((extra.key, extra.key, apply_overrides(run, list(extra.overrides))))
    return variants


_EXTRA_LABELS = {"limited": "with (velocity-limited)", "touch": "touch without",
                 "touch_table3": "touch at Table 3's admittance without"}


def _experiment(manifest, experiment, platform, out_dir, meshcat):
    """One experiment on one platform: (its entries, the RunResult with compensation)."""
    scenario = _on_platform(manifest, experiment.scenario, platform)
    stem = experiment.scenario.removesuffix(".yaml").removeprefix("justin_")
    entries, results, runs = [], {}, {}
    for key, label, run in _variants(manifest, experiment, scenario, platform):
        target = out_dir / "experiments" / f"{stem}_{platform}_{label}"
        meshcat.Delete()
        result = run_scenario(run, target, meshcat=meshcat, show_progress=False)
        if key in (True, False):
            results[label] = result
        metrics = run_metrics(run, result.log, result.analysis)
        if experiment.linearize and key is False:
            metrics["growth_rate"], metrics["growth_platform"] = growth_rate(run)
        runs[key] = Run(result.summary, base_reversals(result.log, _release(run)), metrics)
        entries.append(Entry(
            section=f"Experiments on the {platform} platform",
            caption=_run_caption(run, platform, _EXTRA_LABELS.get(key, label), result.summary,
                                 runs[key].base_reversals),
            figures=[str((target / name).relative_to(out_dir)) for name in RUN_FIGURES],
            claims=[],
            recording=str((target / "recording.html").relative_to(out_dir)),
        ))
    outcome = ExperimentRuns(scenario, runs)
    claims = [claim(outcome) for claim in experiment.claims]
    entries.append(_comparison_entry(out_dir, stem, platform, scenario, results, claims))
    return entries, results["with"]


def experiment_study(manifest: Reproduction, out_dir: Path, experiment_index: int, platform: str
                     ) -> tuple[list[Entry], np.ndarray]:
    """One experiment of the manifest on one platform model, as a reproduction task
    (studies/reproduce/schedule.py): (its entries, the last plant positions of the
    run with compensation). Its recordings come from a Meshcat of its own."""
    from pydrake.geometry import Meshcat

    experiment = manifest.experiments.experiments[experiment_index]
    entries, with_compensation = _experiment(manifest, experiment, platform, out_dir, Meshcat())
    return entries, with_compensation.log.q[-1].copy()
