"""Rollin' Justin's type (1,2) platform as Drake systems (docs/architecture.md, 3.3, 6).

Four centred steerable wheels (steering + drive each); the velocity controller has
two layers, as in the paper (Sect. 3.1, Fig. 2):

1. :class:`Type12VelocityController`, the feedback linearization of ``velocity_law.py``:
   it tracks any smooth ``r_des(t)`` = (x, y, theta) in the world frame while keeping
   the rolling constraints, and commands a steering rate and a drive speed per wheel.
2. :class:`WheelVelocityLoops`, one velocity loop of finite (by default high)
   bandwidth per actuator; the wheel angles live in its state, not in the plant.

The platform body itself lives in the caller's MultibodyPlant on a PlanarJoint
(q = (x, y, theta), v = (v_x, v_y, omega) in the world frame). Rolling without slipping
is modelled by :class:`BaseVelocityServo`, a stiff velocity servo that pushes the body
towards the twist the *actual* wheel states produce (least squares over the wheels,
``kinematics.WheelTwistEstimator``; the residual is the slip). The servo's high gain
rejects disturbances on the base, as the paper says of the real platform.

``builder.py`` wires them. All are scalar-convertible (float, AutoDiffXd); the loop
is not linearized at rest, where the feedback linearization is singular.
"""

import numpy as np

from pydrake.autodiffutils import AutoDiffXd
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import BasicVector_, Context_, ContinuousState_, InputPort_, LeafSystem_
from pydrake.systems.framework import OutputPort_, ValueProducer
from pydrake.systems.scalar_conversion import TemplateSystem

from wbimp_drake.platforms.type12.config import Type12Config
from wbimp_drake.platforms.type12.velocity_law import (
    VelocityLawResult,
    VelocityLawSettings,
    velocity_law,
)


# Each TemplateSystem f(T) here is a system's class body, so it runs over 60 lines.
@TemplateSystem.define("Type12VelocityController_", T_list=(float, AutoDiffXd))
def Type12VelocityController_(T: type) -> type:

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
            self._settings = VelocityLawSettings.from_config(config)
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

        def get_r_des_input_port(self) -> InputPort_[T]:
            return self._r_des_port

        def get_rd_des_input_port(self) -> InputPort_[T]:
            return self._rd_des_port

        def get_rdd_des_input_port(self) -> InputPort_[T]:
            return self._rdd_des_port

        def get_base_state_input_port(self) -> InputPort_[T]:
            return self._base_state_port

        def get_steering_angles_input_port(self) -> InputPort_[T]:
            return self._steering_angles_port

        def get_steering_rate_cmd_output_port(self) -> OutputPort_[T]:
            return self._steering_rate_cmd_port

        def get_drive_speed_cmd_output_port(self) -> OutputPort_[T]:
            return self._drive_speed_cmd_port

        def get_drive_accel_ff_output_port(self) -> OutputPort_[T]:
            return self._drive_accel_ff_port

        def get_mobility_output_port(self) -> OutputPort_[T]:
            return self._mobility_port

        def _evaluate(self, context) -> VelocityLawResult:
            return self._law.Eval(context)

        def _calculate(self, context) -> VelocityLawResult:
            return velocity_law(
                self._settings,
                context.get_numeric_parameter(self._K_P_index).CopyToVector(),
                context.get_numeric_parameter(self._K_D_index).CopyToVector(),
                context.get_numeric_parameter(
                    self._steering_angle_gain_index).CopyToVector()[0],
                self._r_des_port.Eval(context), self._rd_des_port.Eval(context),
                self._rdd_des_port.Eval(context), self._base_state_port.Eval(context),
                self._steering_angles_port.Eval(context),
                context.get_continuous_state_vector().CopyToVector())

        def DoCalcTimeDerivatives(self, context: Context_[T], derivatives: ContinuousState_[T]) -> None:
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
def WheelVelocityLoops_(T: type) -> type:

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

            def calc(context: Context_[T], output: BasicVector_[T]) -> None:
                state = context.get_continuous_state_vector().CopyToVector()
                output.SetFromVector(state[block * n:(block + 1) * n])

            return calc

        def get_steering_rate_cmd_input_port(self) -> InputPort_[T]:
            return self._steering_rate_cmd_port

        def get_drive_speed_cmd_input_port(self) -> InputPort_[T]:
            return self._drive_speed_cmd_port

        def get_drive_accel_ff_input_port(self) -> InputPort_[T]:
            return self._drive_accel_ff_port

        def get_steering_angles_output_port(self) -> OutputPort_[T]:
            return self._outputs["steering_angles"]

        def get_steering_rates_output_port(self) -> OutputPort_[T]:
            return self._outputs["steering_rates"]

        def get_wheel_angles_output_port(self) -> OutputPort_[T]:
            return self._outputs["wheel_angles"]

        def get_drive_speeds_output_port(self) -> OutputPort_[T]:
            return self._outputs["drive_speeds"]

        def DoCalcTimeDerivatives(self, context: Context_[T], derivatives: ContinuousState_[T]) -> None:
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
def BaseVelocityServo_(T: type) -> type:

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

        def get_base_state_input_port(self) -> InputPort_[T]:
            return self._base_state_port

        def get_wheel_twist_input_port(self) -> InputPort_[T]:
            return self._wheel_twist_port

        def get_f_r_output_port(self) -> OutputPort_[T]:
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
