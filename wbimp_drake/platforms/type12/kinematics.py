"""Posture kinematics of a platform on N centred steerable wheels (Campion et al. 1996).

Conventions used throughout (and by :mod:`wbimp_drake.platforms.type12.systems`):

- The platform frame B is the frame of the base's planar joint; x forward, y left,
  z up. A *body twist* is ``nu = (v_x, v_y, omega)``: the velocity of B's origin
  expressed in B (m/s) and the yaw rate (rad/s).
- Wheel i touches the ground at ``p_i = (x_i, y_i)`` in B (the steering axis of a
  centred steerable wheel passes through the contact point). The contact point moves
  with ``v_i = A_i nu``, ``A_i = [[1, 0, -y_i], [0, 1, x_i]]``.
- Wheel i's steering angle ``beta_i`` is the angle from B's x axis to the wheel's
  rolling direction ``d_i = (cos beta_i, sin beta_i)``, and its drive speed
  ``phi_dot_i`` (rad/s) makes it roll with ``r_w * phi_dot_i`` along ``d_i``.
  Rolling without slipping means ``v_i = r_w * phi_dot_i * d_i``: no lateral
  component, and the longitudinal component matches the wheel's spin.

Steering chart of one wheel: ``(beta_i, phi_dot_i)`` and ``(beta_i + pi, -phi_dot_i)``
describe the same wheel motion. :func:`wheel_states_from_twist` returns the
representative with ``beta_i`` in [-pi/2, pi/2], or the one nearest to given
reference angles (which keeps the angles continuous along a trajectory). It degenerates
where ``v_i = 0`` (the instantaneous centre of rotation, ICR, on wheel i, or
standstill): any angle is then exact, and the reference (default 0) is kept.

Steering chart of the platform (the two steering coordinates, delta_s = 2): the twist
is ``nu = eta * S^-1 s`` with ``S = diag(1, 1, L)``, ``L`` the RMS distance of the
wheels from B's origin (:func:`characteristic_length`), and ``s`` a unit vector in
``(v_x, v_y, L omega)``: the *direction of motion*, equivalent to the ICR. ``eta``
(m/s) is then the RMS contact-point speed when the wheels are centred on B's origin.
As coordinates we use the spherical angles of ``s``,
``beta_1 = atan2(s_y, s_x)`` (heading of the translation in B) and
``beta_2 = asin(s_z)`` (share of rotation), see :func:`direction_from_chart`. The chart
degenerates at the poles ``s = (0, 0, +-1)``, pure rotation about B's origin, where
``beta_1`` is undefined; and ``(eta, s)`` and ``(-eta, -s)`` are the same motion. No
chart of the sphere is free of such points, so the velocity controller integrates
``s`` on the sphere embedded in R^3 instead and never uses these angles itself.

The functions are plain numpy; :class:`WheelTwistEstimator` is the least-squares twist
and slip as a (scalar-convertible) LeafSystem.
"""

from dataclasses import dataclass, field
import math

import numpy as np

from pydrake.autodiffutils import AutoDiffXd
from pydrake.systems.framework import BasicVector_, InputPort_, LeafSystem_, OutputPort_
from pydrake.systems.scalar_conversion import TemplateSystem

from wbimp_drake.common.errors import ConfigError
from wbimp_drake.common.validation import require_finite_vector, require_positive

# Rollin' Justin's footprint. Front-to-rear wheel-axis distance 0.7895 m, wheel radius
# 0.1016 m (4 inch). The lateral spacing is not published: we put the contact points
# 0.45 m apart, the width of the main enclosure.
JUSTIN_WHEELBASE = 0.7895
JUSTIN_TRACK_WIDTH = 0.45
JUSTIN_WHEEL_RADIUS = 0.1016

# Below this distance (m) two wheels count as one.
_COINCIDENT_WHEEL_TOLERANCE = 1e-6
# Below this ratio of the singular values of the centred wheel positions they count
# as lying on one line.
_COLLINEAR_TOLERANCE = 1e-6


def _justin_wheel_positions() -> list[list[float]]:
    half_base, half_track = JUSTIN_WHEELBASE / 2, JUSTIN_TRACK_WIDTH / 2
    return [
        [+half_base, +half_track],  # front left
        [+half_base, -half_track],  # front right
        [-half_base, +half_track],  # rear left
        [-half_base, -half_track],  # rear right
    ]


@dataclass
class Type12Geometry:
    """Where the centred steerable wheels touch the ground, and how big they are.

    The default is Rollin' Justin's base: four wheels at the corners of a
    0.7895 m (front to rear, wheel axis to wheel axis) by 0.45 m (left to right,
    contact point to contact point) rectangle centred on the platform frame. The
    lateral spacing is our choice (the width of the main enclosure); the paper does
    not give it.

    Args:
        wheel_positions: contact point (x_i, y_i) of each wheel in the platform frame
            (m). At least three wheels, pairwise distinct, not all on one line:
            otherwise the platform is not of type (1,2) (with collinear wheels the
            rolling constraints lose rank when the wheels are steered across that
            line, and the platform gains a degree of mobility).
        wheel_radius: wheel radius (m), > 0.
    """

    wheel_positions: list[list[float]] = field(default_factory=_justin_wheel_positions)
    wheel_radius: float = JUSTIN_WHEEL_RADIUS

    @property
    def num_wheels(self) -> int:
        return len(self.wheel_positions)

    def positions(self) -> np.ndarray:
        """The wheel contact points as an (N, 2) float array (m)."""
        return np.array(self.wheel_positions, dtype=float).reshape(-1, 2)

    def validate(self, name: str = "platform.geometry") -> None:
        """Raises ConfigError unless the wheels make a type (1,2) platform.

        Args:
            name: the field path used in error messages (e.g. the YAML key).
        """
        require_positive(self.wheel_radius, f"{name}.wheel_radius")
        positions = self.wheel_positions
        field_name = f"{name}.wheel_positions"
        if len(positions) < 3:
            raise ConfigError(
                f"{field_name} needs at least 3 wheels, not all on one line, for a "
                f"type (1,2) platform, got {len(positions)}: {positions!r}")
        for i, position in enumerate(positions):
            require_finite_vector(position, f"{field_name}[{i}]", size=2)
        points = self.positions()
        for i in range(len(points)):
            for j in range(i):
                if np.linalg.norm(points[i] - points[j]) < _COINCIDENT_WHEEL_TOLERANCE:
                    raise ConfigError(
                        f"{field_name}: wheels {j} and {i} coincide at "
                        f"{positions[i]!r}")
        singular_values = np.linalg.svd(points - points.mean(axis=0), compute_uv=False)
        if singular_values[1] <= _COLLINEAR_TOLERANCE * singular_values[0]:
            raise ConfigError(
                f"{field_name}: all wheels lie on one line, which is not a type (1,2) "
                f"platform, got {positions!r}")


def characteristic_length(wheel_positions: np.ndarray) -> float:
    """RMS distance (m) of the wheel contact points from the platform origin.

    It scales yaw rates into speeds in the direction of motion ``s`` (module
    docstring), so that the steering coordinates weigh translation and rotation alike.
    """
    points = np.asarray(wheel_positions, dtype=float).reshape(-1, 2)
    return float(np.sqrt(np.mean(np.sum(points**2, axis=1))))


def rolling_matrix(wheel_positions: np.ndarray) -> np.ndarray:
    """The (2N, 3) matrix A stacking ``A_i``: contact-point velocities = A @ nu."""
    points = np.asarray(wheel_positions, dtype=float).reshape(-1, 2)
    matrix = np.zeros((2 * len(points), 3))
    matrix[0::2, 0] = 1.0
    matrix[1::2, 1] = 1.0
    matrix[0::2, 2] = -points[:, 1]
    matrix[1::2, 2] = points[:, 0]
    return matrix


def contact_point_velocities(wheel_positions: np.ndarray, twist: np.ndarray) -> np.ndarray:
    """Velocity (N, 2) of each wheel's contact point in the platform frame (m/s).

    Args:
        wheel_positions: (N, 2) contact points in the platform frame (m).
        twist: body twist (v_x, v_y, omega) (m/s, m/s, rad/s).
    """
    points = np.asarray(wheel_positions).reshape(-1, 2)
    v_x, v_y, omega = twist
    # np.array(...).T: the same (N, 2) as np.stack(..., axis=1) at a fraction of its cost.
    return np.array([v_x - omega * points[:, 1], v_y + omega * points[:, 0]]).T


def fold_steering_angle(angle: np.ndarray) -> np.ndarray:
    """The representative of a steering angle modulo pi in [-pi/2, pi/2] (rad).

    Exactly +-pi/2 may come out as either end, by rounding. Written with atan2 only,
    so it works elementwise on float and AutoDiffXd arrays.
    """
    return 0.5 * np.arctan2(np.sin(2 * angle), np.cos(2 * angle))


def wheel_states_from_twist(
        wheel_positions: np.ndarray, wheel_radius: float, twist: np.ndarray,
        reference_angles: np.ndarray | None = None,
        standstill_speed: float = 1e-12) -> tuple[np.ndarray, np.ndarray]:
    """Steering angles and drive speeds that realize a body twist without slip.

    Args:
        wheel_positions: (N, 2) contact points in the platform frame (m).
        wheel_radius: wheel radius (m).
        twist: body twist (v_x, v_y, omega) (m/s, m/s, rad/s).
        reference_angles: (N,) steering angles (rad) to stay close to: each result is
            the representative modulo pi nearest to its reference. Default: zeros,
            i.e. angles in [-pi/2, pi/2].
        standstill_speed: contact speed (m/s) below which a wheel keeps its
            reference angle, because every angle is exact there.

    Returns:
        (steering_angles (N,) in rad, drive_speeds (N,) in rad/s), such that the
        contact-point velocity is ``wheel_radius * drive_speed * (cos, sin)(angle)``.
    """
    velocities = contact_point_velocities(wheel_positions, twist)
    if reference_angles is None:
        reference_angles = np.zeros(len(velocities))
    reference_angles = np.asarray(reference_angles, dtype=float)
    heading = np.arctan2(velocities[:, 1], velocities[:, 0])
    speeds = np.linalg.norm(velocities, axis=1)
    moving = speeds > standstill_speed
    angles = np.where(
        moving, reference_angles + fold_steering_angle(heading - reference_angles),
        reference_angles)
    along = velocities[:, 0] * np.cos(angles) + velocities[:, 1] * np.sin(angles)
    return angles, along / wheel_radius


def wheel_contact_velocities(wheel_radius: float, steering_angles: np.ndarray,
                             drive_speeds: np.ndarray) -> np.ndarray:
    """Velocity (N, 2) each wheel would give its contact point if it rolled (m/s)."""
    rolling_speeds = wheel_radius * np.asarray(drive_speeds)
    return np.array([rolling_speeds * np.cos(steering_angles),
                     rolling_speeds * np.sin(steering_angles)]).T


def twist_from_wheel_states(
        wheel_positions: np.ndarray, wheel_radius: float, steering_angles: np.ndarray,
        drive_speeds: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The body twist that best explains the wheel states, and what it leaves over.

    Least squares over all wheels of ``A_i nu = r_w phi_dot_i d(beta_i)``. The
    residual is the slip: the velocity (m/s) by which each contact point would have to
    slide for the platform to move with the returned twist.

    Returns:
        (twist (3,) as (v_x, v_y, omega), slip_velocities (N, 2) in m/s).
    """
    wheel_velocities = wheel_contact_velocities(wheel_radius, steering_angles, drive_speeds)
    twist = np.linalg.pinv(rolling_matrix(wheel_positions)) @ wheel_velocities.reshape(-1)
    slip = wheel_velocities - contact_point_velocities(wheel_positions, twist)
    return twist, slip


def slip_speed(slip_velocities: np.ndarray) -> float:
    """The largest sliding speed (m/s) over the wheels."""
    return float(np.max(np.linalg.norm(slip_velocities, axis=1)))


def direction_from_chart(beta_1: float, beta_2: float) -> np.ndarray:
    """The unit direction of motion ``s`` for the spherical steering coordinates (rad)."""
    return np.array([math.cos(beta_2) * math.cos(beta_1),
                     math.cos(beta_2) * math.sin(beta_1),
                     math.sin(beta_2)])


def chart_from_direction(direction: np.ndarray) -> tuple[float, float]:
    """Spherical steering coordinates (beta_1, beta_2) (rad) of a direction ``s``.

    ``beta_1`` is arbitrary (0) at the poles, pure rotation about the platform origin.
    """
    s_x, s_y, s_z = np.asarray(direction, dtype=float) / np.linalg.norm(direction)
    return math.atan2(s_y, s_x), math.atan2(s_z, math.hypot(s_x, s_y))


def twist_from_mobility(eta: float, direction: np.ndarray, length: float) -> np.ndarray:
    """Body twist ``eta * S^-1 s`` for mobility ``eta`` (m/s) along unit ``s``."""
    s_x, s_y, s_z = direction
    return np.array([eta * s_x, eta * s_y, eta * s_z / length])


def mobility_from_twist(twist: np.ndarray, length: float) -> tuple[float, np.ndarray]:
    """(eta >= 0, s) with ``twist = eta * S^-1 s``; s = (1, 0, 0) at standstill."""
    scaled = np.array([twist[0], twist[1], length * twist[2]], dtype=float)
    eta = float(np.linalg.norm(scaled))
    if eta == 0.0:
        return 0.0, np.array([1.0, 0.0, 0.0])
    return eta, scaled / eta


# A TemplateSystem: f(T) below is the class body of the system, so it runs over 60 lines.
@TemplateSystem.define("WheelTwistEstimator_", T_list=(float, AutoDiffXd))
def WheelTwistEstimator_(T: type) -> type:

    class Impl(LeafSystem_[T]):
        """The body twist the wheels produce (least squares) and their slip.

        .. pydrake_system::
            name: WheelTwistEstimator
            input_ports:
            - steering_angles
            - drive_speeds
            output_ports:
            - wheel_twist
            - slip_speed

        ``steering_angles`` (rad) and ``drive_speeds`` (rad/s) have one entry per
        wheel. ``wheel_twist`` is the body twist (v_x, v_y, omega) in the platform
        frame (m/s, m/s, rad/s) that fits the wheels best
        (:func:`twist_from_wheel_states`); ``slip_speed`` (m/s) is the largest
        residual sliding speed over the wheels. Scalar-convertible.

        Args:
            geometry: the wheel layout; validated here.
        """

        def _construct(self, geometry: Type12Geometry, converter=None):
            LeafSystem_[T].__init__(self, converter=converter)
            geometry.validate()
            self._geometry = geometry
            self._positions = geometry.positions()
            self._radius = float(geometry.wheel_radius)
            self._pinv = np.linalg.pinv(rolling_matrix(self._positions))
            n = geometry.num_wheels
            self._steering_angles_port = self.DeclareVectorInputPort("steering_angles", n)
            self._drive_speeds_port = self.DeclareVectorInputPort("drive_speeds", n)
            wheels = {self._steering_angles_port.ticket(), self._drive_speeds_port.ticket()}
            self._wheel_twist_port = self.DeclareVectorOutputPort(
                "wheel_twist", 3, self._calc_wheel_twist, prerequisites_of_calc=wheels)
            self._slip_speed_port = self.DeclareVectorOutputPort(
                "slip_speed", 1, self._calc_slip_speed, prerequisites_of_calc=wheels)

        def _construct_copy(self, other, converter=None):
            Impl._construct(self, other._geometry, converter=converter)

        def get_steering_angles_input_port(self) -> InputPort_[T]:
            return self._steering_angles_port

        def get_drive_speeds_input_port(self) -> InputPort_[T]:
            return self._drive_speeds_port

        def get_wheel_twist_output_port(self) -> OutputPort_[T]:
            return self._wheel_twist_port

        def get_slip_speed_output_port(self) -> OutputPort_[T]:
            return self._slip_speed_port

        def _wheel_velocities(self, context):
            return wheel_contact_velocities(
                self._radius, self._steering_angles_port.Eval(context),
                self._drive_speeds_port.Eval(context))

        def _calc_wheel_twist(self, context, output: BasicVector_[T]):
            output.SetFromVector(self._pinv @ self._wheel_velocities(context).reshape(-1))

        def _calc_slip_speed(self, context, output: BasicVector_[T]):
            wheel_velocities = self._wheel_velocities(context)
            twist = self._pinv @ wheel_velocities.reshape(-1)
            slip = wheel_velocities - contact_point_velocities(self._positions, twist)
            largest_squared = max(slip[:, 0] * slip[:, 0] + slip[:, 1] * slip[:, 1])
            # sqrt has no derivative at 0; the square's is 0 there.
            output.SetFromVector([np.sqrt(largest_squared) if largest_squared > 0
                                  else largest_squared])

    return Impl


WheelTwistEstimator = WheelTwistEstimator_[None]
