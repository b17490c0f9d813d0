"""A momentum observer for the external generalized force, and a push on the base.

The generalized momentum p = M(q) v of the plant obeys (docs/observers.md)

    p' = tau + tau_ext + C^T v + tau_plant,

with tau the applied generalized force, tau_plant the plant's own (gravity, joint
damping; -g in docs/architecture.md, section 9) and C the Christoffel-symbol Coriolis
matrix, for which Mdot = C + C^T, so C^T v + tau_plant = Mdot v - h with h = C v -
tau_plant (``robot/dynamics.py: generalized_bias``). The residual

    r = K_o (p - p(0) - integral of (tau + C^T v + tau_plant + r) dt)

obeys r' = K_o (tau_ext - r): a first-order filter of tau_ext with time constant
1/K_o, from the state and the applied forces only. Its base rows estimate tau_r^ext,
which the paper's admittance (3) leaves at zero for want of sensors.
"""

import dataclasses
import typing

import numpy as np

from pydrake.common.value import AbstractValue
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import RigidBody
from pydrake.systems.framework import (
    BasicVector_,
    Context_,
    ContinuousState_,
    DiagramBuilder,
    InputPort,
    InputPort_,
    LeafSystem_,
    OutputPort,
    OutputPort_,
    ValueProducer,
)
from pydrake.systems.scalar_conversion import TemplateSystem

from wbimp_drake.common.errors import ConfigError
from wbimp_drake.common.validation import require_nonnegative
from wbimp_drake.control.tcp_commands import PointForce, PushConfig
from wbimp_drake.robot.dynamics import generalized_bias
from wbimp_drake.robot.config import RobotConfig
from wbimp_drake.robot.model import RobotPlants

# Step of the central difference of M along qdot (Mdot v); its error is O(step^2).
MDOT_STEP = 1e-5


def momentum_derivative_terms(M: np.ndarray, M_ahead: np.ndarray, M_behind: np.ndarray,
                              v: np.ndarray, h: np.ndarray, step: float = MDOT_STEP
                              ) -> tuple[np.ndarray, np.ndarray]:
    """(p, Mdot v - h): the momentum, and C^T v + tau_plant from M at q +/- step qdot."""
    M_dot = (M_ahead - M_behind) / (2.0 * step)
    return M @ v, M_dot @ v - h


def residual(gain: float, p: np.ndarray, s: np.ndarray) -> np.ndarray:
    """r = K_o (p - s), s = p(0) + the integral of (tau + C^T v + tau_plant + r)."""
    return gain * (p - s)


@TemplateSystem.define("MomentumObserver_")
def MomentumObserver_(T: type) -> type:
    class Impl(LeafSystem_[T]):
        """Estimates the external generalized force from the state and the applied force.

        .. pydrake_system::

            name: MomentumObserver
            input_ports:
            - state
            - tau
            output_ports:
            - tau_ext
            - tau_ext_r

        ``tau`` is the generalized force applied to the plant (f_r, tau_q); ``tau_ext``
        the residual r (all coordinates), ``tau_ext_r`` its base rows. Continuous
        state s (n_v), zero: the plant starts at rest (p(0) = 0). Numeric parameter:
        the gain K_o (1/s). The plant contexts at q and q +/- step qdot are cache
        entries with the state input as prerequisite.

        Args:
            robot_plants: the system's own copy of the robot (RobotPlants).
            gain: K_o (1/s), > 0.
        """

        def _construct(self, robot_plants, gain, converter=None):
            LeafSystem_[T].__init__(self, converter=converter)
            if not gain > 0:
                raise ConfigError(f"momentum_observer.gain must be > 0, got {gain}")
            self._robot_plants, self._gain_init = robot_plants, float(gain)
            model = robot_plants.model
            self._plant = robot_plants.plant_for(T)
            self._nr, self._npos, nv = model.num_base, model.num_positions, self._plant.num_velocities()
            self._gain = self.DeclareNumericParameter(BasicVector_[T]([gain]))
            self.DeclareContinuousState(nv)
            self._state = self.DeclareVectorInputPort("state", model.num_states)
            self._tau = self.DeclareVectorInputPort("tau", nv)
            self._contexts = [self._declare_context(offset) for offset in (0.0, 1.0, -1.0)]
            needs = {self._state.ticket(), self.xc_ticket(), self.all_parameters_ticket()}
            self._tau_ext = self.DeclareVectorOutputPort(
                "tau_ext", nv, self._calc_tau_ext, prerequisites_of_calc=needs)
            self._tau_ext_r = self.DeclareVectorOutputPort(
                "tau_ext_r", self._nr, self._calc_tau_ext_r, prerequisites_of_calc=needs)

        def _construct_copy(self, other, converter=None):
            Impl._construct(self, other._robot_plants, other._gain_init, converter=converter)

        def _declare_context(self, offset):
            plant = self._plant

            def load(context: Context_[T], value: AbstractValue) -> None:
                x = self._state.Eval(context)
                plant_context = value.get_mutable_value()
                plant.SetPositionsAndVelocities(plant_context, x)
                if offset:
                    qdot = plant.MapVelocityToQDot(plant_context, x[self._npos :])
                    plant.SetPositions(plant_context, x[: self._npos] + offset * MDOT_STEP * qdot)

            return self.DeclareCacheEntry(
                description=f"plant context at q + {offset:g} step qdot",
                value_producer=ValueProducer(
                    allocate=lambda: AbstractValue.Make(plant.CreateDefaultContext()), calc=load),
                prerequisites_of_calc={self._state.ticket()})

        def get_state_input_port(self) -> InputPort_[T]:
            return self._state

        def get_tau_input_port(self) -> InputPort_[T]:
            return self._tau

        def get_tau_ext_output_port(self) -> OutputPort_[T]:
            return self._tau_ext

        def get_tau_ext_r_output_port(self) -> OutputPort_[T]:
            return self._tau_ext_r

        def _terms(self, context):
            plant = self._plant
            at, ahead, behind = (entry.Eval(context) for entry in self._contexts)
            v = self._state.Eval(context)[self._npos :]
            return momentum_derivative_terms(
                plant.CalcMassMatrix(at), plant.CalcMassMatrix(ahead),
                plant.CalcMassMatrix(behind), v, generalized_bias(plant, at))

        def _residual(self, context):
            p, _ = self._terms(context)
            gain = context.get_numeric_parameter(self._gain).GetAtIndex(0)
            return residual(gain, p, context.get_continuous_state_vector().CopyToVector())

        def _calc_tau_ext(self, context, output):
            output.SetFromVector(self._residual(context))

        def _calc_tau_ext_r(self, context, output):
            output.SetFromVector(self._residual(context)[: self._nr])

        def DoCalcTimeDerivatives(self, context: Context_[T], derivatives: ContinuousState_[T]) -> None:
            _, rate = self._terms(context)
            r = self._residual(context)
            derivatives.get_mutable_vector().SetFromVector(self._tau.Eval(context) + rate + r)

    return Impl


MomentumObserver = MomentumObserver_[None]


@dataclasses.dataclass
class BasePushConfig(PushConfig):
    """A force on the base body at its origin, ramped in and out like the TCP push."""

    def validate(self, field: str = "base_push") -> None:
        try:
            super().validate()
        except ConfigError as error:
            raise ConfigError(str(error).replace("push.", f"{field}.", 1)) from None


def base_body(plant: MultibodyPlant, robot_config: RobotConfig) -> RigidBody:
    """The body the last base joint moves (the platform)."""
    return plant.GetJointByName(robot_config.base_joints[-1]).child_body()


class BasePush(PointForce):
    """Applies a BasePushConfig force at the base body's origin (a PointForce).

    .. pydrake_system::

        name: BasePush
        output_ports:
        - spatial_forces
        - force_W

    Args:
        plant: a plant of the robot.
        robot_config: RobotConfig (for the base joints).
        config: BasePushConfig.
    """

    def __init__(self, plant: MultibodyPlant, robot_config: RobotConfig, config: BasePushConfig) -> None:
        super().__init__()
        self._config = config
        self._declare_force_outputs(base_body(plant, robot_config).index(), np.zeros(3),
                                    {self.time_ticket()})

    def _force(self, context):
        return self._config.force_at(context.get_time())


@dataclasses.dataclass
class MomentumObserverConfig:
    """``momentum_observer``: the estimate of tau_r^ext fed to the admittance.

    Attributes:
        gain: K_o (1/s): the estimate follows tau_ext with time constant 1/K_o; 0 for
            no observer (the paper's tau_ext = 0).
    """

    gain: float = 0.0

    def is_active(self) -> bool:
        return self.gain > 0

    def validate(self, field: str = "momentum_observer") -> None:
        require_nonnegative(self.gain, f"{field}.gain")


def observers_fast_unsupported(base_push: BasePushConfig,
                               momentum_observer: MomentumObserverConfig) -> typing.Optional[str]:
    """None if neither is active, else why the fast path does not apply."""
    if base_push.is_active() or momentum_observer.is_active():
        return "base_push or momentum_observer (in the Drake loop only)"
    return None


def add_momentum_observer(builder: DiagramBuilder, *, config: MomentumObserverConfig,
                          robot_plants: RobotPlants, state: OutputPort, tau: OutputPort,
                          admittance: InputPort) -> typing.Optional["MomentumObserver"]:
    """Adds a MomentumObserver named "momentum_observer" reading the plant's ``state``
    and the applied generalized force ``tau`` (output ports), its tau_ext_r wired to
    the admittance's tau_ext input (an InputPort); returns it, or None when
    ``config`` is inactive."""
    if not config.is_active():
        return None
    observer = builder.AddNamedSystem("momentum_observer", MomentumObserver(robot_plants, config.gain))
    builder.Connect(state, observer.get_state_input_port())
    builder.Connect(tau, observer.get_tau_input_port())
    builder.Connect(observer.get_tau_ext_r_output_port(), admittance)
    return observer

