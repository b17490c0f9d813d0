"""velocity_law.py compiled for floats: numba kernels of the same functions.

One kernel per function of ``velocity_law.py`` (same name, same arithmetic in the
same order, settings unpacked into numbers), plus the wheel loops, the twist
estimator and the base servo of ``systems.py`` and ``kinematics.py``, for the fast
simulation's FastType12Platform. tests/test_fast_simulation.py holds every kernel
equal to its numpy original on random states; the numpy functions stay the
reference (and the AutoDiffXd path).

``law`` below is a tuple of the settings' numbers, in ``settings_tuple``'s order.
"""

import numba
import numpy as np

from wbimp_drake.platforms.type12.velocity_law import (
    ETA_LIMIT_RATE,
    FEEDFORWARD_SHARE,
    SPHERE_RETURN_RATE,
)
from wbimp_drake.common.jit_cache import compiled_from
from wbimp_drake.platforms.type12 import velocity_law

compiled_from(__file__, velocity_law)  # its constants are compiled in


def settings_tuple(settings):
    """(positions, length, wheel_radius, steering_rate_limit, wheel_speed_limit,
    eta_epsilon, icr_epsilon) of a VelocityLawSettings, for the kernels."""
    return (np.ascontiguousarray(settings.positions, dtype=float), float(settings.length),
            float(settings.wheel_radius), float(settings.steering_rate_limit),
            float(settings.wheel_speed_limit), float(settings.eta_epsilon),
            float(settings.icr_epsilon))


# Scalar loops rather than array expressions: the same arithmetic, and numba compiles
# them several times faster (the cold start, with an empty cache, counts).


@numba.njit(cache=True)
def contact_point_velocities(positions, v_x, v_y, omega):
    """kinematics.contact_point_velocities for the twist (v_x, v_y, omega)."""
    n = positions.shape[0]
    u = np.empty((n, 2))
    for i in range(n):
        u[i, 0] = v_x - omega * positions[i, 1]
        u[i, 1] = v_y + omega * positions[i, 0]
    return u


@numba.njit(cache=True)
def desired_scaled_acceleration(length, K_P, K_D, r_des, rd_des, rdd_des, base_state, eta,
                                direction):
    accel_W = np.empty(3)
    for k in range(3):
        accel_W[k] = (rdd_des[k] + K_D[k] * (rd_des[k] - base_state[3 + k])
                      + K_P[k] * (r_des[k] - base_state[k]))
    cos_theta, sin_theta = np.cos(base_state[2]), np.sin(base_state[2])
    v_x, v_y, omega = eta * direction[0], eta * direction[1], eta * direction[2] / length
    result = np.empty(3)
    result[0] = cos_theta * accel_W[0] + sin_theta * accel_W[1] + omega * v_y
    result[1] = -sin_theta * accel_W[0] + cos_theta * accel_W[1] - omega * v_x
    result[2] = length * accel_W[2]
    return result


@numba.njit(cache=True)
def _dot3(a, b):
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


@numba.njit(cache=True)
def mobility_rates(steering_rate_limit, eta_epsilon, eta, direction, accel_scaled):
    eta_dot = _dot3(direction, accel_scaled)
    if abs(eta) >= eta_epsilon:
        regularized_eta = eta
    else:
        regularized_eta = eta_epsilon if eta >= 0 else -eta_epsilon
    direction_dot = np.empty(3)
    for k in range(3):
        direction_dot[k] = (accel_scaled[k] - eta_dot * direction[k]) / regularized_eta
    turn_rate_squared = _dot3(direction_dot, direction_dot)
    if turn_rate_squared > steering_rate_limit ** 2:
        scale = steering_rate_limit / np.sqrt(turn_rate_squared)
        for k in range(3):
            direction_dot[k] = direction_dot[k] * scale
    return eta_dot, direction_dot


@numba.njit(cache=True)
def _planned_wheel_turning(positions, length, u, regularized_u_squared, direction_dot):
    u_dot = contact_point_velocities(
        positions, direction_dot[0], direction_dot[1], direction_dot[2] / length)
    rates = np.empty(u.shape[0])
    for i in range(u.shape[0]):
        rates[i] = (u[i, 0] * u_dot[i, 1] - u[i, 1] * u_dot[i, 0]) / regularized_u_squared[i]
    return u_dot, rates


@numba.njit(cache=True)
def plan_wheels(positions, length, steering_rate_limit, icr_epsilon, direction, direction_dot):
    """(u, u_squared, regularized_u_squared, u_dot, steering_rates, direction_dot): the
    fields of velocity_law.WheelPlan."""
    u = contact_point_velocities(positions, direction[0], direction[1], direction[2] / length)
    n = u.shape[0]
    u_squared = np.empty(n)
    regularized_u_squared = np.empty(n)
    for i in range(n):
        u_squared[i] = u[i, 0] * u[i, 0] + u[i, 1] * u[i, 1]
        regularized_u_squared[i] = u_squared[i] + icr_epsilon * icr_epsilon
    u_dot, rates = _planned_wheel_turning(positions, length, u, regularized_u_squared,
                                          direction_dot)
    fastest = 0.0
    for i in range(n):
        fastest = max(fastest, abs(rates[i]))
    allowed = FEEDFORWARD_SHARE * steering_rate_limit
    if fastest > allowed:
        slowed = np.empty(3)
        for k in range(3):
            slowed[k] = direction_dot[k] * (allowed / fastest)
        direction_dot = slowed
        u_dot, rates = _planned_wheel_turning(positions, length, u, regularized_u_squared,
                                              direction_dot)
    return u, u_squared, regularized_u_squared, u_dot, rates, direction_dot


@numba.njit(cache=True)
def _saturate(value, limit):
    return min(max(value, -limit), limit)


@numba.njit(cache=True)
def wheel_commands(wheel_radius, steering_rate_limit, wheel_speed_limit, u, u_squared,
                   regularized_u_squared, u_dot, planned_rates, steering_angle_gain,
                   steering_angles, eta, eta_dot):
    n = u.shape[0]
    steering_rate_cmd, drive_speed_cmd, drive_accel_ff = np.empty(n), np.empty(n), np.empty(n)
    for i in range(n):
        icr_weight = u_squared[i] / regularized_u_squared[i]
        cos_beta, sin_beta = np.cos(steering_angles[i]), np.sin(steering_angles[i])
        u_along = cos_beta * u[i, 0] + sin_beta * u[i, 1]
        u_across = cos_beta * u[i, 1] - sin_beta * u[i, 0]
        misalignment = 0.5 * np.arctan2(2 * u_across * u_along,
                                        u_along * u_along - u_across * u_across)
        steering_rate_cmd[i] = _saturate(
            planned_rates[i] + steering_angle_gain * icr_weight * misalignment,
            steering_rate_limit)
        drive_speed = eta * u_along / wheel_radius
        drive_speed_cmd[i] = _saturate(drive_speed, wheel_speed_limit)
        u_dot_along = cos_beta * u_dot[i, 0] + sin_beta * u_dot[i, 1]
        drive_accel = (eta_dot * u_along + eta * (steering_rate_cmd[i] * u_across + u_dot_along)
                       ) / wheel_radius
        drive_accel_ff[i] = drive_accel if abs(drive_speed) < wheel_speed_limit else 0.0
    return steering_rate_cmd, drive_speed_cmd, drive_accel_ff


@numba.njit(cache=True)
def velocity_law(law, K_P, K_D, steering_angle_gain, r_des, rd_des, rdd_des, base_state,
                 steering_angles, mobility_state):
    """(eta_dot, direction_dot, steering_rate_cmd, drive_speed_cmd, drive_accel_ff)."""
    positions, length, wheel_radius, rate_limit, speed_limit, eta_epsilon, icr_epsilon = law
    eta = mobility_state[0]
    direction_raw = mobility_state[1:4]
    norm = np.sqrt(_dot3(direction_raw, direction_raw))
    direction = np.empty(3)
    for k in range(3):
        direction[k] = direction_raw[k] / norm
    accel_scaled = desired_scaled_acceleration(
        length, K_P, K_D, r_des, rd_des, rdd_des, base_state, eta, direction)
    eta_dot, direction_dot = mobility_rates(rate_limit, eta_epsilon, eta, direction,
                                            accel_scaled)
    u, u_squared, regularized, u_dot, rates, direction_dot = plan_wheels(
        positions, length, rate_limit, icr_epsilon, direction, direction_dot)
    largest = 0.0
    for i in range(u_squared.size):
        largest = max(largest, u_squared[i])
    eta_max = wheel_radius * speed_limit / np.sqrt(largest)
    eta_dot = min(max(eta_dot, ETA_LIMIT_RATE * (-eta_max - eta)),
                  ETA_LIMIT_RATE * (eta_max - eta))
    drift = SPHERE_RETURN_RATE * (1 - _dot3(direction_raw, direction_raw))
    direction_dot_total = np.empty(3)
    for k in range(3):
        direction_dot_total[k] = direction_dot[k] + drift * direction_raw[k]
    steering_rate_cmd, drive_speed_cmd, drive_accel_ff = wheel_commands(
        wheel_radius, rate_limit, speed_limit, u, u_squared, regularized, u_dot, rates,
        steering_angle_gain, steering_angles, eta, eta_dot)
    return eta_dot, direction_dot_total, steering_rate_cmd, drive_speed_cmd, drive_accel_ff


@numba.njit(cache=True)
def platform_derivatives(law, K_P, K_D, steering_angle_gain, bandwidths, admittance, base_state,
                         platform_state):
    """d/dt of (eta, s, beta, beta_dot, phi, phi_dot): the velocity law's state and
    the wheel loops' (systems.WheelVelocityLoops), with (r_des, rd_des, rdd_des) =
    ``admittance`` and ``bandwidths`` = (steering, drive)."""
    n = (platform_state.size - 4) // 4
    eta_dot, direction_dot, steering_cmd, drive_cmd, drive_ff = velocity_law(
        law, K_P, K_D, steering_angle_gain, admittance[0:3], admittance[3:6], admittance[6:9],
        base_state, platform_state[4:4 + n], platform_state[0:4])
    result = np.empty(platform_state.size)
    result[0] = eta_dot
    for k in range(3):
        result[1 + k] = direction_dot[k]
    for i in range(n):
        steering_rate = platform_state[4 + n + i]
        drive_speed = platform_state[4 + 3 * n + i]
        result[4 + i] = steering_rate
        result[4 + n + i] = bandwidths[0] * (steering_cmd[i] - steering_rate)
        result[4 + 2 * n + i] = drive_speed
        result[4 + 3 * n + i] = drive_ff[i] + bandwidths[1] * (drive_cmd[i] - drive_speed)
    return result


@numba.njit(cache=True)
def servo_force(pinv, wheel_radius, steering_angles, drive_speeds, base_state, damping):
    """f_r of systems.BaseVelocityServo for the twist that kinematics.WheelTwistEstimator
    fits to the wheel states."""
    n = steering_angles.size
    twist = np.zeros(3)
    for i in range(n):
        rolling_speed = wheel_radius * drive_speeds[i]
        v_x, v_y = rolling_speed * np.cos(steering_angles[i]), rolling_speed * np.sin(steering_angles[i])
        for k in range(3):
            twist[k] += pinv[k, 2 * i] * v_x + pinv[k, 2 * i + 1] * v_y
    cos_theta, sin_theta = np.cos(base_state[2]), np.sin(base_state[2])
    force = np.empty(3)
    force[0] = damping[0] * (cos_theta * twist[0] - sin_theta * twist[1] - base_state[3])
    force[1] = damping[1] * (sin_theta * twist[0] + cos_theta * twist[1] - base_state[4])
    force[2] = damping[2] * (twist[2] - base_state[5])
    return force
