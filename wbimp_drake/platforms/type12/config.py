"""Settings of the type (1,2) platform (docs/architecture.md, sections 3.3 and 6)."""

from dataclasses import dataclass, field

import numpy as np

from wbimp_drake.common.errors import ConfigError
from wbimp_drake.common.validation import (
    require_finite_vector,
    require_positive,
    require_positive_vector,
)
from wbimp_drake.platforms.type12.kinematics import (
    Type12Geometry,
    characteristic_length,
    wheel_states_from_twist,
)


@dataclass
class Type12Config:
    """Settings of the type (1,2) platform: wheels, velocity controller, wheel loops.

    Args:
        geometry: where the wheels are and how big (default: Rollin' Justin, with a
            0.45 m lateral wheel spacing of our choosing).
        K_P: position gains (1/s^2) on (x, y, theta) of the feedback linearization's
            outer loop ``rdd = rdd_des + K_D (rd_des - rd) + K_P (r_des - r)``.
        K_D: velocity gains (1/s) on (x, y, theta). The defaults place both poles of
            each axis at -5 rad/s.
        steering_bandwidth: bandwidth of each steering actuator's velocity loop
            (rad/s). The default, 100 rad/s, is "high gain": 20 times the outer
            loop's poles.
        drive_bandwidth: bandwidth of each drive actuator's velocity loop (rad/s),
            which also gets the commanded acceleration as feedforward.
        steering_angle_gain: gain (1/s) from a wheel's steering-angle error to its
            steering-rate command; it keeps the wheels on the planned angles, which a
            pure rate loop would let drift. With the steering loop, the angle error
            obeys ``e'' + omega_s e' + omega_s k e = 0``: keep it at most
            ``steering_bandwidth / 2`` for a damping ratio >= 0.71 (the default is
            exactly that).
        servo_bandwidth: bandwidth (rad/s) of the stiff base velocity servo that
            stands in for the rolling constraints; its damping is this times the
            plant's base inertia (total mass, yaw inertia).
        steering_rate_limit: largest steering-rate command (rad/s). The planned
            steering rates use at most 80 % of it (the direction of motion turns no
            faster than the slowest wheel allows), the rest is left to the angle
            feedback.
        wheel_speed_limit: largest drive-speed command (rad/s of wheel spin); the
            planned mobility is kept within it.
        eta_epsilon: mobility (m/s) below which the feedback linearization is
            regularized: the wheels re-orient at a bounded rate instead of dividing by
            eta = 0.
        icr_epsilon: wheel speed per unit mobility (dimensionless) below which a wheel
            counts as near the instantaneous centre of rotation (ICR): its planned
            steering rate and its angle feedback fade out there, since any angle is
            exact at the ICR.
        initial_twist_direction: body twist (v_x, v_y, omega), only its direction
            counts, that the wheels are steered for at the start, at rest.
    """

    geometry: Type12Geometry = field(default_factory=Type12Geometry)
    K_P: list[float] = field(default_factory=lambda: [25.0, 25.0, 25.0])
    K_D: list[float] = field(default_factory=lambda: [10.0, 10.0, 10.0])
    steering_bandwidth: float = 100.0
    drive_bandwidth: float = 100.0
    steering_angle_gain: float = 50.0
    servo_bandwidth: float = 200.0
    steering_rate_limit: float = 6.0
    wheel_speed_limit: float = 20.0
    eta_epsilon: float = 0.02
    icr_epsilon: float = 0.05
    initial_twist_direction: list[float] = field(default_factory=lambda: [1.0, 0.0, 0.0])

    def describe(self) -> str:
        return ""

    def validate(self, name: str = "platform") -> None:
        """Raises ConfigError naming the first bad field and its value.

        Args:
            name: the field path used in error messages (e.g. the YAML key).
        """
        self.geometry.validate(f"{name}.geometry")
        require_positive_vector(self.K_P, f"{name}.K_P", size=3)
        require_positive_vector(self.K_D, f"{name}.K_D", size=3)
        for field_name in ("steering_bandwidth", "drive_bandwidth", "steering_angle_gain",
                           "servo_bandwidth", "steering_rate_limit", "wheel_speed_limit",
                           "eta_epsilon", "icr_epsilon"):
            require_positive(getattr(self, field_name), f"{name}.{field_name}")
        direction = require_finite_vector(
            self.initial_twist_direction, f"{name}.initial_twist_direction", size=3)
        if not direction.any():
            raise ConfigError(
                f"{name}.initial_twist_direction must not be all zero, got "
                f"{self.initial_twist_direction!r}")

    def initial_direction(self) -> np.ndarray:
        """The unit direction of motion s (module :mod:`wheel_kinematics`) at the start."""
        length = characteristic_length(self.geometry.positions())
        v_x, v_y, omega = self.initial_twist_direction
        scaled = np.array([v_x, v_y, length * omega], dtype=float)
        return scaled / np.linalg.norm(scaled)

    def initial_steering_angles(self) -> np.ndarray:
        """Wheel steering angles (rad) for :meth:`initial_direction`, in [-pi/2, pi/2]."""
        positions = self.geometry.positions()
        length = characteristic_length(positions)
        s_x, s_y, s_z = self.initial_direction()
        angles, _ = wheel_states_from_twist(
            positions, self.geometry.wheel_radius, np.array([s_x, s_y, s_z / length]),
            standstill_speed=self.icr_epsilon)
        return angles

