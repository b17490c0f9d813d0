"""wbimp_drake.output.platform_plots: a platform run's figures, from a hand-made log."""

import types

import numpy as np
from numpy.testing import assert_allclose

from conftest import is_png
from wbimp_drake.output import platform_plots

N, WHEELS = 40, 2


def _log():
    time = np.linspace(0.0, 0.2, N)
    q = np.column_stack([time, 0.5 * time, 0.1 * time])
    r_des = np.column_stack([time, 0.5 * time + 0.001, 0.1 * time])
    wheels = np.outer(time, np.arange(1.0, WHEELS + 1))
    return types.SimpleNamespace(
        time=time, q=q, r_des=r_des,
        position_error=lambda: np.full(N, 0.001),
        wheel_positions=np.array([[0.3, 0.2], [-0.3, -0.2]]),
        steering_angles=wheels, steering_rates=wheels, steering_rate_cmd=wheels,
        drive_speeds=wheels, drive_speed_cmd=wheels,
        slip_speed=np.zeros(N), mobility=np.ones(N),
    )


def test_path_figure(tmp_path, closed_figures):
    platform_plots.plot_path(_log(), tmp_path / "path.png", title="a path", settle=0.1)
    assert is_png(tmp_path / "path.png")
    figure = closed_figures[0]
    xy, error = figure.axes[:2]
    assert (xy.get_xlabel(), xy.get_ylabel()) == ("x [m]", "y [m]")
    assert error.get_ylabel() == "position error [mm]"
    # The error in mm.
    assert_allclose(error.get_lines()[0].get_ydata(), 1.0, rtol=0, atol=1e-12)
    assert figure._suptitle.get_text() == "a path"
    assert "settle = 0.1 s" in [line.get_label() for line in error.get_lines()]


def test_steering_and_wheel_speed_figures(tmp_path, closed_figures):
    log = _log()
    platform_plots.plot_steering(log, tmp_path / "steering.png", rate_limit=6.0)
    platform_plots.plot_wheel_speeds(log, tmp_path / "speeds.png", speed_limit=20.0)
    assert is_png(tmp_path / "steering.png") and is_png(tmp_path / "speeds.png")
    steering, speeds = closed_figures
    angles, rates = steering.axes[:2]
    assert angles.get_ylabel() == "steering angle [deg]"
    assert_allclose(angles.get_lines()[1].get_ydata(), np.degrees(log.steering_angles[:, 1]),
                    rtol=0, atol=0)
    labels = [line.get_label() for line in rates.get_lines()]
    assert "wheel 0 at (+0.30, +0.20) m" in labels and "limit" in labels
    assert speeds.axes[0].get_ylabel() == "drive speed [rad/s]"
    assert speeds.axes[1].get_ylabel() == "slip speed [mm/s]"
