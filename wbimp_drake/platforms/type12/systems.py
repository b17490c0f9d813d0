"""Rollin' Justin's type (1,2) mobile platform as Drake systems (DESIGN section 3.3, 6).

The platform has four centred steerable wheels (steering + drive each). Its velocity
controller has two layers, as in the paper (Sect. 3.1, Fig. 2):

1. :class:`Type12VelocityController`, a dynamic feedback linearization in the spirit of
   Giordano et al. (2009): it tracks any smooth ``r_des(t)`` = (x, y, theta) in the
   world frame while keeping the rolling constraints, and commands a steering rate
   and a drive speed per wheel.
2. :class:`WheelVelocityLoops`, one velocity loop of finite (by default high)
   bandwidth per steering and per drive actuator. The wheel steering angles and spins
   live in this system's state, not in the MultibodyPlant.

The platform body itself lives in the caller's MultibodyPlant on a PlanarJoint
(q = (x, y, theta), v = (v_x, v_y, omega) in the world frame). Rolling without slipping
is modelled by :class:`BaseVelocityServo`, a stiff velocity servo that pushes the body
towards the twist the *actual* wheel states produce (least squares over the wheels,
:class:`~wbimp_drake.platforms.type12.kinematics.WheelTwistEstimator`; the residual is the slip).
Disturbances on the base (the upper body's reaction, external forces) are rejected by
the servo's high gain, as the paper says of the real platform.

:func:`add_type12_platform` adds all of this to a DiagramBuilder;
:func:`add_type12_base_body` makes the 145 kg base body for a plant of one's own.

All systems here are scalar-convertible (float, AutoDiffXd), but the closed loop is not
meant to be linearized at rest, where the feedback linearization is singular.
"""

from dataclasses import dataclass, field

import numpy as np

from pydrake.autodiffutils import AutoDiffXd
from pydrake.common.value import AbstractValue
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import PlanarJoint, SpatialInertia
from pydrake.systems.framework import (
    BasicVector_,
    DiagramBuilder,
    InputPort,
    LeafSystem_,
    OutputPort,
    ValueProducer,
)
from pydrake.systems.primitives import MatrixGain
from pydrake.systems.scalar_conversion import TemplateSystem

from wbimp_drake.control.admittance import saturate
from wbimp_drake.common.errors import ConfigError
from wbimp_drake.common.validation import (
    require_finite_vector,
    require_positive,
    require_positive_vector,
)
from wbimp_drake.platforms.type12.kinematics import (
    Type12Geometry,
    WheelTwistEstimator,
    WheelTwistEstimator_,
    characteristic_length,
    contact_point_velocities,
    wheel_states_from_twist,
)

# The body of Rollin' Justin's platform, modelled as a uniform box: 145 kg on a
# 0.79 m x 0.45 m footprint. The height only sets I_xx and I_yy, which a planar joint
# never feels; 0.4 m is our assumption.
PLATFORM_MASS = 145.0
PLATFORM_LENGTH = 0.79
PLATFORM_WIDTH = 0.45
PLATFORM_HEIGHT = 0.4

# Rate (1/s) at which the mobility eta is pulled back inside the wheel-speed limit.
_ETA_LIMIT_RATE = 10.0
# Share of the steering-rate limit the planned steering rates may use; the rest is
# left to the steering-angle feedback.
_FEEDFORWARD_SHARE = 0.8
# Rate (1/s) at which the direction of motion is pulled back onto the unit sphere
# (numerical drift only; the controller's s_dot is tangent to the sphere).
_SPHERE_RETURN_RATE = 10.0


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


def _clip(value, low, high):
    """min(max(value, low), high), for float and AutoDiffXd scalars alike."""
    return min(max(value, low), high)


@dataclass(frozen=True)
class _VelocityLawSettings:
    positions: np.ndarray
    length: float
    wheel_radius: float
    steering_rate_limit: float
    wheel_speed_limit: float
    eta_epsilon: float
    icr_epsilon: float

    @staticmethod
    def from_config(config: Type12Config) -> "_VelocityLawSettings":
        positions = config.geometry.positions()
        return _VelocityLawSettings(
            positions=positions, length=characteristic_length(positions),
            wheel_radius=float(config.geometry.wheel_radius),
            steering_rate_limit=float(config.steering_rate_limit),
            wheel_speed_limit=float(config.wheel_speed_limit),
            eta_epsilon=float(config.eta_epsilon), icr_epsilon=float(config.icr_epsilon))


@dataclass
class _VelocityLawResult:
    eta_dot: object
    direction_dot: np.ndarray
    steering_rate_cmd: np.ndarray
    drive_speed_cmd: np.ndarray
    drive_accel_ff: np.ndarray


def _velocity_law(settings: _VelocityLawSettings, K_P, K_D, steering_angle_gain, r_des,
                  rd_des, rdd_des, base_state, steering_angles,
                  mobility_state) -> _VelocityLawResult:
    """The dynamic feedback linearization and the wheel commands it implies.

    Works on float and AutoDiffXd arrays alike; see Type12VelocityController.
    """
    length = settings.length
    eta = mobility_state[0]
    direction_raw = mobility_state[1:4]
    direction = direction_raw / np.sqrt(direction_raw @ direction_raw)

    r, rd = base_state[0:3], base_state[3:6]
    accel_W = rdd_des + K_D * (rd_des - rd) + K_P * (r_des - r)

    # The desired acceleration in the platform frame, d/dt(R^T rd): it includes the
    # turning of the frame under the planned velocity (the Rdot^T nu term).
    cos_theta, sin_theta = np.cos(r[2]), np.sin(r[2])
    v_x, v_y, omega = eta * direction[0], eta * direction[1], eta * direction[2] / length
    accel_scaled = np.array([
        cos_theta * accel_W[0] + sin_theta * accel_W[1] + omega * v_y,
        -sin_theta * accel_W[0] + cos_theta * accel_W[1] - omega * v_x,
        length * accel_W[2]])

    # nu_scaled = eta s with |s| = 1, so nu_scaled_dot = w s + eta s_dot, s_dot _|_ s.
    # The part along s is w; the rest needs s_dot = rest / eta. Below eta_epsilon we
    # divide by +-eta_epsilon instead (keeping eta's sign, + at 0): at standstill the
    # wheels then turn towards the desired acceleration at a bounded rate, and the
    # achieved acceleration across s never points the wrong way.
    eta_dot = direction @ accel_scaled
    across = accel_scaled - eta_dot * direction
    if abs(eta) >= settings.eta_epsilon:
        regularized_eta = eta
    else:
        regularized_eta = settings.eta_epsilon if eta >= 0 else -settings.eta_epsilon
    direction_dot = across / regularized_eta
    turn_rate_squared = direction_dot @ direction_dot
    if turn_rate_squared > settings.steering_rate_limit ** 2:
        direction_dot = direction_dot * (
            settings.steering_rate_limit / np.sqrt(turn_rate_squared))

    # u_i: contact-point velocity of wheel i per unit eta. Its direction is the
    # wheel's planned steering angle (modulo pi); the rate at which it turns,
    # d/dt atan2(u_y, u_x) = (u x u_dot) / |u|^2, is the wheel's planned steering
    # rate. Both are regularized where u_i -> 0, the ICR on wheel i, where any angle
    # fits.
    unit_twist = np.array([direction[0], direction[1], direction[2] / length])
    u = contact_point_velocities(settings.positions, unit_twist)
    u_squared = u[:, 0] ** 2 + u[:, 1] ** 2
    regularized_u_squared = u_squared + settings.icr_epsilon ** 2

    def planned_wheel_turning(direction_dot):
        u_dot = contact_point_velocities(settings.positions, np.array(
            [direction_dot[0], direction_dot[1], direction_dot[2] / length]))
        return u_dot, (u[:, 0] * u_dot[:, 1] - u[:, 1] * u_dot[:, 0]) / regularized_u_squared

    # Turn s no faster than every wheel can follow, keeping part of the
    # steering-rate limit for the angle feedback.
    u_dot, planned_steering_rates = planned_wheel_turning(direction_dot)
    fastest = max(abs(planned_steering_rates))
    allowed = _FEEDFORWARD_SHARE * settings.steering_rate_limit
    if fastest > allowed:
        direction_dot = direction_dot * (allowed / fastest)
        u_dot, planned_steering_rates = planned_wheel_turning(direction_dot)

    # Each wheel's angle error to u_i modulo pi (a wheel may roll either way), in
    # [-pi/2, pi/2]; it fades out near the ICR.
    icr_weight = u_squared / regularized_u_squared
    cos_beta, sin_beta = np.cos(steering_angles), np.sin(steering_angles)
    u_along = cos_beta * u[:, 0] + sin_beta * u[:, 1]
    u_across = cos_beta * u[:, 1] - sin_beta * u[:, 0]
    misalignment = 0.5 * np.arctan2(2 * u_across * u_along, u_along ** 2 - u_across ** 2)

    # Keep eta where no wheel would need more than the wheel-speed limit.
    eta_max = settings.wheel_radius * settings.wheel_speed_limit / np.sqrt(max(u_squared))
    eta_dot = _clip(eta_dot, _ETA_LIMIT_RATE * (-eta_max - eta),
                    _ETA_LIMIT_RATE * (eta_max - eta))
    direction_dot_total = direction_dot + _SPHERE_RETURN_RATE * (
        1 - direction_raw @ direction_raw) * direction_raw

    steering_rate_cmd = saturate(
        planned_steering_rates + steering_angle_gain * icr_weight * misalignment,
        settings.steering_rate_limit)

    # Drive: roll with the planned contact velocity's component along the wheel as it
    # is, so a wheel that is still turning pushes only as much as it can without slip.
    # The command's time derivative goes to the drive loops as acceleration feedforward.
    drive_speed = eta * u_along / settings.wheel_radius
    drive_speed_cmd = saturate(drive_speed, settings.wheel_speed_limit)
    u_dot_along = cos_beta * u_dot[:, 0] + sin_beta * u_dot[:, 1]
    drive_accel = (eta_dot * u_along + eta * (steering_rate_cmd * u_across + u_dot_along)
                   ) / settings.wheel_radius
    drive_accel_ff = np.where(np.abs(drive_speed) < settings.wheel_speed_limit,
                              drive_accel, 0 * drive_accel)
    return _VelocityLawResult(eta_dot=eta_dot, direction_dot=direction_dot_total,
                              steering_rate_cmd=steering_rate_cmd,
                              drive_speed_cmd=drive_speed_cmd,
                              drive_accel_ff=drive_accel_ff)


@TemplateSystem.define("Type12VelocityController_", T_list=(float, AutoDiffXd))
def Type12VelocityController_(T):

    class Impl(LeafSystem_[T]):
        """Dynamic feedback linearization of a type (1,2) platform (Giordano et al. 2009).

        .. pydrake_system::
            name: Type12VelocityController
            input_ports:
            - r_des
            - rd_des
            - rdd_des
            - base_state
            - steering_angles
            output_ports:
            - steering_rate_cmd
            - drive_speed_cmd
            - drive_accel_ff
            - mobility

        Inputs: ``r_des``, ``rd_des``, ``rdd_des`` (3 each): desired (x, y, theta) in
        the world frame and its first two time derivatives (m, rad, per s, per s^2).
        ``base_state`` (6): measured (x, y, theta, v_x, v_y, omega), velocities in
        the world frame. ``steering_angles`` (N): measured wheel steering angles
        (rad).

        State (4), the dynamic extension: the mobility ``eta`` (m/s) with
        ``eta_dot = w``, and the direction of motion ``s`` (unit 3-vector; the
        platform's two steering coordinates) with ``s_dot = zeta`` tangent to the
        sphere. The planned body twist is ``nu = eta * (s_x, s_y, s_z / L)``
        (:mod:`wbimp_drake.platforms.type12.kinematics`). The outer loop asks for
        ``rdd = rdd_des + K_D (rd_des - rd) + K_P (r_des - r)`` per world axis (theta
        is not wrapped: r_des and r are continuous angles); in the platform frame,
        with the ``Rdot^T nu`` term, that is a desired ``d/dt (eta s) = w s + eta
        zeta``: ``w`` is its part along ``s``, ``zeta`` the rest divided by ``eta``.
        Integrating ``s`` on the sphere in R^3 leaves no chart singularity; the
        physical ones are handled so:

        - standstill (eta = 0), where the decoupling matrix ``[s, eta ds/dbeta]``
          has rank 1: below ``eta_epsilon`` we divide by ``+-eta_epsilon`` (the sign
          of eta, + at 0), so the desired acceleration across ``s`` turns the
          wheels at a bounded rate and is never achieved in the wrong direction;
        - a start that needs sideways motion is that case: ``s`` turns towards the
          desired acceleration while eta stays ~0 (w = s . accel is ~0 as long as
          ``s`` is across it), so the wheels re-orient first and then drive; the
          tracking error this costs is fed back;
        - reversal of direction: eta is signed and passes through 0 with ``s``
          continuous, so no wheel turns by pi (wheel angles count modulo pi, the
          drive speed's sign says which way the wheel rolls);
        - the ICR on wheel i: that wheel's contact point is at rest and any angle
          is exact, so its planned steering rate ``(u x u_dot) / (|u|^2 +
          icr_epsilon^2)`` and its angle feedback fade out;
        - ``s`` turns no faster than every wheel can follow within 80 % of the
          steering-rate limit (and never faster than the limit itself); eta is kept
          where no wheel needs more than the wheel-speed limit; every command is
          clipped to its limit.

        Outputs: ``steering_rate_cmd`` (N, rad/s): each wheel's planned steering rate
        plus ``steering_angle_gain`` times its angle error to the planned angle
        (modulo pi). ``drive_speed_cmd`` (N, wheel spin in rad/s): the planned
        contact-point velocity projected onto the wheel's actual heading, divided by
        the wheel radius, so a wheel still turning does not push across itself.
        ``drive_accel_ff`` (N, rad/s^2): the time derivative of that command, as
        acceleration feedforward for the drive loops (0 while the speed is clipped).
        ``mobility`` (4): the state (eta, s), for logging.

        Numeric parameters, in this order: K_P (3), K_D (3), steering_angle_gain (1).
        Scalar-convertible.

        Args:
            config: the platform settings; validated here.
        """

        def _construct(self, config: Type12Config, converter=None):
            LeafSystem_[T].__init__(self, converter=converter)
            config.validate()
            self._config = config
            self._settings = _VelocityLawSettings.from_config(config)
            n = config.geometry.num_wheels
            self._r_des_port = self.DeclareVectorInputPort("r_des", 3)
            self._rd_des_port = self.DeclareVectorInputPort("rd_des", 3)
            self._rdd_des_port = self.DeclareVectorInputPort("rdd_des", 3)
            self._base_state_port = self.DeclareVectorInputPort("base_state", 6)
            self._steering_angles_port = self.DeclareVectorInputPort("steering_angles", n)
            self._K_P_index = self.DeclareNumericParameter(
                BasicVector_[T](np.asarray(config.K_P, dtype=float)))
            self._K_D_index = self.DeclareNumericParameter(
                BasicVector_[T](np.asarray(config.K_D, dtype=float)))
            self._steering_angle_gain_index = self.DeclareNumericParameter(
                BasicVector_[T]([float(config.steering_angle_gain)]))
            initial_state = np.concatenate([[0.0], config.initial_direction()])
            self.DeclareContinuousState(BasicVector_[T](initial_state))
            everything = {self.all_input_ports_ticket(), self.all_state_ticket(),
                          self.all_parameters_ticket()}
            # One evaluation of the law per context, shared by the three command
            # outputs and the derivatives.
            self._law = self.DeclareCacheEntry(
                description="velocity law",
                value_producer=ValueProducer(
                    allocate=lambda: AbstractValue.Make(object()),
                    calc=lambda context, value: value.set_value(self._calculate(context))),
                prerequisites_of_calc=everything)
            self._steering_rate_cmd_port = self.DeclareVectorOutputPort(
                "steering_rate_cmd", n, self._calc_steering_rate_cmd,
                prerequisites_of_calc=everything)
            self._drive_speed_cmd_port = self.DeclareVectorOutputPort(
                "drive_speed_cmd", n, self._calc_drive_speed_cmd,
                prerequisites_of_calc=everything)
            self._drive_accel_ff_port = self.DeclareVectorOutputPort(
                "drive_accel_ff", n, self._calc_drive_accel_ff,
                prerequisites_of_calc=everything)
            self._mobility_port = self.DeclareVectorOutputPort(
                "mobility", 4, self._calc_mobility,
                prerequisites_of_calc={self.xc_ticket()})

        def _construct_copy(self, other, converter=None):
            Impl._construct(self, other._config, converter=converter)

        def get_r_des_input_port(self):
            return self._r_des_port

        def get_rd_des_input_port(self):
            return self._rd_des_port

        def get_rdd_des_input_port(self):
            return self._rdd_des_port

        def get_base_state_input_port(self):
            return self._base_state_port

        def get_steering_angles_input_port(self):
            return self._steering_angles_port

        def get_steering_rate_cmd_output_port(self):
            return self._steering_rate_cmd_port

        def get_drive_speed_cmd_output_port(self):
            return self._drive_speed_cmd_port

        def get_drive_accel_ff_output_port(self):
            return self._drive_accel_ff_port

        def get_mobility_output_port(self):
            return self._mobility_port

        def _evaluate(self, context) -> _VelocityLawResult:
            return self._law.Eval(context)

        def _calculate(self, context) -> _VelocityLawResult:
            return _velocity_law(
                self._settings,
                context.get_numeric_parameter(self._K_P_index).CopyToVector(),
                context.get_numeric_parameter(self._K_D_index).CopyToVector(),
                context.get_numeric_parameter(
                    self._steering_angle_gain_index).CopyToVector()[0],
                self._r_des_port.Eval(context), self._rd_des_port.Eval(context),
                self._rdd_des_port.Eval(context), self._base_state_port.Eval(context),
                self._steering_angles_port.Eval(context),
                context.get_continuous_state_vector().CopyToVector())

        def DoCalcTimeDerivatives(self, context, derivatives):
            result = self._evaluate(context)
            derivatives.get_mutable_vector().SetFromVector(
                np.concatenate([[result.eta_dot], result.direction_dot]))

        def _calc_steering_rate_cmd(self, context, output: BasicVector_[T]):
            output.SetFromVector(self._evaluate(context).steering_rate_cmd)

        def _calc_drive_speed_cmd(self, context, output: BasicVector_[T]):
            output.SetFromVector(self._evaluate(context).drive_speed_cmd)

        def _calc_drive_accel_ff(self, context, output: BasicVector_[T]):
            output.SetFromVector(self._evaluate(context).drive_accel_ff)

        def _calc_mobility(self, context, output: BasicVector_[T]):
            output.SetFromVector(context.get_continuous_state_vector().CopyToVector())

    return Impl


Type12VelocityController = Type12VelocityController_[None]


@TemplateSystem.define("WheelVelocityLoops_", T_list=(float, AutoDiffXd))
def WheelVelocityLoops_(T):

    class Impl(LeafSystem_[T]):
        """Steering and drive actuators of N wheels, each behind a velocity loop.

        .. pydrake_system::
            name: WheelVelocityLoops
            input_ports:
            - steering_rate_cmd
            - drive_speed_cmd
            - drive_accel_ff
            output_ports:
            - steering_angles
            - steering_rates
            - wheel_angles
            - drive_speeds

        Each actuator's rate follows its command as a first-order lag of the loop's
        bandwidth: ``d/dt beta_dot = omega_s (beta_dot_cmd - beta_dot)`` and
        ``d/dt phi_dot = phi_ddot_ff + omega_d (phi_dot_cmd - phi_dot)``, with the
        drive's acceleration feedforward ``phi_ddot_ff`` (``drive_accel_ff``, rad/s^2;
        connect zeros for a plain velocity loop). Without it the drives lag by
        ``phi_ddot / omega_d``, differently per wheel, and the wheels slide against
        each other in curves. The state is
        (beta, beta_dot, phi, phi_dot), N each: steering angle (rad) and rate
        (rad/s), wheel spin angle (rad) and speed (rad/s). The wheels are not joints
        of the MultibodyPlant; their inertia is taken to be inside the loops.

        Numeric parameter (2): (steering bandwidth, drive bandwidth) in rad/s.
        Scalar-convertible; no direct feedthrough.

        Args:
            config: the platform settings (number of wheels, bandwidths, initial
                steering angles); validated here.
        """

        def _construct(self, config: Type12Config, converter=None):
            LeafSystem_[T].__init__(self, converter=converter)
            config.validate()
            self._config = config
            n = config.geometry.num_wheels
            self._num_wheels = n
            self._steering_rate_cmd_port = self.DeclareVectorInputPort(
                "steering_rate_cmd", n)
            self._drive_speed_cmd_port = self.DeclareVectorInputPort("drive_speed_cmd", n)
            self._drive_accel_ff_port = self.DeclareVectorInputPort("drive_accel_ff", n)
            self._bandwidths_index = self.DeclareNumericParameter(BasicVector_[T](
                np.array([config.steering_bandwidth, config.drive_bandwidth], dtype=float)))
            initial_state = np.zeros(4 * n)
            initial_state[0:n] = config.initial_steering_angles()
            self.DeclareContinuousState(BasicVector_[T](initial_state))
            state = {self.xc_ticket()}
            self._outputs = {}
            for block, port_name in enumerate(
                    ("steering_angles", "steering_rates", "wheel_angles", "drive_speeds")):
                self._outputs[port_name] = self.DeclareVectorOutputPort(
                    port_name, n, self._state_block_calculator(block),
                    prerequisites_of_calc=state)

        def _construct_copy(self, other, converter=None):
            Impl._construct(self, other._config, converter=converter)

        def _state_block_calculator(self, block: int):
            n = self._num_wheels

            def calc(context, output):
                state = context.get_continuous_state_vector().CopyToVector()
                output.SetFromVector(state[block * n:(block + 1) * n])

            return calc

        def get_steering_rate_cmd_input_port(self):
            return self._steering_rate_cmd_port

        def get_drive_speed_cmd_input_port(self):
            return self._drive_speed_cmd_port

        def get_drive_accel_ff_input_port(self):
            return self._drive_accel_ff_port

        def get_steering_angles_output_port(self):
            return self._outputs["steering_angles"]

        def get_steering_rates_output_port(self):
            return self._outputs["steering_rates"]

        def get_wheel_angles_output_port(self):
            return self._outputs["wheel_angles"]

        def get_drive_speeds_output_port(self):
            return self._outputs["drive_speeds"]

        def DoCalcTimeDerivatives(self, context, derivatives):
            n = self._num_wheels
            steering_bandwidth, drive_bandwidth = context.get_numeric_parameter(
                self._bandwidths_index).CopyToVector()
            state = context.get_continuous_state_vector().CopyToVector()
            steering_rates, drive_speeds = state[n:2 * n], state[3 * n:4 * n]
            steering_accels = steering_bandwidth * (
                self._steering_rate_cmd_port.Eval(context) - steering_rates)
            drive_accels = self._drive_accel_ff_port.Eval(context) + drive_bandwidth * (
                self._drive_speed_cmd_port.Eval(context) - drive_speeds)
            derivatives.get_mutable_vector().SetFromVector(
                np.concatenate([steering_rates, steering_accels, drive_speeds,
                                drive_accels]))

    return Impl


WheelVelocityLoops = WheelVelocityLoops_[None]


@TemplateSystem.define("BaseVelocityServo_", T_list=(float, AutoDiffXd))
def BaseVelocityServo_(T):

    class Impl(LeafSystem_[T]):
        """Stiff velocity servo of the base towards the twist the wheels produce.

        .. pydrake_system::
            name: BaseVelocityServo
            input_ports:
            - base_state
            - wheel_twist
            output_ports:
            - f_r

        ``base_state`` (6): (x, y, theta, v_x, v_y, omega) with velocities in the
        world frame. ``wheel_twist`` (3): body twist (v_x, v_y, omega) in the platform
        frame. ``f_r`` (3): generalized force (N, N, N m) on the base's planar joint,
        ``f_r = D (R(theta) wheel_twist - rd)``: a stand-in for the rolling
        constraints, stiff enough that the upper body cannot push the base off the
        wheels' motion.

        Numeric parameter (3): the damping D on (x, y, theta) (N s/m, N s/m, N m s).
        Scalar-convertible.

        Args:
            damping: initial value of D.
        """

        def _construct(self, damping, converter=None):
            LeafSystem_[T].__init__(self, converter=converter)
            self._damping = np.asarray(damping, dtype=float)
            self._base_state_port = self.DeclareVectorInputPort("base_state", 6)
            self._wheel_twist_port = self.DeclareVectorInputPort("wheel_twist", 3)
            self._damping_index = self.DeclareNumericParameter(
                BasicVector_[T](self._damping))
            self._f_r_port = self.DeclareVectorOutputPort(
                "f_r", 3, self._calc_f_r,
                prerequisites_of_calc={self.all_input_ports_ticket(),
                                       self.all_parameters_ticket()})

        def _construct_copy(self, other, converter=None):
            Impl._construct(self, other._damping, converter=converter)

        def get_base_state_input_port(self):
            return self._base_state_port

        def get_wheel_twist_input_port(self):
            return self._wheel_twist_port

        def get_f_r_output_port(self):
            return self._f_r_port

        def _calc_f_r(self, context, output: BasicVector_[T]):
            base_state = self._base_state_port.Eval(context)
            v_x, v_y, omega = self._wheel_twist_port.Eval(context)
            cos_theta, sin_theta = np.cos(base_state[2]), np.sin(base_state[2])
            wheel_velocity_W = np.array([cos_theta * v_x - sin_theta * v_y,
                                         sin_theta * v_x + cos_theta * v_y, omega])
            damping = context.get_numeric_parameter(self._damping_index).CopyToVector()
            output.SetFromVector(damping * (wheel_velocity_W - base_state[3:6]))

    return Impl


BaseVelocityServo = BaseVelocityServo_[None]


@dataclass
class Type12PlatformPorts:
    """What :func:`add_type12_platform` added: its systems and the ports to wire.

    Inputs for the caller to connect: ``r_des``, ``rd_des``, ``rdd_des`` (3 each,
    world frame), ``plant_state`` (the plant's full state, base planar joint first).
    Output for the caller to add to the plant's applied generalized force: ``f_r`` (3).
    The other outputs are for logging: per wheel ``steering_angles`` (rad),
    ``drive_speeds`` (rad/s), ``steering_rate_cmd`` (rad/s), ``drive_speed_cmd``
    (rad/s); ``slip_speed`` (1, m/s, the largest sliding speed over the wheels);
    ``wheel_twist`` (3, the body twist the wheels produce, platform frame).
    """

    controller: Type12VelocityController_[float]
    wheel_loops: WheelVelocityLoops_[float]
    twist_estimator: WheelTwistEstimator_[float]
    base_servo: BaseVelocityServo_[float]
    base_state_selector: MatrixGain
    r_des: InputPort
    rd_des: InputPort
    rdd_des: InputPort
    plant_state: InputPort
    f_r: OutputPort
    steering_angles: OutputPort
    drive_speeds: OutputPort
    steering_rate_cmd: OutputPort
    drive_speed_cmd: OutputPort
    slip_speed: OutputPort
    wheel_twist: OutputPort


def add_type12_platform(builder: DiagramBuilder, *, config: Type12Config,
                        plant: MultibodyPlant,
                        name: str = "type12_platform") -> Type12PlatformPorts:
    """Adds the type (1,2) platform's controller, wheel loops and base servo.

    Nothing is connected to the plant: the caller connects ``plant_state`` and adds
    ``f_r`` to the plant's applied generalized force (see Type12PlatformPorts).

    Args:
        builder: where the systems go (names start with ``name``).
        config: the platform settings; validated here (ConfigError on bad input).
        plant: the finalized plant whose first joint is the base's PlanarJoint, so
            that q[0:3] = (x, y, theta) and v[0:3] = (v_x, v_y, omega) in the world
            frame. Read only: its size, and the base's mass and yaw inertia in its
            default context, which scale the servo damping.
        name: prefix of the added systems' names.
    """
    config.validate()
    if not plant.is_finalized():
        raise ValueError("add_type12_platform needs a finalized plant")
    num_positions, num_velocities = plant.num_positions(), plant.num_velocities()
    if num_positions < 3 or num_velocities < 3:
        raise ValueError(
            f"add_type12_platform needs a plant with a planar base joint first, got "
            f"{num_positions} positions and {num_velocities} velocities")

    # M_rr's diagonal (total mass twice, yaw inertia) does not depend on theta.
    mass_matrix = plant.CalcMassMatrix(plant.CreateDefaultContext())
    base_inertia = np.diag(mass_matrix)[0:3]
    servo_damping = config.servo_bandwidth * base_inertia

    selection = np.zeros((6, num_positions + num_velocities))
    selection[0:3, 0:3] = np.eye(3)
    selection[3:6, num_positions:num_positions + 3] = np.eye(3)
    selector = builder.AddNamedSystem(f"{name}_base_state", MatrixGain(selection))
    controller = builder.AddNamedSystem(
        f"{name}_velocity_controller", Type12VelocityController(config))
    wheel_loops = builder.AddNamedSystem(f"{name}_wheel_loops", WheelVelocityLoops(config))
    twist_estimator = builder.AddNamedSystem(
        f"{name}_twist_estimator", WheelTwistEstimator(config.geometry))
    base_servo = builder.AddNamedSystem(
        f"{name}_base_servo", BaseVelocityServo(servo_damping))

    builder.Connect(selector.get_output_port(), controller.get_base_state_input_port())
    builder.Connect(selector.get_output_port(), base_servo.get_base_state_input_port())
    builder.Connect(wheel_loops.get_steering_angles_output_port(),
                    controller.get_steering_angles_input_port())
    builder.Connect(controller.get_steering_rate_cmd_output_port(),
                    wheel_loops.get_steering_rate_cmd_input_port())
    builder.Connect(controller.get_drive_speed_cmd_output_port(),
                    wheel_loops.get_drive_speed_cmd_input_port())
    builder.Connect(controller.get_drive_accel_ff_output_port(),
                    wheel_loops.get_drive_accel_ff_input_port())
    builder.Connect(wheel_loops.get_steering_angles_output_port(),
                    twist_estimator.get_steering_angles_input_port())
    builder.Connect(wheel_loops.get_drive_speeds_output_port(),
                    twist_estimator.get_drive_speeds_input_port())
    builder.Connect(twist_estimator.get_wheel_twist_output_port(),
                    base_servo.get_wheel_twist_input_port())

    return Type12PlatformPorts(
        controller=controller, wheel_loops=wheel_loops, twist_estimator=twist_estimator,
        base_servo=base_servo, base_state_selector=selector,
        r_des=controller.get_r_des_input_port(),
        rd_des=controller.get_rd_des_input_port(),
        rdd_des=controller.get_rdd_des_input_port(),
        plant_state=selector.get_input_port(),
        f_r=base_servo.get_f_r_output_port(),
        steering_angles=wheel_loops.get_steering_angles_output_port(),
        drive_speeds=wheel_loops.get_drive_speeds_output_port(),
        steering_rate_cmd=controller.get_steering_rate_cmd_output_port(),
        drive_speed_cmd=controller.get_drive_speed_cmd_output_port(),
        slip_speed=twist_estimator.get_slip_speed_output_port(),
        wheel_twist=twist_estimator.get_wheel_twist_output_port())


def add_type12_base_body(plant: MultibodyPlant, *, name: str = "platform",
                         mass: float = PLATFORM_MASS) -> PlanarJoint:
    """Adds the platform body on a PlanarJoint to the world, for a plant of one's own.

    The body is a uniform solid box of ``PLATFORM_LENGTH x PLATFORM_WIDTH x
    PLATFORM_HEIGHT`` (0.79 x 0.45 x 0.4 m, the height assumed), centre of mass at the
    joint frame: for 145 kg, I_xx = 4.38, I_yy = 9.47, I_zz = m (l^2 + w^2) / 12 =
    9.99 kg m^2. Add it before any other joint so that q[0:3], v[0:3] are the base's.

    Args:
        plant: a plant not yet finalized.
        name: the body's name; the joint is ``f"{name}_planar"``.
        mass: body mass (kg).

    Returns:
        the PlanarJoint (q = (x, y, theta), v in the world frame).
    """
    body = plant.AddRigidBody(name, SpatialInertia.SolidBoxWithMass(
        mass, PLATFORM_LENGTH, PLATFORM_WIDTH, PLATFORM_HEIGHT))
    return plant.AddJoint(PlanarJoint(f"{name}_planar", plant.world_frame(),
                                      body.body_frame()))
