"""wbimp_drake.platforms.type12.velocity_law: the platform's velocity law's pieces."""

import numba
import numpy as np
from numpy.testing import assert_allclose
from pydrake.autodiffutils import ExtractGradient, ExtractValue, InitializeAutoDiff

from wbimp_drake.platforms.type12.config import Type12Config
from wbimp_drake.platforms.type12.velocity_law import (
    VelocityLawResult,
    VelocityLawSettings,
    desired_scaled_acceleration,
    mobility_rates,
    velocity_law,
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


def _random_inputs(seed, count):
    """Random law inputs, a quarter of them with eta below eta_epsilon (standstill)."""
    rng = np.random.default_rng(seed)
    for k in range(count):
        mobility = np.r_[rng.normal() * (0.01 if k % 4 == 0 else 1.0), rng.normal(size=3)]
        yield (rng.uniform(1, 50, 3), rng.uniform(1, 20, 3), rng.uniform(1, 60),
               rng.normal(size=3), rng.normal(size=3), rng.normal(size=3) * 3,
               rng.normal(size=6), rng.uniform(-2, 2, 4), mobility)


def test_the_compiled_law_equals_the_numpy_law():
    """One source: numba's compilation of velocity_law equals numpy running it, the
    steering and speed limits exercised."""
    compiled = numba.njit(cache=True)(velocity_law)
    clipped = standstill = 0
    for inputs in _random_inputs(seed=6, count=40):
        expected, result = velocity_law(SETTINGS, *inputs), compiled(SETTINGS, *inputs)
        assert type(result) is VelocityLawResult
        for mine, theirs in zip(result, expected):
            assert_allclose(mine, theirs, rtol=1e-13, atol=1e-13)
        clipped += np.any(np.abs(expected.steering_rate_cmd) >= SETTINGS.steering_rate_limit)
        standstill += abs(inputs[-1][0]) < SETTINGS.eta_epsilon
    assert clipped and standstill


def test_the_law_carries_autodiff():
    """On AutoDiffXd the law's values are the float law's, and its derivatives those
    of central differences (away from the limits' kinks)."""
    K_P, K_D, gain = np.full(3, 4.0), np.full(3, 3.0), 5.0
    r_des, rd_des, rdd_des = np.array([0.1, -0.05, 0.02]), np.zeros(3), np.zeros(3)
    base_state, steering = np.zeros(6), np.array([0.1, -0.1, 0.05, 0.0])
    mobility = np.array([0.3, 1.0, 0.1, 0.05])

    def law(mobility):
        return velocity_law(SETTINGS, K_P, K_D, gain, r_des, rd_des, rdd_des, base_state,
                            steering, mobility)

    result = law(InitializeAutoDiff(mobility).ravel())
    floats = law(mobility)
    assert_allclose(ExtractValue(result.steering_rate_cmd).ravel(), floats.steering_rate_cmd,
                    rtol=1e-14, atol=1e-14)
    step, numeric = 1e-6, []
    for k in range(4):
        e = np.eye(4)[k] * step
        numeric.append((law(mobility + e).drive_speed_cmd - law(mobility - e).drive_speed_cmd)
                       / (2 * step))
    gradient = ExtractGradient(result.drive_speed_cmd)
    assert np.abs(gradient).max() > 0.1
    assert_allclose(gradient, np.array(numeric).T, rtol=1e-6, atol=1e-7)
