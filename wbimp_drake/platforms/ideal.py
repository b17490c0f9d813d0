"""The ideal platform of Sect. 3.1 (rd = rd_des), made exact inside MultibodyPlant."""

import dataclasses

import numpy as np
from numba.extending import register_jitable

from pydrake.systems.framework import BasicVector_, InputPort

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
class IdealPlatformConfig:
    """Gains of the base tracking error e = r - r_des, which obeys e'' + kd e' + kp e = 0.

    The defaults put its poles at -10 and -40 (1/s), apart from the paper's poles.

    Attributes:
        kp: stiffness of the tracking error (1/s^2).
        kd: damping of the tracking error (1/s).
    """

    kp: float = 400.0
    kd: float = 50.0

    def describe(self) -> str:
        return ""

    def validate(self, field: str = "platform.ideal") -> None:
        require_positive(self.kp, f"{field}.kp")
        require_positive(self.kd, f"{field}.kd")

    def tracking_poles(self) -> np.ndarray:
        """The two roots of s^2 + kd s + kp."""
        return np.roots([1.0, self.kd, self.kp])


@register_jitable
def ideal_acceleration(r: np.ndarray, rd: np.ndarray, r_des: np.ndarray, rd_des: np.ndarray,
                       rdd_des: np.ndarray, kp: float, kd: float) -> np.ndarray:
    """a = rdd_des + kd (rd_des - rd) + kp (r_des - r): the base follows the admittance."""
    return rdd_des + kd * (rd_des - rd) + kp * (r_des - r)


def _prescribed_acceleration(r, rd, references, w, gains):
    n = r.size
    a = ideal_acceleration(r, rd, references[:n], references[n:2 * n], references[2 * n:],
                           gains[0], gains[1])
    return a, w * 0.0


def prescribed_law(config: IdealPlatformConfig) -> PrescribedLaw:
    """The ideal platform's acceleration for the PrescribedBase (no state of its own)."""
    config.validate()
    return PrescribedLaw(_prescribed_acceleration, np.array([config.kp, config.kd], dtype=float), 0)


class _IdealShell(AccelerationPlatformShell):
    """Chooses the base force that makes the plant's base follow the admittance.

    With h = C v - tau_plant the plant's bias term and the forces it applies by
    itself (gravity, joint damping), the base force

        f_r = h_r + M_rr a + M_rq qdd,
        qdd = M_qq^-1 (tau_q - h_q - M_qr a),
        a   = rdd_des + kd (rd_des - rd) + kp (r_des - r),

    gives the plant's own forward dynamics rdd = a exactly, whatever force tau_q
    acts on the plant's upper-body coordinates (joint torques plus any coupling
    mechanism). This realizes the paper's assumption rd = rd_des
    (Sect. 3.1) with a tracking error whose poles stay apart from the rest.
    External forces on the plant (a push at the TCP) enter h when they are
    wired to ``external_forces`` too, as the real platform's high-gain loops
    reject them.

    .. pydrake_system::

        name: IdealPlatform
        input_ports:
        - state
        - tau_q
        - external_forces (optional)
        - r_des
        - rd_des
        - rdd_des
        output_ports:
        - f_r

    Numeric parameters: kp, kd. The plant context is a cache entry
    (AccelerationPlatformShell).

    Args:
        robot_plants: the system's own copy of the robot (RobotPlants).
        config: IdealPlatformConfig.

    Examples
    --------
    >>> from wbimp_drake import IdealPlatform, RobotConfig, RobotPlants
    >>> from wbimp_drake.platforms.ideal import IdealPlatformConfig
    >>> platform = IdealPlatform(RobotPlants(RobotConfig()), IdealPlatformConfig())
    >>> platform.get_output_port(0).get_name(), platform.num_input_ports()
    ('f_r', 6)
    """

    def _build(self, T, robot_plants, config):
        self._build_shell(T, robot_plants)
        config.validate()
        self._config = config
        self._gains_index = self.DeclareNumericParameter(BasicVector_[T]([config.kp, config.kd]))
        self._r_des = self.DeclareVectorInputPort("r_des", self._nr)
        self._rd_des = self.DeclareVectorInputPort("rd_des", self._nr)
        self._rdd_des = self.DeclareVectorInputPort("rdd_des", self._nr)

    def get_r_des_input_port(self) -> InputPort:
        return self._r_des

    def get_rd_des_input_port(self) -> InputPort:
        return self._rd_des

    def get_rdd_des_input_port(self) -> InputPort:
        return self._rdd_des

    def _commanded_acceleration(self, context, r, rd):
        kp, kd = context.get_numeric_parameter(self._gains_index).CopyToVector()
        return ideal_acceleration(
            r,
            rd,
            self._r_des.Eval(context),
            self._rd_des.Eval(context),
            self._rdd_des.Eval(context),
            kp,
            kd,
        )


IdealPlatform_ = define_acceleration_platform("IdealPlatform_", _IdealShell)
IdealPlatform = IdealPlatform_[None]

KIND = acceleration_platform_kind(
    "ideal", IdealPlatform_, config_type=IdealPlatformConfig,
    traits=PlatformTraits(linearizable=True, feeds_back_r_des=True),
    summary="rd = rd_des made exact, linearizable",
    fast=prescribed_variant(prescribed_law),
)
