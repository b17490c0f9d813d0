"""The type (1,2) platform's velocity law as pure functions (docs/architecture.md, section 6).

A dynamic feedback linearization in the spirit of Giordano et al. (2009): from the
desired base motion, the measured base state, the wheels' steering angles and the
law's own state (the mobility eta and the direction of motion s), it gives the
derivatives of that state and a steering rate and drive speed per wheel.
``Type12VelocityController`` (``systems.py``) is the LeafSystem around it. Every
function is ``jitable`` (common/jit.py): numpy runs it on float and AutoDiffXd
arrays alike, and numba compiles the same source for the fast simulation's
FastType12Platform (``velocity_law_kernels.py``).
"""

from typing import NamedTuple

import numpy as np

from wbimp_drake.common.jit import jitable
from wbimp_drake.common.jit_cache import compiled_from
from wbimp_drake.common.scalars import saturate
from wbimp_drake.platforms.type12.config import Type12Config
from wbimp_drake.platforms.type12.kinematics import characteristic_length

compiled_from(__file__)

# Rate (1/s) at which the mobility eta is pulled back inside the wheel-speed limit.
ETA_LIMIT_RATE = 10.0
# Share of the steering-rate limit the planned steering rates may use; the rest is
# left to the steering-angle feedback.
FEEDFORWARD_SHARE = 0.8
# Rate (1/s) at which the direction of motion is pulled back onto the unit sphere
# (numerical drift only; the controller's s_dot is tangent to the sphere).
SPHERE_RETURN_RATE = 10.0


@jitable
def _clip(value, low, high):
    """min(max(value, low), high), for float and AutoDiffXd scalars alike."""
    return min(max(value, low), high)


@jitable
def _dot3(a, b):
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


class VelocityLawSettings(NamedTuple):
    """The constant part of the law: wheel positions and limits (from Type12Config)."""

    positions: np.ndarray  # (N, 2) contact points in the platform frame (m)
    length: float
    wheel_radius: float
    steering_rate_limit: float
    wheel_speed_limit: float
    eta_epsilon: float
    icr_epsilon: float

    @staticmethod
    def from_config(config: Type12Config) -> "VelocityLawSettings":
        positions = np.ascontiguousarray(config.geometry.positions(), dtype=float)
        return VelocityLawSettings(
            positions=positions, length=float(characteristic_length(positions)),
            wheel_radius=float(config.geometry.wheel_radius),
            steering_rate_limit=float(config.steering_rate_limit),
            wheel_speed_limit=float(config.wheel_speed_limit),
            eta_epsilon=float(config.eta_epsilon), icr_epsilon=float(config.icr_epsilon))


class VelocityLawResult(NamedTuple):
    eta_dot: float
    direction_dot: np.ndarray
    steering_rate_cmd: np.ndarray
    drive_speed_cmd: np.ndarray
    drive_accel_ff: np.ndarray


@jitable
def contact_velocities(positions: np.ndarray, v_x: float, v_y: float, omega: float) -> np.ndarray:
    """kinematics.contact_point_velocities of the twist (v_x, v_y, omega): (N, 2)."""
    u = np.zeros(positions.shape) * (0.0 * (v_x + v_y + omega))
    u[:, 0] = v_x - omega * positions[:, 1]
    u[:, 1] = v_y + omega * positions[:, 0]
    return u


@jitable
def desired_scaled_acceleration(length: float, K_P: np.ndarray, K_D: np.ndarray,
                                r_des: np.ndarray, rd_des: np.ndarray, rdd_des: np.ndarray,
                                base_state: np.ndarray, eta: float, direction: np.ndarray
                                ) -> np.ndarray:
    """d/dt (eta s) that the outer loop asks for, in the platform frame (scaled twist).

    The outer loop asks rdd = rdd_des + K_D (rd_des - rd) + K_P (r_des - r) in the
    world frame; in the platform frame, d/dt(R^T rd) includes the turning of the
    frame under the planned velocity (the Rdot^T nu term).
    """
    r, rd = base_state[0:3], base_state[3:6]
    accel_W = rdd_des + K_D * (rd_des - rd) + K_P * (r_des - r)
    cos_theta, sin_theta = np.cos(r[2]), np.sin(r[2])
    v_x, v_y, omega = eta * direction[0], eta * direction[1], eta * direction[2] / length
    return np.array([
        cos_theta * accel_W[0] + sin_theta * accel_W[1] + omega * v_y,
        -sin_theta * accel_W[0] + cos_theta * accel_W[1] - omega * v_x,
        length * accel_W[2]])


@jitable
def mobility_rates(settings: VelocityLawSettings, eta: float, direction: np.ndarray,
                   accel_scaled: np.ndarray) -> tuple[float, np.ndarray]:
    """(eta_dot, s_dot): the desired acceleration split along and across s.

    nu_scaled = eta s with |s| = 1, so nu_scaled_dot = w s + eta s_dot, s_dot _|_ s.
    The part along s is w; the rest needs s_dot = rest / eta. Below eta_epsilon we
    divide by +-eta_epsilon instead (keeping eta's sign, + at 0): at standstill the
    wheels then turn towards the desired acceleration at a bounded rate, and the
    achieved acceleration across s never points the wrong way. |s_dot| is kept
    within the steering-rate limit.
    """
    eta_dot = _dot3(direction, accel_scaled)
    across = accel_scaled - eta_dot * direction
    if abs(eta) >= settings.eta_epsilon:
        regularized_eta = eta
    else:
        regularized_eta = settings.eta_epsilon if eta >= 0 else -settings.eta_epsilon
    direction_dot = across / regularized_eta
    turn_rate_squared = _dot3(direction_dot, direction_dot)
    limit = settings.steering_rate_limit
    if turn_rate_squared > limit * limit:
        direction_dot = direction_dot * (limit / np.sqrt(turn_rate_squared))
    return eta_dot, direction_dot


class WheelPlan(NamedTuple):
    """Per wheel: u_i, the contact-point velocity per unit eta, and how it turns."""

    u: np.ndarray  # (N, 2)
    u_squared: np.ndarray  # |u_i|^2
    regularized_u_squared: np.ndarray  # |u_i|^2 + icr_epsilon^2
    u_dot: np.ndarray  # (N, 2), under the (possibly slowed) s_dot
    steering_rates: np.ndarray  # planned steering rates
    direction_dot: np.ndarray  # s_dot, slowed so every wheel can follow


@jitable
def planned_wheel_turning(settings: VelocityLawSettings, u: np.ndarray,
                          regularized_u_squared: np.ndarray, direction_dot: np.ndarray
                          ) -> tuple[np.ndarray, np.ndarray]:
    """(u_dot, planned steering rates (u x u_dot) / |u|^2, regularized) under s_dot."""
    u_dot = contact_velocities(settings.positions, direction_dot[0], direction_dot[1],
                               direction_dot[2] / settings.length)
    return u_dot, (u[:, 0] * u_dot[:, 1] - u[:, 1] * u_dot[:, 0]) / regularized_u_squared


@jitable
def plan_wheels(settings: VelocityLawSettings, direction: np.ndarray,
                direction_dot: np.ndarray) -> WheelPlan:
    """The wheels' planned angles and steering rates for turning s at s_dot.

    u_i's direction is wheel i's planned steering angle (modulo pi); the rate at
    which it turns, d/dt atan2(u_y, u_x) = (u x u_dot) / |u|^2, is its planned
    steering rate. Both are regularized where u_i -> 0, the ICR on wheel i, where
    any angle fits. s turns no faster than every wheel can follow, keeping part of
    the steering-rate limit for the angle feedback.
    """
    u = contact_velocities(settings.positions, direction[0], direction[1],
                           direction[2] / settings.length)
    u_squared = u[:, 0] * u[:, 0] + u[:, 1] * u[:, 1]  # not ** 2: AutoDiffXd warns at 0
    regularized_u_squared = u_squared + settings.icr_epsilon * settings.icr_epsilon
    u_dot, planned_steering_rates = planned_wheel_turning(settings, u, regularized_u_squared,
                                                          direction_dot)
    fastest = np.abs(planned_steering_rates).max()
    allowed = FEEDFORWARD_SHARE * settings.steering_rate_limit
    if fastest > allowed:
        direction_dot = direction_dot * (allowed / fastest)
        u_dot, planned_steering_rates = planned_wheel_turning(settings, u, regularized_u_squared,
                                                              direction_dot)
    return WheelPlan(u, u_squared, regularized_u_squared, u_dot, planned_steering_rates,
                     direction_dot)


@jitable
def wheel_commands(settings: VelocityLawSettings, plan: WheelPlan, steering_angle_gain: float,
                   steering_angles: np.ndarray, eta: float, eta_dot: float
                   ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(steering_rate_cmd, drive_speed_cmd, drive_accel_ff) of each wheel.

    Steering: the planned rate plus the gain times the wheel's angle error to u_i
    modulo pi (a wheel may roll either way), in [-pi/2, pi/2], faded out near the
    ICR. Drive: roll with the planned contact velocity's component along the wheel
    as it is, so a wheel that is still turning pushes only as much as it can without
    slip; the command's time derivative goes to the drive loops as acceleration
    feedforward (0 while the speed is clipped).
    """
    u, u_dot = plan.u, plan.u_dot
    icr_weight = plan.u_squared / plan.regularized_u_squared
    cos_beta, sin_beta = np.cos(steering_angles), np.sin(steering_angles)
    u_along = cos_beta * u[:, 0] + sin_beta * u[:, 1]
    u_across = cos_beta * u[:, 1] - sin_beta * u[:, 0]
    misalignment = 0.5 * np.arctan2(2 * u_across * u_along, u_along * u_along - u_across * u_across)
    steering_rate_cmd = saturate(
        plan.steering_rates + steering_angle_gain * icr_weight * misalignment,
        settings.steering_rate_limit)

    drive_speed = eta * u_along / settings.wheel_radius
    drive_speed_cmd = saturate(drive_speed, settings.wheel_speed_limit)
    u_dot_along = cos_beta * u_dot[:, 0] + sin_beta * u_dot[:, 1]
    drive_accel = (eta_dot * u_along + eta * (steering_rate_cmd * u_across + u_dot_along)
                   ) / settings.wheel_radius
    drive_accel_ff = np.where(np.abs(drive_speed) < settings.wheel_speed_limit,
                              drive_accel, 0 * drive_accel)
    return steering_rate_cmd, drive_speed_cmd, drive_accel_ff


@jitable
def velocity_law(settings: VelocityLawSettings, K_P: np.ndarray, K_D: np.ndarray,
                 steering_angle_gain: float, r_des: np.ndarray, rd_des: np.ndarray,
                 rdd_des: np.ndarray, base_state: np.ndarray, steering_angles: np.ndarray,
                 mobility_state: np.ndarray) -> VelocityLawResult:
    """The dynamic feedback linearization and the wheel commands it implies.

    See Type12VelocityController for the inputs and the singular cases.
    """
    eta = mobility_state[0]
    direction_raw = mobility_state[1:4]
    direction = direction_raw / np.sqrt(_dot3(direction_raw, direction_raw))
    accel_scaled = desired_scaled_acceleration(
        settings.length, K_P, K_D, r_des, rd_des, rdd_des, base_state, eta, direction)
    eta_dot, direction_dot = mobility_rates(settings, eta, direction, accel_scaled)
    plan = plan_wheels(settings, direction, direction_dot)

    # Keep eta where no wheel would need more than the wheel-speed limit.
    eta_max = settings.wheel_radius * settings.wheel_speed_limit / np.sqrt(plan.u_squared.max())
    eta_dot = _clip(eta_dot, ETA_LIMIT_RATE * (-eta_max - eta),
                    ETA_LIMIT_RATE * (eta_max - eta))
    direction_dot_total = plan.direction_dot + SPHERE_RETURN_RATE * (
        1 - _dot3(direction_raw, direction_raw)) * direction_raw
    steering_rate_cmd, drive_speed_cmd, drive_accel_ff = wheel_commands(
        settings, plan, steering_angle_gain, steering_angles, eta, eta_dot)
    return VelocityLawResult(eta_dot, direction_dot_total, steering_rate_cmd, drive_speed_cmd,
                             drive_accel_ff)
