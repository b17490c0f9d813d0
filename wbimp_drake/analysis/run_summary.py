"""What a whole-body run's summary says: settling, peak torques, energy, the verdict.

The verdict of a run is one of VERDICTS:

- "unstable": the run diverged (stopped at a limit), a signal is not finite, or the
  TCP error is outside SETTLE_BAND at the end of a run long enough to judge;
- "stable": none of these, and the TCP error stays within SETTLE_BAND from some time
  after the disturbances to the end of a run long enough to judge;
- "undetermined": the run is too short to judge. A run is long enough to judge when
  it lasts the *settle window*: until SETTLE_WINDOW seconds after the last
  disturbance (the TCP trajectory or the push) has ended. The summary then says
  which of the trajectory, the push and the settle window the run cut, and has no
  settle time.
"""

import numpy as np

SETTLE_BAND = 0.01  # m: "settled" is a TCP position error within 1 cm
# s: a run is judged only if it lasts this long after its last disturbance ends.
SETTLE_WINDOW = 1.0
VERDICTS = ("stable", "unstable", "undetermined")


def cumulative_integral(values, time):
    """Trapezoidal running integral, starting at 0."""
    steps = 0.5 * (values[1:] + values[:-1]) * np.diff(time)
    return np.concatenate([[0.0], np.cumsum(steps)])


def settle_time(time, error, band=SETTLE_BAND, after=0.0):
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


def max_abs_torque_by_group(robot_config, log):
    """Largest |tau| in each of robot.joint_groups (all upper-body joints if none)."""
    peaks = np.abs(log.tau_q).max(axis=0)
    if not robot_config.joint_groups:
        return {"upper_body": float(peaks.max())}
    names = log.joint_names
    return {
        group: float(max(peaks[names.index(name)] for name in members))
        for group, members in robot_config.joint_groups.items()
    }


def disturbance_ends(scenario):
    """When the TCP trajectory and the push end (s), None for one that is inactive."""
    trajectory = push = None
    if scenario.tcp_motion.is_active():
        trajectory = scenario.tcp_motion.start + scenario.tcp_motion.duration
    if scenario.push.is_active():
        push = scenario.push.start + scenario.push.duration
    elif scenario.operator_hand.is_active():  # the hand's release ends its disturbance
        push = scenario.operator_hand.release_time()
    return {"trajectory": trajectory, "push": push}


def cut_parts(scenario, end_time):
    """Which of the trajectory, the push and the settle window a run ending at
    ``end_time`` cut short (see the module docstring)."""
    ends = disturbance_ends(scenario)
    last = max([0.0] + [t for t in ends.values() if t is not None])
    return {
        "trajectory": ends["trajectory"] is not None and end_time < ends["trajectory"],
        "push": ends["push"] is not None and end_time < ends["push"],
        # A small slack: the last logged sample lands on the duration up to rounding.
        "settle_window": end_time < last + SETTLE_WINDOW - 1e-9,
    }


def verdict(scenario, log, run, settled):
    """(verdict, the reason it is undetermined or None); see the module docstring."""
    finite = all(np.all(np.isfinite(a)) for a in (log.q, log.v, log.tau_q, run.storage))
    if log.diverged or not finite:
        return "unstable", None
    cut = cut_parts(scenario, float(log.time[-1]))
    if any(cut.values()):
        ends = disturbance_ends(scenario)
        last = max([0.0] + [t for t in ends.values() if t is not None])
        parts = [name for name in ("trajectory", "push") if cut[name]] or ["settle window"]
        return "undetermined", (
            f"the run ends at {log.time[-1]:.3f} s, which cuts the {' and the '.join(parts)}: "
            f"a verdict needs the run to last until {SETTLE_WINDOW:g} s after the last "
            f"disturbance ends ({last + SETTLE_WINDOW:.3f} s)"
        )
    return ("stable" if np.isfinite(settled) else "unstable"), None


def peak_push_force(log):
    """The largest |force| the push applied over the run (N)."""
    if log.push_force.size == 0:
        return 0.0
    return float(np.linalg.norm(log.push_force, axis=1).max())


def summarize(scenario, log, run):
    """The summary.json of a whole-body run."""
    injected = cumulative_integral(run.external_power, run.time)
    disturbance_end = max([0.0] + [t for t in disturbance_ends(scenario).values() if t is not None])
    settled = settle_time(run.time, run.tcp_error, after=disturbance_end)
    finite = all(np.all(np.isfinite(a)) for a in (log.q, log.v, log.tau_q, run.storage))
    judged, undetermined_because = verdict(scenario, log, run, settled)
    if judged == "undetermined":
        settled = float("nan")
    nr = log.r_des.shape[1]
    return {
        "stable": judged == "stable",
        "verdict": judged,
        "undetermined_because": undetermined_because,
        "cut": cut_parts(scenario, float(log.time[-1])),
        "diverged": bool(log.diverged),
        "diverged_at": None if not log.diverged else float(log.diverged_at),
        "diverged_because": log.diverged_because or None,
        "tcp_error_final": float(run.tcp_error[-1]),
        "tcp_error_max": float(run.tcp_error.max()),
        "settle_time": None if not np.isfinite(settled) else settled,
        "settle_band": SETTLE_BAND,
        "settle_window": SETTLE_WINDOW,
        "push_force_peak": peak_push_force(log),
        "max_abs_torque": max_abs_torque_by_group(scenario.robot, log),
        "max_abs_torque_per_joint": np.abs(log.tau_q).max(axis=0).tolist(),
        "base_travel_max": float(np.abs(log.q[:, :nr] - log.q[0, :nr]).max()),
        "energy_increase_max": float(np.max(run.storage - run.storage[0] - injected)),
        "all_finite": bool(finite),
        "sim_time": float(log.time[-1]),
        "wall_time": float(log.wall_time),
    }
