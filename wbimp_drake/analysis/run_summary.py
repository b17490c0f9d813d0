"""What a whole-body run's summary says: settling, peak torques, energy, the verdict."""

import numpy as np

SETTLE_BAND = 0.01  # m: "settled" is a TCP position error within 1 cm


def cumulative_integral(values, time):
    """Trapezoidal running integral, starting at 0."""
    steps = 0.5 * (values[1:] + values[:-1]) * np.diff(time)
    return np.concatenate([[0.0], np.cumsum(steps)])


def settle_time(time, error, band=SETTLE_BAND, after=0.0):
    """The first time after ``after`` from which the error stays within ``band``; nan if never."""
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


def summarize(scenario, log, run):
    """The summary.json of a whole-body run."""
    injected = cumulative_integral(run.external_power, run.time)
    disturbance_end = 0.0
    if scenario.push.is_active():
        disturbance_end = scenario.push.start + scenario.push.duration
    if scenario.tcp_motion.is_active():
        disturbance_end = max(disturbance_end, scenario.tcp_motion.start + scenario.tcp_motion.duration)
    settled = settle_time(run.time, run.tcp_error, after=disturbance_end)
    finite = all(np.all(np.isfinite(a)) for a in (log.q, log.v, log.tau_q, run.storage))
    nr = log.r_des.shape[1]
    return {
        "stable": bool(not log.diverged and finite and np.isfinite(settled)),
        "diverged": bool(log.diverged),
        "diverged_at": None if not log.diverged else float(log.diverged_at),
        "diverged_because": log.diverged_because or None,
        "tcp_error_final": float(run.tcp_error[-1]),
        "tcp_error_max": float(run.tcp_error.max()),
        "settle_time": None if not np.isfinite(settled) else settled,
        "settle_band": SETTLE_BAND,
        "max_abs_torque": max_abs_torque_by_group(scenario.robot, log),
        "max_abs_torque_per_joint": np.abs(log.tau_q).max(axis=0).tolist(),
        "base_travel_max": float(np.abs(log.q[:, :nr] - log.q[0, :nr]).max()),
        "energy_increase_max": float(np.max(run.storage - run.storage[0] - injected)),
        "all_finite": bool(finite),
        "sim_time": float(log.time[-1]),
        "wall_time": float(log.wall_time),
    }
