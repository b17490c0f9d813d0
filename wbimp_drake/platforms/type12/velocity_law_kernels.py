"""The fast simulation's FastType12Platform in numba: the wheel loops, the twist
estimator and the base servo of ``systems.py`` and ``kinematics.py``, around the
velocity law of ``velocity_law.py`` (the same source as the AutoDiffXd path's,
compiled). tests/test_fast_simulation.py holds them equal to those systems on
random states.
"""

import numpy as np

from wbimp_drake.common.jit import kernel
from wbimp_drake.common.jit_cache import compiled_from
from wbimp_drake.platforms.type12.velocity_law import VelocityLawSettings, velocity_law

compiled_from(__file__)


@kernel
def platform_derivatives(settings: VelocityLawSettings, K_P: np.ndarray, K_D: np.ndarray,
                         steering_angle_gain: float, bandwidths: np.ndarray, admittance: np.ndarray,
                         base_state: np.ndarray, platform_state: np.ndarray) -> np.ndarray:
    """d/dt of (eta, s, beta, beta_dot, phi, phi_dot): the velocity law's state and
    the wheel loops' (systems.WheelVelocityLoops), with the VelocityLawSettings
    ``settings``, (r_des, rd_des, rdd_des) = ``admittance`` and ``bandwidths`` =
    (steering, drive)."""
    n = (platform_state.size - 4) // 4
    eta_dot, direction_dot, steering_cmd, drive_cmd, drive_ff = velocity_law(
        settings, K_P, K_D, steering_angle_gain, admittance[0:3], admittance[3:6],
        admittance[6:9], base_state, np.ascontiguousarray(platform_state[4:4 + n]),
        np.ascontiguousarray(platform_state[0:4]))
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


@kernel
def servo_force(pinv: np.ndarray, wheel_radius: float, steering_angles: np.ndarray,
                drive_speeds: np.ndarray, base_state: np.ndarray, damping: np.ndarray
                ) -> np.ndarray:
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
