"""What a whole-body run's summary says: settling, peak torques, energy, the verdict.

The verdict of a run is one of VERDICTS, judged from the decay of its motion after
the last disturbance (the TCP trajectory, the push or the operator's hand):

- "undetermined": the run is too short to judge. It must last JUDGE_WINDOW seconds
  after the last disturbance ends (MIN_WINDOWS envelope windows of ENVELOPE_WINDOW
  s, analysis/decay.py); the reason says which of the trajectory, the push and the
  judge window the run cut, and how long it must be. Also "undetermined": a run in
  which nothing moves after the last disturbance (no decay to fit).
- "saturated": the run stopped at a joint's torque limit (robot.torque_limits) without
  energy growth: the storage function of eq. (24) never rose above its start plus
  the energy the push injected by more than ENERGY_GROWTH_TOLERANCE. A static
  overload, not an instability; the reason names the joint.
- "unstable": the run stopped at another limit (or at a torque limit with energy
  growth), a signal is not finite, the envelope of the TCP error, of the joint speeds
  or of the base speeds grows (fitted rate above GROWTH_TOLERANCE by one standard
  error of the fit), the joint or base speeds are sustained (their rate known to
  within GROWTH_TOLERANCE, and not below it), or the TCP error ends outside
  SETTLE_BAND.
  Pressed against a surface (environment:), the TCP error is its part along the
  surface: the pressing offset along the normal is the contact's rest state.
- "stable": the envelopes of the joint and base speeds decay (fitted rate below
  -GROWTH_TOLERANCE by one standard error, or down to rest), the TCP error's does
  not grow (it may keep a static offset) and ends within SETTLE_BAND.
- "undetermined" too when a speed's envelope wanders: its rate is neither clearly
  above nor clearly below the tolerance band, and the fit is not sure enough to call
  it sustained.

The envelopes are fitted over the later half of the time after the last disturbance
(at least MIN_WINDOWS windows, analysis/decay.py); the summary reports the largest
fitted rate as ``growth_rate`` (1/s) with its ``growth_window`` (s), each signal's
rate, and beside them the rate that the linearized loop predicts at the run's
admittance and final posture, continuous and sampled at the control period
(analysis/predicted_rate.py).
"""

from __future__ import annotations


import numpy as np

from wbimp_drake.analysis.decay import ENVELOPE_WINDOW, MIN_WINDOWS, Decay, fit_decay
from wbimp_drake.environment.wiping import meander_end
from wbimp_drake.analysis.energy import RunAnalysis
from wbimp_drake.loop.simulation import SimulationLog
from wbimp_drake.robot.config import RobotConfig
from wbimp_drake.scenario.schema import Scenario

SETTLE_BAND = 0.01  # m: "settled" is a TCP position error within 1 cm
# s: a run is judged only if it lasts this long after its last disturbance ends.
JUDGE_WINDOW = MIN_WINDOWS * ENVELOPE_WINDOW
# 1/s: an envelope grows above this rate and decays below its negative.
GROWTH_TOLERANCE = 0.01
# J: energy growth of a torque-limit stop that still counts as saturation, and its
# share of the largest energy in the run (the energy balance is integrated numerically).
ENERGY_GROWTH_TOLERANCE = 1e-6
ENERGY_GROWTH_SHARE = 1e-3
VERDICTS = ("stable", "unstable", "saturated", "undetermined")
# The signals whose envelopes are fitted: the TCP error may keep a static offset,
# the speeds must decay.
DECAYING_SIGNALS = ("joint_speed", "base_speed")


def cumulative_integral(values: np.ndarray, time: np.ndarray) -> np.ndarray:
    """Trapezoidal running integral, starting at 0."""
    steps = 0.5 * (values[1:] + values[:-1]) * np.diff(time)
    return np.concatenate([[0.0], np.cumsum(steps)])


def settle_time(time: np.ndarray, error: np.ndarray, band: float = SETTLE_BAND,
                after: float = 0.0) -> float:
    """The first time after ``after`` from which the error stays within ``band``.

    nan if the error never settles, or if no sample comes at or after ``after``
    (nothing then shows the error settled): the result is never after time[-1].
    """
    time, error = np.asarray(time), np.asarray(error)
    if time.size == 0 or time[-1] < after:
        return float("nan")
    outside = np.flatnonzero((error > band) & (time >= after))
    if outside.size == 0:
        return float(max(after, time[0]))
    last = outside[-1]
    return float(time[last + 1]) if last + 1 < time.size else float("nan")


def max_abs_torque_by_group(robot_config: RobotConfig, log: SimulationLog) -> dict[str, float]:
    """Largest |tau| in each of robot.joint_groups (all upper-body joints if none)."""
    peaks = np.abs(log.tau_q).max(axis=0)
    if not robot_config.joint_groups:
        return {"upper_body": float(peaks.max())}
    names = log.joint_names
    return {
        group: float(max(peaks[names.index(name)] for name in members))
        for group, members in robot_config.joint_groups.items()
    }


def disturbance_ends(scenario: Scenario, log: SimulationLog | None = None
                     ) -> dict[str, float | None]:
    """When the TCP trajectory and the push end (s), None for one that is inactive.
    The wiping meander (environment.wiping) is the trajectory; its end depends on the
    desired TCP at the start, which ``log`` holds (without it, the meander is not known)."""
    trajectory = push = None
    if scenario.environment.wipes():
        if log is not None:
            trajectory = meander_end(scenario.environment, np.asarray(log.tcp_des)[0, :3])
    elif scenario.tcp_motion.is_active():
        trajectory = scenario.tcp_motion.start + scenario.tcp_motion.duration
    if scenario.push.is_active():
        push = scenario.push.start + scenario.push.duration
    elif scenario.operator_hand.is_active():  # the hand's release ends its disturbance
        push = scenario.operator_hand.release_time()
    return {"trajectory": trajectory, "push": push}


def last_disturbance_end(scenario: Scenario, log: SimulationLog | None = None) -> float:
    """When the last disturbance ends (s); 0 without any (``log``: disturbance_ends')."""
    return max([0.0] + [t for t in disturbance_ends(scenario, log).values() if t is not None])


def cut_parts(scenario: Scenario, end_time: float, log: SimulationLog | None = None
              ) -> dict[str, bool]:
    """Which of the trajectory, the push and the judge window a run ending at
    ``end_time`` cut short (see the module docstring; ``log``: disturbance_ends')."""
    ends = disturbance_ends(scenario, log)
    return {
        "trajectory": ends["trajectory"] is not None and end_time < ends["trajectory"],
        "push": ends["push"] is not None and end_time < ends["push"],
        # A small slack: the last logged sample lands on the duration up to rounding.
        "judge_window": end_time < last_disturbance_end(scenario, log) + JUDGE_WINDOW - 1e-9,
    }


def judged_tcp_error(scenario: Scenario, log: SimulationLog, run: RunAnalysis) -> np.ndarray:
    """The TCP error the verdict reads (m): |p_WT - p_des|, or, pressed against a
    surface (environment:), its part along the surface: the normal part holds the
    pressing offset, which is the contact's rest state, not an error."""
    if not scenario.environment.is_active():
        return np.asarray(run.tcp_error)
    normal = scenario.environment.surface.unit_normal()
    error = np.asarray(run.tcp_position, dtype=float) - np.asarray(log.tcp_des, dtype=float)[:, :3]
    return np.linalg.norm(error - np.outer(error @ normal, normal), axis=1)


def motion_signals(scenario: Scenario, log: SimulationLog, run: RunAnalysis) -> dict[str, np.ndarray]:
    """{name: signal} of the envelopes the verdict fits: the TCP error (m,
    judged_tcp_error), the norm of the upper body's velocities and that of the base's."""
    nr = log.r_des.shape[1]
    return {
        "tcp_error": judged_tcp_error(scenario, log, run),
        "joint_speed": np.linalg.norm(log.v[:, nr:], axis=1),
        "base_speed": np.linalg.norm(log.v[:, :nr], axis=1),
    }


def fit_motion(scenario: Scenario, log: SimulationLog,
               run: RunAnalysis) -> dict[str, Decay | None]:
    """{name: analysis.decay.Decay (None for a run too short)} of each motion signal."""
    start = last_disturbance_end(scenario, log)
    return {name: fit_decay(log.time, signal, start)
            for name, signal in motion_signals(scenario, log, run).items()}


def _saturation(log, run):
    """(the joint whose torque limit stopped the run, the energy growth (J)) when the
    run stopped there without energy growth; None otherwise."""
    from wbimp_drake.loop.monitor import torque_limit_joint

    joint = torque_limit_joint(log.diverged_because)
    if joint is None or not np.all(np.isfinite(run.storage)):
        return None
    injected = cumulative_integral(run.external_power, run.time)
    growth = float(np.max(run.storage - run.storage[0] - injected))
    scale = max(np.abs(run.storage - run.storage[0]).max(), np.abs(injected).max())
    return (joint, growth) if growth <= max(ENERGY_GROWTH_TOLERANCE, ENERGY_GROWTH_SHARE * scale) else None


def _finite(log, run):
    return all(np.all(np.isfinite(a)) for a in (log.q, log.v, log.tau_q, run.storage))


def _stopped(log, run):
    """The verdict of a run that stopped at a limit or is not finite."""
    saturation = _saturation(log, run) if log.diverged else None
    if saturation is not None:
        joint, growth = saturation
        return "saturated", (f"{joint} reached its torque limit at t = {log.diverged_at:.3f} s "
                             f"without energy growth ({growth:.2g} J)")
    if log.diverged:
        return "unstable", f"stopped at t = {log.diverged_at:.3f} s: {log.diverged_because}"
    return "unstable", "a signal is not finite"


def _cut_reason(scenario, log):
    cut = cut_parts(scenario, float(log.time[-1]), log)
    if not any(cut.values()):
        return None
    parts = [name for name in ("trajectory", "push") if cut[name]] or ["judge window"]
    return (
        f"the run ends at {log.time[-1]:.3f} s, which cuts the {' and the '.join(parts)}: "
        f"a verdict needs the run to last until {JUDGE_WINDOW:g} s after the last "
        f"disturbance ends ({last_disturbance_end(scenario, log) + JUDGE_WINDOW:.3f} s)"
    )


SIGNAL_NAMES = {"tcp_error": "TCP error", "joint_speed": "joint speed", "base_speed": "base speed"}


def _describe(name, decay):
    if decay.growth_rate is None:
        return f"the {SIGNAL_NAMES[name]}"
    a, b = decay.window
    return f"the {SIGNAL_NAMES[name]} ({decay.growth_rate:+.3f} 1/s over {a:.2f}-{b:.2f} s)"


def _from_decay(decays, settled):
    """The verdict of a run long enough to judge, from its envelopes."""
    if not any(decay.moved for decay in decays.values()):
        return "undetermined", "nothing moves after the last disturbance: no decay to fit"
    growing = {name: d for name, d in decays.items() if d.grows(GROWTH_TOLERANCE)}
    if growing:
        name = max(growing, key=lambda n: growing[n].growth_rate)
        return "unstable", f"{_describe(name, growing[name])} grows"
    moving = [name for name in DECAYING_SIGNALS
              if decays[name].moved and not decays[name].decays(GROWTH_TOLERANCE)]
    for name in moving:
        if decays[name].growth_rate is None or decays[name].sustained(GROWTH_TOLERANCE):
            return "unstable", f"{_describe(name, decays[name])} does not decay"
    if moving:
        name = moving[0]
        return "undetermined", (
            f"{_describe(name, decays[name])} neither decays nor grows measurably (standard "
            f"error {decays[name].rate_error:.3f} 1/s): a longer run will tell")
    if not np.isfinite(settled):
        return "unstable", f"the motion decays but the TCP error ends outside the {SETTLE_BAND:g} m band"
    return "stable", "the motion decays and the TCP error ends within the band"


def verdict(scenario: Scenario, log: SimulationLog, run: RunAnalysis, settled: float,
            decays: dict[str, Decay | None] | None = None) -> tuple[str, str]:
    """(verdict, the reason for it); see the module docstring. ``decays``: fit_motion's
    (fitted here if None)."""
    if log.diverged or not _finite(log, run):
        return _stopped(log, run)
    cut = _cut_reason(scenario, log)
    if cut is not None:
        return "undetermined", cut
    decays = fit_motion(scenario, log, run) if decays is None else decays
    return _from_decay(decays, settled)


def peak_push_force(log: SimulationLog) -> float:
    """The largest |force| the push applied over the run (N)."""
    if log.push_force.size == 0:
        return 0.0
    return float(np.linalg.norm(log.push_force, axis=1).max())


def _growth(decays):
    """(largest fitted rate, its window) among the signals that still move, or Nones."""
    fitted = [d for d in decays.values() if d is not None and d.growth_rate is not None and not d.at_rest]
    if not fitted:
        return None, None
    decay = max(fitted, key=lambda d: d.growth_rate)
    return decay.growth_rate, [float(t) for t in decay.window]


def summarize(scenario: Scenario, log: SimulationLog, run: RunAnalysis, *,
              predict: bool = True) -> dict:
    """The summary.json of a whole-body run; ``predict``: also linearize the loop for
    the predicted rates (analysis/predicted_rate.py)."""
    injected = cumulative_integral(run.external_power, run.time)
    settled = settle_time(run.time, judged_tcp_error(scenario, log, run),
                          after=last_disturbance_end(scenario, log))
    finite = _finite(log, run)
    decays = fit_motion(scenario, log, run) if finite else {}
    judged, because = verdict(scenario, log, run, settled, decays)
    if judged == "undetermined":
        settled = float("nan")
    rate, window = _growth({k: d for k, d in decays.items() if d is not None})
    nr = log.r_des.shape[1]
    predicted = None
    if predict:
        from wbimp_drake.analysis.predicted_rate import predicted_rates

        predicted = predicted_rates(scenario, log.q[-1] if finite and not log.diverged else None)
    return {
        "stable": judged == "stable",
        "verdict": judged,
        "verdict_because": because,
        "undetermined_because": because if judged == "undetermined" else None,
        "cut": cut_parts(scenario, float(log.time[-1]), log),
        "growth_rate": rate,
        "growth_window": window,
        "growth_rates": {name: None if d is None else d.growth_rate for name, d in decays.items()},
        "predicted_growth_rate": predicted,
        "diverged": bool(log.diverged),
        "diverged_at": None if not log.diverged else float(log.diverged_at),
        "diverged_because": log.diverged_because or None,
        "tcp_error_final": float(run.tcp_error[-1]),
        "tcp_error_max": float(run.tcp_error.max()),
        "settle_time": None if not np.isfinite(settled) else settled,
        "settle_band": SETTLE_BAND,
        "judge_window": JUDGE_WINDOW,
        "push_force_peak": peak_push_force(log),
        "max_abs_torque": max_abs_torque_by_group(scenario.robot, log),
        "max_abs_torque_per_joint": np.abs(log.tau_q).max(axis=0).tolist(),
        "base_travel_max": float(np.abs(log.q[:, :nr] - log.q[0, :nr]).max()),
        "energy_increase_max": float(np.max(run.storage - run.storage[0] - injected)),
        "all_finite": bool(finite),
        "sim_time": float(log.time[-1]),
        "wall_time": float(log.wall_time),
    }


VERDICT_WORDS = {"stable": "stable", "unstable": "NOT stable", "saturated": "saturated",
                 "undetermined": "undetermined"}


def _rate(value):
    return "n/a" if value is None else f"{value:+.3f} 1/s"


def verdict_line(summary: dict) -> str:
    """The verdict in words with its reason, the fitted rate and the predicted ones."""
    line = f"{VERDICT_WORDS[summary['verdict']]} ({summary['verdict_because']})"
    if summary["growth_rate"] is not None:
        a, b = summary["growth_window"]
        line += f"; growth rate {_rate(summary['growth_rate'])} over {a:.2f}-{b:.2f} s"
    predicted = summary.get("predicted_growth_rate")
    if predicted and predicted["continuous"] is not None:
        line += f"; linearized: {_rate(predicted['continuous'])} continuous"
        if predicted["sampled"] is not None:
            line += f", {_rate(predicted['sampled'])} sampled at {predicted['sampled_period']:g} s"
        elif predicted["unavailable_because"]:
            line += f", sampled n/a ({predicted['unavailable_because']})"
    elif predicted:
        line += f"; linearized: n/a ({predicted['unavailable_because']})"
    return line
