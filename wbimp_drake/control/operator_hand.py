"""The operator's hand of E2 (Sect. 5): it grips the TCP, moves it and lets go.

The paper's operator "disturbs the robot by moving the TCP away from the desired
equilibrium about 4 cm" and then releases it abruptly. A force tuned until the TCP
lands about 4 cm off would test its own input; a hand is a stiff spring and damper
from the TCP to a hand point that the operator moves, so the displacement is the
hand's and the force is whatever the robot resists with.
"""

import dataclasses

import numpy as np
import numpy.typing as npt

from pydrake.common.value import AbstractValue
from pydrake.multibody.plant import MultibodyPlant
from pydrake.systems.framework import InputPort, ValueProducer

from wbimp_drake.common.errors import ConfigError
from wbimp_drake.common.validation import require_finite_vector, require_nonnegative, require_positive
from wbimp_drake.control.tcp_commands import PointForce, minimum_jerk


@dataclasses.dataclass
class OperatorHandConfig:
    """A hand gripping the TCP: F = K (p_hand - p_WT) + D (v_hand - v_WT) while it holds.

    The hand grips the TCP at ``start`` where the TCP's start pose puts it (the robot
    rests there until then), moves its point by ``displacement`` along a minimum-jerk
    path in ``move`` seconds, holds it there for ``hold`` seconds and lets go at once.

    Attributes:
        stiffness: the grip's stiffness K (N/m); 0 for no hand.
        damping: the grip's damping D (N s/m).
        displacement: where the hand moves its point, from the TCP's start (m, world).
        start: when the hand grips (s).
        move: how long it takes to move the point (s).
        hold: how long it then holds the point still before letting go (s).
    """

    stiffness: float = 0.0
    damping: float = 0.0
    displacement: list[float] = dataclasses.field(default_factory=lambda: [0.0, 0.0, 0.0])
    start: float = 0.5
    move: float = 0.5
    hold: float = 0.5

    def validate(self) -> None:
        require_nonnegative(self.stiffness, "operator_hand.stiffness")
        require_nonnegative(self.damping, "operator_hand.damping")
        require_finite_vector(self.displacement, "operator_hand.displacement", size=3)
        require_nonnegative(self.start, "operator_hand.start")
        require_positive(self.move, "operator_hand.move")
        require_nonnegative(self.hold, "operator_hand.hold")
        if self.damping > 0 and self.stiffness == 0:
            raise ConfigError(
                f"operator_hand.damping is {self.damping} with operator_hand.stiffness 0: "
                "a hand without a grip"
            )

    def is_active(self) -> bool:
        return self.stiffness > 0

    def release_time(self) -> float:
        """When the hand lets go (s)."""
        return self.start + self.move + self.hold

    def hand_point(self, time: float, anchor: npt.ArrayLike) -> tuple[np.ndarray, np.ndarray]:
        """(p_hand, v_hand) at ``time`` for a grip at ``anchor`` (m, m/s, world)."""
        displacement = np.asarray(self.displacement, dtype=float)
        phase = (time - self.start) / self.move
        if phase <= 0.0 or phase >= 1.0:
            rate = 0.0
        else:  # d/dphase of the minimum-jerk path, 30 s^2 (1 - s)^2
            rate = 30.0 * phase * phase * (1.0 - phase) * (1.0 - phase) / self.move
        return np.asarray(anchor, float) + minimum_jerk(phase) * displacement, rate * displacement

    def force_at(self, time: float, anchor: npt.ArrayLike, p_WT: npt.ArrayLike,
                 v_WT: npt.ArrayLike) -> np.ndarray:
        """The hand's force on the TCP (N, world); zero before the grip and after the release."""
        if not self.is_active() or time < self.start or time >= self.release_time():
            return np.zeros(3)
        p_hand, v_hand = self.hand_point(time, anchor)
        return self.stiffness * (p_hand - np.asarray(p_WT)) + self.damping * (v_hand - np.asarray(v_WT))


class OperatorHand(PointForce):
    """The operator's hand on the TCP, a PointForce (as TcpPush).

    .. pydrake_system::

        name: OperatorHand
        input_ports:
        - state
        output_ports:
        - spatial_forces
        - force_W

    ``state`` is the plant's (positions, velocities) of the plant the hand is built for.

    Args:
        plant: a float MultibodyPlant of the robot (for the TCP's kinematics).
        tcp_frame: name of the TCP frame.
        config: OperatorHandConfig.
        anchor: where the hand grips the TCP (m, world): its start position.
    """

    def __init__(self, plant: MultibodyPlant, tcp_frame: str, config: OperatorHandConfig,
                 anchor: npt.ArrayLike) -> None:
        super().__init__()
        self._plant = plant
        self._frame = plant.GetFrameByName(tcp_frame)
        self._config = config
        self._anchor = np.asarray(anchor, dtype=float).copy()
        size = plant.num_positions() + plant.num_velocities()
        self._state = self.DeclareVectorInputPort("state", size)
        # The plant's context at the input state, a cache entry of this system.
        on_state = {self.input_port_ticket(self._state.get_index())}
        self._plant_context = self.DeclareCacheEntry(
            description="plant context",
            value_producer=ValueProducer(
                allocate=lambda: AbstractValue.Make(plant.CreateDefaultContext()),
                calc=self._calc_plant_context,
            ),
            prerequisites_of_calc=on_state,
        )
        self._force_cache = self.DeclareCacheEntry(
            description="hand force",
            value_producer=ValueProducer(
                allocate=lambda: AbstractValue.Make(np.zeros(3)), calc=self._calc_force_cache
            ),
            prerequisites_of_calc=on_state | {self.time_ticket()},
        )
        self._declare_force_outputs(self._frame.body().index(),
                                    self._frame.GetFixedPoseInBodyFrame().translation(),
                                    {self._force_cache.ticket()})

    def get_state_input_port(self) -> InputPort:
        return self._state

    def _calc_plant_context(self, context, value):
        self._plant.SetPositionsAndVelocities(value.get_mutable_value(), self._state.Eval(context))

    def _calc_force_cache(self, context, value):
        time = context.get_time()
        if not self.is_gripping(time):
            value.set_value(np.zeros(3))
            return
        plant_context = self._plant_context.Eval(context)
        p_WT = self._frame.CalcPoseInWorld(plant_context).translation()
        v_WT = self._frame.CalcSpatialVelocityInWorld(plant_context).translational()
        value.set_value(self._config.force_at(time, self._anchor, p_WT, v_WT))

    def is_gripping(self, time: float) -> bool:
        return self._config.start <= time < self._config.release_time()

    def _force(self, context):
        return self._force_cache.Eval(context)

