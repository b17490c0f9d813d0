"""The lag platform (docs/architecture.md, section 3.2): rd follows rd_des through a low-pass."""

import dataclasses

import numpy as np
from numba.extending import register_jitable

from pydrake.systems.framework import BasicVector_, Context, ContinuousState, InputPort

from wbimp_drake.common.errors import ConfigError
from wbimp_drake.common.jit_cache import compiled_from
from wbimp_drake.common.validation import require_positive
from wbimp_drake.platforms.base_force import (
    AccelerationPlatformShell,
    acceleration_platform_kind,
    define_acceleration_platform,
)
from wbimp_drake.platforms.ports import PlatformTraits
from wbimp_drake.platforms.prescribed_base import PrescribedLaw, prescribed_variant

compiled_from(__file__)  # its base acceleration is compiled into PrescribedBase's kernels


@dataclasses.dataclass
class LagPlatformConfig:
    """A velocity-controlled base of finite bandwidth: rdd = omega_v (rd_cmd - rd).

    rd_cmd is rd_des, or with a ``delay`` T > 0 rd_des through the first-order Pade
    approximant (1 - s T/2) / (1 + s T/2) of e^(-s T): unit gain, the phase of a
    pure delay at low frequencies. The ideal platform's rd = rd_des is the limit
    omega_v -> infinity, T = 0. The base position is not fed back, as on a
    velocity-controlled platform: r drifts from r_des by whatever the lag integrates.

    Attributes:
        bandwidth: omega_v, per base axis alike (rad/s, i.e. 1/s).
        delay: T (s); 0 for none.
    """

    bandwidth: float = 20.0
    delay: float = 0.0

    def describe(self) -> str:
        """E.g. "20 rad/s, 0.1 s delay"."""
        return f"{self.bandwidth:g} rad/s" + (f", {self.delay:g} s delay" if self.delay else "")

    def validate(self, field: str = "platform.lag") -> None:
        require_positive(self.bandwidth, f"{field}.bandwidth")
        if not (self.delay >= 0 and np.isfinite(self.delay)):
            raise ConfigError(f"{field}.delay must be >= 0, got {self.delay}")


@register_jitable
def lag_acceleration(rd: np.ndarray, rd_cmd: np.ndarray, bandwidth: float) -> np.ndarray:
    """a = omega_v (rd_cmd - rd): the base velocity follows rd_cmd through a lag."""
    return bandwidth * (rd_cmd - rd)


@register_jitable
def pade_delay(rd_des: np.ndarray, w: np.ndarray, delay: float) -> tuple[np.ndarray, np.ndarray]:
    """(w', rd_cmd) of the first-order Pade delay of rd_des, state w (one per axis).

    w' = (2/T) (rd_des - w), rd_cmd = 2 w - rd_des; rd_cmd = rd_des for T = 0.
    """
    if delay == 0:
        return 0 * w, rd_des
    return (2.0 / delay) * (rd_des - w), 2.0 * w - rd_des


def _prescribed_acceleration(r, rd, references, w, gains):
    n = r.size
    w_dot, rd_cmd = pade_delay(references[n:2 * n], w, gains[1])
    return lag_acceleration(rd, rd_cmd, gains[0]), w_dot


def prescribed_law(config: LagPlatformConfig) -> PrescribedLaw:
    """The lag platform's acceleration for the PrescribedBase, with the Pade state w
    (one per base axis) when it has a delay."""
    config.validate()
    gains = np.array([config.bandwidth, config.delay], dtype=float)
    return PrescribedLaw(_prescribed_acceleration, gains, 1 if config.delay > 0 else 0)


class _LagShell(AccelerationPlatformShell):
    """Chooses the base force that gives the plant's base rdd = omega_v (rd_cmd - rd).

    The force comes from the plant's own dynamics, as for the ideal platform
    (``base_force.base_force_for_acceleration``), so the base velocity is exactly
    a first-order lag of rd_cmd, whatever the upper body does. rd_cmd is the
    admittance's rd_des, or with a delay T its Pade approximant: with the
    state w (one per base axis), w' = (2/T) (rd_des - w), rd_cmd = 2 w - rd_des.
    Pushes enter when they are wired to ``external_forces`` too.

    .. pydrake_system::

        name: LagPlatform
        input_ports:
        - state
        - tau_q
        - external_forces (optional)
        - rd_des
        output_ports:
        - f_r

    Numeric parameter: the bandwidth omega_v (1/s). State: w, with a delay only.
    The plant context is a cache entry (AccelerationPlatformShell).

    Args:
        robot_plants: the system's own copy of the robot (RobotPlants).
        config: LagPlatformConfig.

    Examples
    --------
    >>> from wbimp_drake import LagPlatform, RobotConfig, RobotPlants
    >>> from wbimp_drake.platforms.lag import LagPlatformConfig
    >>> platform = LagPlatform(RobotPlants(RobotConfig()), LagPlatformConfig(bandwidth=5.0))
    >>> platform.get_output_port(0).get_name(), platform.num_continuous_states()
    ('f_r', 0)
    """

    def _build(self, T, robot_plants, config):
        self._build_shell(T, robot_plants)
        config.validate()
        self._config = config
        self._bandwidth_index = self.DeclareNumericParameter(BasicVector_[T]([config.bandwidth]))
        self._delay = float(config.delay)
        if self._delay > 0:  # at rest w = rd_des = 0
            self.DeclareContinuousState(self._nr)
        self._rd_des = self.DeclareVectorInputPort("rd_des", self._nr)

    def get_rd_des_input_port(self) -> InputPort:
        return self._rd_des

    def set_bandwidth(self, context: Context, bandwidth: float) -> None:
        bandwidth = require_positive(bandwidth, "platform.lag.bandwidth")
        context.get_mutable_numeric_parameter(self._bandwidth_index).SetFromVector([bandwidth])

    def _pade(self, context):
        w = context.get_continuous_state_vector().CopyToVector() if self._delay > 0 else 0.0
        return pade_delay(self._rd_des.Eval(context), w, self._delay)

    def DoCalcTimeDerivatives(self, context: Context, derivatives: ContinuousState) -> None:
        if self._delay == 0:
            return
        derivatives.get_mutable_vector().SetFromVector(self._pade(context)[0])

    def _commanded_acceleration(self, context, r, rd):
        bandwidth = context.get_numeric_parameter(self._bandwidth_index).GetAtIndex(0)
        return lag_acceleration(rd, self._pade(context)[1], bandwidth)


LagPlatform_ = define_acceleration_platform("LagPlatform_", _LagShell)
LagPlatform = LagPlatform_[None]

KIND = acceleration_platform_kind(
    "lag", LagPlatform_, config_type=LagPlatformConfig,
    # r_des is read by nothing: it is a structural zero mode, not a tracking error.
    traits=PlatformTraits(linearizable=True, feeds_back_r_des=False, observable=True),
    summary="rd follows rd_des through a low-pass of finite bandwidth, linearizable",
    fast=prescribed_variant(prescribed_law),
)
