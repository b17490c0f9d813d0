"""wbimp_drake.platforms.base_trajectories: smooth r_des(t) and their config."""

import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

from wbimp_drake.common.errors import ConfigError
from wbimp_drake.platforms.base_trajectories import (
    BaseTrajectoryConfig,
    Circle,
    PointToPoint,
    quintic_step,
)


def test_quintic_step_by_hand():
    assert quintic_step(-1.0, 2.0) == (0.0, 0.0, 0.0)
    assert quintic_step(3.0, 2.0) == (1.0, 0.0, 0.0)
    # At the middle: s = 1/2, ds/dt = (30/16) / T, d2s/dt2 = 0.
    assert_allclose(quintic_step(1.0, 2.0), (0.5, 30 / 16 / 2.0, 0.0), rtol=0, atol=1e-15)


def _derivative(f, t, h=1e-6):
    return (f(t + h) - f(t - h)) / (2 * h)


@pytest.mark.parametrize("trajectory", [
    PointToPoint(goal=(1.0, -2.0, 0.5), duration=2.0, start=0.5),
    Circle(radius=1.5, speed=0.3, ramp=1.0, yaw_ratio=0.5),
    BaseTrajectoryConfig(kind="figure_eight").make_trajectory(),
    BaseTrajectoryConfig(kind="rotation_about_point", point=[0.3, 0.1]).make_trajectory(),
])
def test_velocity_and_acceleration_are_the_derivatives(trajectory):
    for t in (0.3, 0.9, 1.4, 2.2):
        r, rd, rdd = trajectory(t)
        assert_allclose(_derivative(lambda s: trajectory(s)[0], t), rd, rtol=0, atol=1e-6)
        assert_allclose(_derivative(lambda s: trajectory(s)[1], t), rdd, rtol=0, atol=1e-5)


def test_point_to_point_rests_at_both_ends_and_circle_starts_at_rest():
    move = PointToPoint(goal=(1.0, -2.0, 0.5), duration=2.0, start=0.5)
    for t in (0.0, 0.5):
        assert_allclose(np.concatenate(move(t)), 0.0, rtol=0, atol=0)
    r, rd, rdd = move(2.5)
    assert_allclose(r, [1.0, -2.0, 0.5], rtol=0, atol=0)
    assert_allclose(move.final(), [1.0, -2.0, 0.5], rtol=0, atol=0)
    circle = Circle(radius=1.0, speed=0.4, ramp=2.0, yaw_ratio=0.5)
    assert_allclose(np.concatenate(circle(0.0)), 0.0, rtol=0, atol=0)
    assert circle.final() is None
    # After the ramp: constant speed along the circle of radius 1.
    _, rd, _ = circle(5.0)
    assert_allclose(math.hypot(rd[0], rd[1]), 0.4, rtol=0, atol=1e-12)


@pytest.mark.parametrize("change, message", [
    ({"kind": "spiral"}, r"^base_trajectory.kind must be one of none, point_to_point, .* got 'spiral'$"),
    ({"kind": "point_to_point", "duration": 0.0}, r"^base_trajectory.duration must be > 0 \(r_des must be twice differentiable"),
    ({"kind": "point_to_point", "start": -1.0}, r"^base_trajectory.start must be >= 0"),
    ({"kind": "point_to_point", "goal": [1.0, 2.0]}, r"^base_trajectory.goal must have 3 entries"),
    ({"kind": "circle", "ramp": 0.0}, r"a circle without a ramp steps the velocity from rest"),
    ({"kind": "circle", "radius": -1.0}, r"^base_trajectory.radius must be a finite number > 0"),
    ({"kind": "figure_eight", "a": "x"}, r"^base_trajectory.a must be a number, got 'x'$"),
    ({"kind": "none", "settle": math.inf}, r"^base_trajectory.settle must be finite, got inf$"),
    ({"kind": "admittance", "mass": [1.0, 1.0], "damping": [1.0, 1.0]}, r"^base_trajectory.mass must have 3 entries"),
])
def test_bad_configs_name_the_field(change, message):
    with pytest.raises(ConfigError, match=message):
        BaseTrajectoryConfig(**change).validate()


def test_make_trajectory_of_a_kind_without_one():
    with pytest.raises(ValueError, match=r"base_trajectory.kind 'none' is not a function of time"):
        BaseTrajectoryConfig().make_trajectory()
