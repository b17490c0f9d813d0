"""A disturbance observer on the platform's velocity command (Ohnishi et al. 1996).

The derivation is in docs/observers.md; the idea (docs/architecture.md, section 9):
the platform's nominal model is the one the controller was designed for, the ideal
velocity source rd = u of Sect. 3.1, so its nominal inverse maps the measured base
velocity rd to the command u_n = rd that would have produced it. Whatever makes the
real base differ (its inertia behind a velocity loop of finite bandwidth, a delay,
pushes, the wheel loops) is one equivalent disturbance on the command,
d = rd - u. A first-order Q-filter of bandwidth g limits the estimate,

    d_hat = g / (s + g) (rd - u),

and the estimate is subtracted from the admittance's command: u = rd_cmd - d_hat.
With the state z = d_hat per base axis,

    z' = g (rd - u - z),   u = rd_cmd - z.

Substituting u gives z' = g (rd - rd_cmd): with this nominal model and this Q the
observer is integral action on the base velocity error (docs/observers.md says why
that is the classic equivalence). As g -> infinity, rd -> rd_cmd: the ideal platform.
"""

import dataclasses
import typing

import numpy as np

from pydrake.multibody.plant import MultibodyPlant
from pydrake.systems.framework import (
    BasicVector_,
    Context_,
    ContinuousState_,
    DiagramBuilder,
    InputPort_,
    LeafSystem_,
    OutputPort_,
)
from pydrake.systems.scalar_conversion import TemplateSystem

from wbimp_drake.common.errors import ConfigError
from wbimp_drake.common.validation import require_nonnegative
from wbimp_drake.platforms.ports import PlatformPorts

@dataclasses.dataclass
class DisturbanceObserverConfig:
    """``platform.observer``: the disturbance observer on the velocity command.

    Attributes:
        bandwidth: g, the Q-filter's bandwidth (rad/s); 0 for no observer.
    """

    bandwidth: float = 0.0

    def is_active(self) -> bool:
        return self.bandwidth > 0

    def describe(self) -> str:
        """E.g. "observer 50 rad/s"; "" without an observer."""
        return f"observer {self.bandwidth:g} rad/s" if self.is_active() else ""

    def validate(self, field: str = "platform.observer", kind: typing.Optional[str] = None,
                 observable_kinds: tuple[str, ...] = ()) -> None:
        """Checks the bandwidth, and that ``kind`` is among the ``observable_kinds``
        (the registry's kinds with a velocity command) when the observer is on."""
        require_nonnegative(self.bandwidth, f"{field}.bandwidth")
        if self.is_active() and kind is not None and kind not in observable_kinds:
            raise ConfigError(
                f"{field}.bandwidth must be 0 on the {kind} platform (it has no velocity "
                f"loop to observe; the observer sits on {' and '.join(observable_kinds)}), "
                f"got {self.bandwidth}"
            )


def observer_law(rd_cmd: np.ndarray, rd: np.ndarray, z: np.ndarray, bandwidth: float
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(z', u, d_hat) of the observer: u = rd_cmd - z, z' = g (rd - u - z), d_hat = z."""
    u = rd_cmd - z
    return bandwidth * (rd - u - z), u, z


@TemplateSystem.define("DisturbanceObserver_")
def DisturbanceObserver_(T: type) -> type:
    class Impl(LeafSystem_[T]):
        """Corrects the base velocity command by the estimated disturbance.

        .. pydrake_system::

            name: DisturbanceObserver
            input_ports:
            - state
            - rd_cmd
            output_ports:
            - rd_des
            - disturbance

        ``state`` is the plant's (q, v), of which the observer reads the base
        velocity rd = v[:n_r]; ``rd_cmd`` the admittance's rd_des; ``rd_des`` the
        corrected command u the platform receives; ``disturbance`` d_hat, the
        estimated disturbance on the command (m/s, rad/s). Continuous state z =
        d_hat (n_r), zero at rest. Numeric parameter: the bandwidth g (1/s).

        Args:
            num_base: n_r, the base coordinates.
            num_positions: the plant's positions (v starts after them in ``state``).
            num_states: the size of ``state``.
            bandwidth: g (rad/s), > 0.
        """

        def _construct(self, num_base, num_positions, num_states, bandwidth, converter=None):
            LeafSystem_[T].__init__(self, converter=converter)
            if not bandwidth > 0:
                raise ConfigError(f"platform.observer.bandwidth must be > 0, got {bandwidth}")
            self._sizes = (num_base, num_positions, num_states)
            self._bandwidth_init = float(bandwidth)
            self._bandwidth = self.DeclareNumericParameter(BasicVector_[T]([bandwidth]))
            self.DeclareContinuousState(num_base)
            self._state = self.DeclareVectorInputPort("state", num_states)
            self._rd_cmd = self.DeclareVectorInputPort("rd_cmd", num_base)
            # u reads rd_cmd and z only: no direct path from the plant's state.
            self._rd_des = self.DeclareVectorOutputPort(
                "rd_des", num_base, self._calc_rd_des,
                prerequisites_of_calc={self._rd_cmd.ticket(), self.xc_ticket()})
            self._disturbance = self.DeclareVectorOutputPort(
                "disturbance", num_base, self._calc_disturbance,
                prerequisites_of_calc={self.xc_ticket()})

        def _construct_copy(self, other, converter=None):
            Impl._construct(self, *other._sizes, other._bandwidth_init, converter=converter)

        def get_state_input_port(self) -> InputPort_[T]:
            return self._state

        def get_rd_cmd_input_port(self) -> InputPort_[T]:
            return self._rd_cmd

        def get_rd_des_output_port(self) -> OutputPort_[T]:
            return self._rd_des

        def get_disturbance_output_port(self) -> OutputPort_[T]:
            return self._disturbance

        def set_bandwidth(self, context: Context_[T], bandwidth: float) -> None:
            if not bandwidth > 0:
                raise ConfigError(f"platform.observer.bandwidth must be > 0, got {bandwidth}")
            context.get_mutable_numeric_parameter(self._bandwidth).SetFromVector([bandwidth])

        def _z(self, context):
            return context.get_continuous_state_vector().CopyToVector()

        def _calc_rd_des(self, context, output):
            output.SetFromVector(self._rd_cmd.Eval(context) - self._z(context))

        def _calc_disturbance(self, context, output):
            output.SetFromVector(self._z(context))

        def DoCalcTimeDerivatives(self, context: Context_[T], derivatives: ContinuousState_[T]) -> None:
            nr, npos, _ = self._sizes
            rd = self._state.Eval(context)[npos : npos + nr]
            g = context.get_numeric_parameter(self._bandwidth).GetAtIndex(0)
            z_dot, _, _ = observer_law(self._rd_cmd.Eval(context), rd, self._z(context), g)
            derivatives.get_mutable_vector().SetFromVector(z_dot)

    return Impl


DisturbanceObserver = DisturbanceObserver_[None]


def add_disturbance_observer(builder: DiagramBuilder, *, config: DisturbanceObserverConfig,
                             platform: PlatformPorts, plant: MultibodyPlant) -> PlatformPorts:
    """Puts a DisturbanceObserver in front of ``platform``'s rd_des input.

    ``platform`` is the PlatformPorts of an observable kind (PlatformTraits); the
    observer reads ``plant``'s state. Returns the platform's PlatformPorts with
    ``rd_des`` now the observer's rd_cmd input and the observer among its subsystems.
    """
    if not platform.traits.observable:
        raise ConfigError(f"platform.observer: the {platform.kind} platform has no velocity loop")
    nr = platform.rd_des.size()
    observer = builder.AddNamedSystem("disturbance_observer", DisturbanceObserver(
        nr, plant.num_positions(), plant.num_multibody_states(), config.bandwidth))
    builder.Connect(plant.get_state_output_port(), observer.get_state_input_port())
    builder.Connect(observer.get_rd_des_output_port(), platform.rd_des)
    return dataclasses.replace(
        platform,
        inputs={**platform.inputs, "rd_des": observer.get_rd_cmd_input_port()},
        outputs={**platform.outputs, "disturbance": observer.get_disturbance_output_port()},
        subsystems={**platform.subsystems, "disturbance_observer": observer},
    )
