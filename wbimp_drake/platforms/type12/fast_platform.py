"""The type (1,2) platform for the fast simulation: one float-only system.

The velocity law, the wheel loops, the twist estimator and the base servo of
``builder.add_type12_platform`` in one LeafSystem that calls the numba kernels of
``velocity_law_kernels.py``: two Python calls per integrator stage (the servo force
and the derivatives) instead of a dozen port evaluations across five systems.
"""

import numpy as np
import numpy.typing as npt

from pydrake.systems.framework import (
    BasicVector,
    Context,
    ContinuousState,
    InputPort,
    LeafSystem,
    OutputPort,
)

from wbimp_drake.platforms.type12 import velocity_law_kernels as kernels
from wbimp_drake.platforms.type12.config import Type12Config
from wbimp_drake.platforms.type12.kinematics import rolling_matrix
from wbimp_drake.platforms.type12.velocity_law import VelocityLawSettings


class FastType12Platform(LeafSystem):
    """Velocity law, wheel loops and base servo of the type (1,2) platform (float).

    .. pydrake_system::

        name: FastType12Platform
        input_ports:
        - plant_state
        - admittance
        output_ports:
        - f_r

    ``plant_state`` is the plant's state (base planar joint first), ``admittance``
    (r_des, rd_des, rdd_des). The state is (eta, s) of Type12VelocityController, then
    (beta, beta_dot, phi, phi_dot) of WheelVelocityLoops, starting as theirs do.
    ``f_r`` is BaseVelocityServo's force for the twist of the wheel states.

    Args:
        config: Type12Config; validated here.
        num_positions: the plant's number of positions (where its velocities start).
        servo_damping: the servo's damping on (x, y, theta), as add_type12_platform sets it.
    """

    def __init__(self, config: Type12Config, num_positions: int, servo_damping: npt.ArrayLike) -> None:
        super().__init__()
        config.validate()
        self._law = VelocityLawSettings.from_config(config)
        self._K_P = np.asarray(config.K_P, dtype=float)
        self._K_D = np.asarray(config.K_D, dtype=float)
        self._gain = float(config.steering_angle_gain)
        self._bandwidths = np.array([config.steering_bandwidth, config.drive_bandwidth], dtype=float)
        self._radius = float(config.geometry.wheel_radius)
        self._pinv = np.linalg.pinv(rolling_matrix(config.geometry.positions()))
        self._damping = np.asarray(servo_damping, dtype=float)
        self._npos = num_positions
        n = config.geometry.num_wheels
        self._n = n
        initial = np.zeros(4 + 4 * n)
        initial[1:4] = config.initial_direction()
        initial[4 : 4 + n] = config.initial_steering_angles()
        self.DeclareContinuousState(BasicVector(initial))
        self._plant_state = self.DeclareVectorInputPort("plant_state", 2 * num_positions)
        self._admittance = self.DeclareVectorInputPort("admittance", 9)
        self._f_r = self.DeclareVectorOutputPort(
            "f_r", 3, self._calc_f_r,
            prerequisites_of_calc={self.xc_ticket(), self._plant_state.ticket()},
        )

    def get_plant_state_input_port(self) -> InputPort:
        return self._plant_state

    def get_admittance_input_port(self) -> InputPort:
        return self._admittance

    def get_f_r_output_port(self) -> OutputPort:
        return self._f_r

    def _base_state(self, context):
        x = self._plant_state.Eval(context)
        return np.concatenate([x[:3], x[self._npos : self._npos + 3]])

    def _calc_f_r(self, context, output):
        state = context.get_continuous_state_vector().CopyToVector()
        n = self._n
        output.SetFromVector(kernels.servo_force(
            self._pinv, self._radius, state[4 : 4 + n], state[4 + 3 * n :],
            self._base_state(context), self._damping))

    def DoCalcTimeDerivatives(self, context: Context, derivatives: ContinuousState) -> None:
        derivatives.get_mutable_vector().SetFromVector(kernels.platform_derivatives(
            self._law, self._K_P, self._K_D, self._gain, self._bandwidths,
            self._admittance.Eval(context), self._base_state(context),
            context.get_continuous_state_vector().CopyToVector()))
