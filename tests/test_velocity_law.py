"""wbimp_drake.platforms.type12.velocity_law: the platform's velocity law's pieces."""

import numpy as np
from numpy.testing import assert_allclose

from wbimp_drake.platforms.type12.config import Type12Config
from wbimp_drake.platforms.type12.velocity_law import (
    VelocityLawSettings,
    desired_scaled_acceleration,
    mobility_rates,
)

SETTINGS = VelocityLawSettings.from_config(Type12Config())


def test_desired_scaled_acceleration_at_rest_aligned_with_the_world():
    K_P, K_D = np.array([4.0, 4.0, 4.0]), np.array([2.0, 2.0, 2.0])
    state = np.zeros(6)
    r_des = np.array([0.5, -0.25, 0.1])
    accel = desired_scaled_acceleration(2.0, K_P, K_D, r_des, np.zeros(3), np.zeros(3), state,
                                        0.0, np.array([1.0, 0.0, 0.0]))
    # K_P (r_des - r), theta scaled by the length 2.
    assert_allclose(accel, [2.0, -1.0, 0.8], rtol=0, atol=1e-15)


def test_desired_scaled_acceleration_in_a_turned_moving_frame():
    state = np.array([0.0, 0.0, np.pi / 2, 0.0, 0.0, 0.0])
    rdd_des = np.array([1.0, 0.0, 0.0])
    # Moving along body x at eta = 1 while turning: s = (1, 0, L) / |.|, L = 1.
    direction = np.array([1.0, 0.0, 1.0]) / np.sqrt(2.0)
    accel = desired_scaled_acceleration(1.0, np.zeros(3), np.zeros(3), np.zeros(3), np.zeros(3),
                                        rdd_des, state, 1.0, direction)
    v_x, omega = direction[0], direction[2]
    # World +x is body -y at theta = pi/2; the frame's turning adds (omega v_y, -omega v_x).
    assert_allclose(accel, [0.0, -1.0 - omega * v_x, 0.0], rtol=0, atol=1e-15)


def test_mobility_rates_split_along_and_across_the_direction():
    direction = np.array([1.0, 0.0, 0.0])
    eta_dot, direction_dot = mobility_rates(SETTINGS, 1.0, direction, np.array([0.3, 0.2, 0.0]))
    assert_allclose(eta_dot, 0.3, rtol=0, atol=0)
    assert_allclose(direction_dot, [0.0, 0.2, 0.0], rtol=0, atol=1e-15)
    assert abs(direction @ direction_dot) < 1e-15


def test_mobility_rates_regularized_at_standstill_and_rate_limited():
    direction = np.array([1.0, 0.0, 0.0])
    small = 1e-3 * np.array([0.0, 1.0, 0.0])
    _, direction_dot = mobility_rates(SETTINGS, 0.0, direction, small)
    assert_allclose(direction_dot, small / SETTINGS.eta_epsilon, rtol=1e-14, atol=0)
    _, direction_dot = mobility_rates(SETTINGS, -1e-4, direction, small)
    assert_allclose(direction_dot, -small / SETTINGS.eta_epsilon, rtol=1e-14, atol=0)
    _, limited = mobility_rates(SETTINGS, 0.0, direction, np.array([0.0, 5.0, 0.0]))
    assert_allclose(np.linalg.norm(limited), SETTINGS.steering_rate_limit, rtol=1e-14, atol=0)
