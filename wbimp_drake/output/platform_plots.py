"""Figures of a platform-only run (wbimp_drake.studies.platform_run), drawn with matplotlib.

Each function takes a PlatformLog and writes one PNG: the path, the steering, the
wheel speeds and slip.
"""

from __future__ import annotations

import os
import textwrap
from typing import Protocol

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402


class PlatformLogData(Protocol):
    """What the figures read of a platform run's log (studies/platform_run.py's PlatformLog)."""

    time: np.ndarray
    q: np.ndarray
    r_des: np.ndarray
    steering_angles: np.ndarray
    steering_rates: np.ndarray
    drive_speeds: np.ndarray
    steering_rate_cmd: np.ndarray
    drive_speed_cmd: np.ndarray
    slip_speed: np.ndarray
    mobility: np.ndarray
    wheel_positions: np.ndarray

    def position_error(self) -> np.ndarray: ...


_TITLE_WIDTH = 90


def _wheel_labels(positions):
    return [f"wheel {i} at ({x:+.2f}, {y:+.2f}) m" for i, (x, y) in enumerate(positions)]


def _save(figure, path, title):
    figure.suptitle(textwrap.fill(title, _TITLE_WIDTH))
    figure.savefig(path, dpi=110, format="png")
    plt.close(figure)


def plot_path(log: PlatformLogData, path: str | os.PathLike, *, title: str = "",
              settle: float | None = None) -> None:
    """The x-y path, desired (dashed) against actual, and the tracking error over time."""
    figure, (xy, error) = plt.subplots(
        1, 2, figsize=(12, 5), constrained_layout=True, gridspec_kw={"width_ratios": [1, 1.3]})
    xy.plot(log.r_des[:, 0], log.r_des[:, 1], "--", color="tab:green", label="desired")
    xy.plot(log.q[:, 0], log.q[:, 1], color="tab:blue", label="actual")
    if len(log.time):
        xy.plot(*log.q[0, 0:2], "o", color="k", label="start")
        xy.plot(*log.q[-1, 0:2], "s", color="tab:blue", label="end")
        # The heading every so often, as short arrows.
        every = max(1, len(log.time) // 20)
        theta = log.q[::every, 2]
        xy.quiver(log.q[::every, 0], log.q[::every, 1], np.cos(theta), np.sin(theta),
                  angles="xy", scale_units="width", scale=25, width=0.004, color="tab:blue",
                  alpha=0.5)
    xy.set_aspect("equal", adjustable="datalim")
    xy.set_xlabel("x [m]")
    xy.set_ylabel("y [m]")
    xy.set_title("path in the world frame")
    xy.grid(True, alpha=0.3)
    xy.legend(loc="best", fontsize="small")

    error.plot(log.time, 1000 * log.position_error(), color="tab:red",
               label="position |(x, y) - (x, y)_des|")
    yaw = error.twinx()
    yaw.plot(log.time, np.degrees(np.abs(log.q[:, 2] - log.r_des[:, 2])), color="tab:purple",
             alpha=0.7, label="heading |theta - theta_des|")
    yaw.set_ylabel("heading error [deg]", color="tab:purple")
    if settle is not None:
        error.axvline(settle, color="k", linestyle=":", label=f"settle = {settle:g} s")
    error.set_xlabel("time [s]")
    error.set_ylabel("position error [mm]", color="tab:red")
    error.set_title("tracking error")
    error.grid(True, alpha=0.3)
    lines = error.get_legend_handles_labels()
    more = yaw.get_legend_handles_labels()
    error.legend(lines[0] + more[0], lines[1] + more[1], loc="upper right", fontsize="small")
    _save(figure, path, title)


def _actual_and_commanded(axis, log, actual, commanded, limit):
    """Each wheel's actual value (solid) and command (dotted), and the +-limit."""
    for i, label in enumerate(_wheel_labels(log.wheel_positions)):
        axis.plot(log.time, actual[:, i], color=f"C{i}", label=label)
        axis.plot(log.time, commanded[:, i], ":", color=f"C{i}")
    if limit is not None:
        for sign in (1, -1):
            axis.axhline(sign * limit, color="k", linestyle="--", linewidth=0.8,
                         label="limit" if sign > 0 else None)


def plot_steering(log: PlatformLogData, path: str | os.PathLike, *, title: str = "",
                  rate_limit: float | None = None) -> None:
    """Each wheel's steering angle and steering rate (actual; commanded dotted)."""
    figure, (angles, rates) = plt.subplots(2, 1, figsize=(10, 6.5), sharex=True,
                                           constrained_layout=True)
    for i, label in enumerate(_wheel_labels(log.wheel_positions)):
        angles.plot(log.time, np.degrees(log.steering_angles[:, i]), color=f"C{i}", label=label)
    _actual_and_commanded(rates, log, log.steering_rates, log.steering_rate_cmd, rate_limit)
    angles.set_ylabel("steering angle [deg]")
    angles.set_title("steering angles")
    rates.set_ylabel("steering rate [rad/s]")
    rates.set_title("steering rates (solid actual, dotted commanded)")
    rates.set_xlabel("time [s]")
    for axis in (angles, rates):
        axis.grid(True, alpha=0.3)
        axis.legend(loc="upper right", fontsize="small", ncol=2)
    _save(figure, path, title)


def plot_wheel_speeds(log: PlatformLogData, path: str | os.PathLike, *, title: str = "",
                      speed_limit: float | None = None) -> None:
    """Each wheel's drive speed (actual; commanded dotted), the mobility and the slip."""
    figure, (speeds, slip) = plt.subplots(2, 1, figsize=(10, 6.5), sharex=True,
                                          constrained_layout=True)
    _actual_and_commanded(speeds, log, log.drive_speeds, log.drive_speed_cmd, speed_limit)
    speeds.set_ylabel("drive speed [rad/s]")
    speeds.set_title("wheel drive speeds (solid actual, dotted commanded)")
    slip.plot(log.time, 1000 * log.slip_speed, color="tab:red", label="largest wheel slip")
    slip.set_ylabel("slip speed [mm/s]", color="tab:red")
    mobility = slip.twinx()
    mobility.plot(log.time, log.mobility, color="tab:gray", alpha=0.7, label="mobility eta")
    mobility.set_ylabel("mobility eta [m/s]", color="tab:gray")
    slip.set_title("slip (least-squares residual over the wheels) and mobility")
    slip.set_xlabel("time [s]")
    speeds.legend(loc="upper right", fontsize="small", ncol=2)
    lines = slip.get_legend_handles_labels()
    more = mobility.get_legend_handles_labels()
    slip.legend(lines[0] + more[0], lines[1] + more[1], loc="upper right", fontsize="small")
    for axis in (speeds, slip):
        axis.grid(True, alpha=0.3)
    _save(figure, path, title)
