"""Commanded motions and disturbances of the experiments: TCP trajectories and pushes."""

import dataclasses

import numpy as np
import numpy.typing as npt

from pydrake.common.value import AbstractValue
from pydrake.multibody.math import SpatialForce
from pydrake.multibody.plant import ExternallyAppliedSpatialForce, MultibodyPlant
from pydrake.polynomial import Polynomial
from pydrake.systems.framework import DiagramBuilder, LeafSystem, LeafSystem_, System
from pydrake.systems.primitives import TrajectorySource
from pydrake.systems.scalar_conversion import TemplateSystem
from pydrake.trajectories import PiecewisePolynomial

from wbimp_drake.common.errors import ConfigError
from wbimp_drake.common.scalars import float_value
from wbimp_drake.common.validation import require_finite_vector, require_nonnegative, require_positive


@dataclasses.dataclass
class TcpMotionConfig:
    """A smooth (minimum-jerk) displacement of the desired TCP position, as in E1.

    Attributes:
        displacement: the TCP's total displacement in the world frame (m).
        start: when the motion starts (s).
        duration: how long it takes (s); 0 for no motion.
    """

    displacement: list[float] = dataclasses.field(default_factory=lambda: [0.0, 0.0, 0.0])
    start: float = 0.5
    duration: float = 0.0

    def validate(self) -> None:
        require_finite_vector(self.displacement, "tcp_motion.displacement", size=3)
        require_nonnegative(self.start, "tcp_motion.start")
        require_nonnegative(self.duration, "tcp_motion.duration")

    def is_active(self) -> bool:
        return self.duration > 0 and np.any(np.asarray(self.displacement) != 0)


# s(phase) = 10 phase^3 - 15 phase^4 + 6 phase^5, lowest power first.
MINIMUM_JERK_COEFFICIENTS = (0.0, 0.0, 0.0, 10.0, -15.0, 6.0)


def minimum_jerk(phase: float) -> float:
    """s(0) = 0, s(1) = 1 with zero velocity and acceleration at both ends."""
    phase = min(max(phase, 0.0), 1.0)
    return phase**3 * (10.0 - 15.0 * phase + 6.0 * phase**2)


def tcp_trajectory_source(start_pose: npt.ArrayLike, config: TcpMotionConfig) -> TrajectorySource:
    """TcpTrajectory's desired TCP poses as a TrajectorySource (C++, no Python call per
    step): constant before and after the motion; along it, the minimum-jerk
    polynomial in t - start, its coefficients scaled by 1 / duration^k."""
    start_pose = np.asarray(start_pose, dtype=float)

    def constant(pose: np.ndarray) -> np.ndarray:
        return np.array([[Polynomial(value)] for value in pose], dtype=object)

    if not config.is_active():
        return TrajectorySource(PiecewisePolynomial([constant(start_pose)], [0.0, 1.0]))
    begin, duration = config.start, config.duration
    end = begin + duration
    displacement = np.r_[np.asarray(config.displacement, dtype=float), np.zeros(4)]
    scaled = [c / duration**k for k, c in enumerate(MINIMUM_JERK_COEFFICIENTS)]
    path = np.array([[Polynomial(np.r_[start_pose[i], np.multiply(scaled[1:], displacement[i])])]
                     for i in range(7)], dtype=object)
    segments, breaks = [path, constant(start_pose + displacement)], [begin, end, end + 1.0]
    if begin > 0:
        segments, breaks = [constant(start_pose)] + segments, [0.0] + breaks
    return TrajectorySource(PiecewisePolynomial(segments, breaks))


def add_tcp_command(builder: DiagramBuilder, *, config: TcpMotionConfig, start_pose: npt.ArrayLike,
                    fast: bool = False) -> System:
    """Adds the desired TCP pose source named "tcp_trajectory" (output ``tcp_des``):
    TcpTrajectory, or with ``fast`` its TrajectorySource."""
    system = tcp_trajectory_source(start_pose, config) if fast else TcpTrajectory(start_pose, config)
    return builder.AddNamedSystem("tcp_trajectory", system)


@TemplateSystem.define("TcpTrajectory_")
def TcpTrajectory_(T: type) -> type:
    class Impl(LeafSystem_[T]):
        """The desired TCP pose over time: a start pose moved by a minimum-jerk path.

        .. pydrake_system::

            name: TcpTrajectory
            output_ports:
            - tcp_des

        Args:
            start_pose: (p_WT in m, quaternion w x y z) at t = 0.
            config: TcpMotionConfig.
        """

        def _construct(self, start_pose, config, converter=None):
            LeafSystem_[T].__init__(self, converter=converter)
            self._start_pose = np.asarray(start_pose, dtype=float)
            self._config = config
            self._displacement = np.asarray(config.displacement, dtype=float)
            self.DeclareVectorOutputPort(
                "tcp_des", 7, self._calc, prerequisites_of_calc={self.time_ticket()}
            )

        def _construct_copy(self, other, converter=None):
            Impl._construct(self, other._start_pose, other._config, converter=converter)

        def _calc(self, context, output):
            config = self._config
            phase = 0.0
            if config.duration > 0:
                phase = (float_value(context.get_time()) - config.start) / config.duration
            pose = self._start_pose.copy()
            pose[:3] += minimum_jerk(phase) * self._displacement
            output.SetFromVector(pose)

    return Impl


TcpTrajectory = TcpTrajectory_[None]


@dataclasses.dataclass
class PushConfig:
    """A force on the TCP, ramped in and out smoothly, like a hand pushing (E2, E3).

    Attributes:
        force: the force in the world frame at full strength (N).
        start: when the push begins (s).
        duration: how long it lasts, ramps included (s); 0 for no push.
        ramp: the time to ramp in and out (s).
    """

    force: list[float] = dataclasses.field(default_factory=lambda: [0.0, 0.0, 0.0])
    start: float = 0.5
    duration: float = 0.0
    ramp: float = 0.1

    def validate(self) -> None:
        require_finite_vector(self.force, "push.force", size=3)
        require_nonnegative(self.start, "push.start")
        require_nonnegative(self.duration, "push.duration")
        require_positive(self.ramp, "push.ramp")
        # The force ramps in and out within the push: a longer ramp never reaches it.
        if self.duration > 0 and 2 * self.ramp > self.duration:
            raise ConfigError(
                f"push.ramp must be at most half of push.duration ({self.duration} s), "
                f"got {self.ramp}"
            )

    def is_active(self) -> bool:
        return self.duration > 0 and np.any(np.asarray(self.force) != 0)

    def force_at(self, time: float) -> np.ndarray:
        """The push force at ``time`` (N, world frame)."""
        local = time - self.start
        if local <= 0 or local >= self.duration or not self.is_active():  # cheap tests first
            return np.zeros(3)
        edge = min(local, self.duration - local, self.ramp) / self.ramp
        return np.asarray(self.force, dtype=float) * np.sin(0.5 * np.pi * edge) ** 2


class PointForce(LeafSystem):
    """A force at a point of a body, as an ExternallyAppliedSpatialForce and as a vector.

    .. pydrake_system::

        name: PointForce
        output_ports:
        - spatial_forces
        - force_W

    A subclass gives ``_force(context)`` (N, world frame) and declares the ports with
    ``_declare_force_outputs``.
    """

    def _declare_force_outputs(self, body_index, p_BoBq_B, prerequisites):
        """The two outputs, for a force on body ``body_index`` at ``p_BoBq_B`` (m, body
        frame) that depends on the tickets ``prerequisites``."""
        self._body_index = body_index
        self._p_BoBq_B = np.asarray(p_BoBq_B, dtype=float)
        self.DeclareAbstractOutputPort(
            "spatial_forces",
            lambda: AbstractValue.Make([ExternallyAppliedSpatialForce()]),
            self._calc_spatial_forces,
            prerequisites_of_calc=set(prerequisites),
        )
        self.DeclareVectorOutputPort(
            "force_W", 3, self._calc_force, prerequisites_of_calc=set(prerequisites))

    def _force(self, context) -> np.ndarray:
        raise NotImplementedError

    def _calc_spatial_forces(self, context, output):
        push = ExternallyAppliedSpatialForce()
        push.body_index = self._body_index
        push.p_BoBq_B = self._p_BoBq_B
        push.F_Bq_W = SpatialForce(np.zeros(3), self._force(context))
        output.set_value([push])

    def _calc_force(self, context, output):
        output.SetFromVector(self._force(context))


class TcpPush(PointForce):
    """Applies the PushConfig force at the TCP (a PointForce).

    .. pydrake_system::

        name: TcpPush
        output_ports:
        - spatial_forces
        - force_W

    Args:
        plant: a plant of the robot (for the TCP's body and offset).
        tcp_frame: name of the TCP frame.
        config: PushConfig.
    """

    def __init__(self, plant: MultibodyPlant, tcp_frame: str, config: PushConfig) -> None:
        super().__init__()
        frame = plant.GetFrameByName(tcp_frame)
        self._config = config
        self._declare_force_outputs(frame.body().index(), frame.GetFixedPoseInBodyFrame().translation(),
                                    {self.time_ticket()})

    def _force(self, context):
        return self._config.force_at(context.get_time())
