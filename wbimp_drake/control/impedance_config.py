"""Configuration of the whole-body impedance: gains, damping design, null-space tasks."""

import dataclasses

import numpy as np

from wbimp_drake.common.errors import ConfigError
from wbimp_drake.common.validation import (
    require_finite_vector,
    require_nonnegative_vector,
    require_positive,
    require_positive_vector,
)
from wbimp_drake.robot.model_error import ModelErrorConfig

AXES = "xyz"
DAMPING_MODES = ("constant", "double_diagonalization")


@dataclasses.dataclass
class NullspaceConfig:
    """Secondary tasks in the null space of the TCP task (Sect. 4.2.2 (iii), Sect. 5).

    Their torques are projected with the dynamically consistent projector
    N^T = I - J^T Lambda J Mbar^-1, so they do not disturb the TCP. Empty lists and
    a zero gain leave case (ii): damping only in the null space.

    Attributes:
        torso_joints: joints held near the nominal posture by a joint impedance.
        torso_stiffness: one per torso joint (Nm/rad).
        torso_damping: one per torso joint (Nms/rad).
        manipulability_joints: the arm joints whose manipulability
            m = sqrt(det(J_a J_a^T)) keeps the arm away from singularities.
        manipulability_threshold: below this m the avoidance acts, with the
            potential 1/2 k (m_0 - m)^2; above it the arm is free (so the nominal
            posture stays a rest state).
        manipulability_gain: k of that potential; 0 turns it off.
    """

    torso_joints: list[str] = dataclasses.field(default_factory=list)
    torso_stiffness: list[float] = dataclasses.field(default_factory=list)
    torso_damping: list[float] = dataclasses.field(default_factory=list)
    manipulability_joints: list[str] = dataclasses.field(default_factory=list)
    manipulability_threshold: float = 0.0
    manipulability_gain: float = 0.0

    def validate(self):
        n = len(self.torso_joints)
        if n:
            require_positive_vector(self.torso_stiffness, "nullspace.torso_stiffness", size=n)
        else:
            require_finite_vector(self.torso_stiffness, "nullspace.torso_stiffness", size=0)
        require_nonnegative_vector(self.torso_damping, "nullspace.torso_damping", size=n)
        if self.manipulability_gain < 0 or not np.isfinite(self.manipulability_gain):
            raise ConfigError(
                f"nullspace.manipulability_gain must be >= 0, got {self.manipulability_gain}"
            )
        if self.manipulability_gain > 0 and not self.manipulability_joints:
            raise ConfigError("nullspace.manipulability_joints must name the arm joints")
        if self.manipulability_threshold < 0 or not np.isfinite(self.manipulability_threshold):
            raise ConfigError(
                "nullspace.manipulability_threshold must be >= 0, "
                f"got {self.manipulability_threshold}"
            )

    def is_active(self):
        return bool(self.torso_joints) or self.manipulability_gain > 0


@dataclasses.dataclass
class ImpedanceConfig:
    """Gains of the whole-body impedance (Table 1 for the 3-DOF robot, Table 3 for Justin).

    Attributes:
        translation_axes: world axes of the TCP position task, a subset of "xyz" in
            order ("x" for the linear robot).
        rotation: adds the rotation-error potential (a 6-D task with "xyz").
        stiffness: diagonal of K: one entry per translation axis (N/m), then three
            for rotation about the TCP frame's axes (Nm/rad) when ``rotation`` is on.
        damping: "constant": D_qq = diag(joint_damping), eq. (14). "double_diagonalization":
            D_qq = J_q^T D_x J_q + diag(joint_damping), with D_x giving the TCP the
            damping ratio ``damping_ratio`` for the task inertia of Mbar (eq. (20)),
            recomputed every step (Albu-Schaeffer et al. 2003; Table 3).
        damping_ratio: xi of the double diagonalization.
        joint_damping: one per upper-body coordinate (kg/s or Nms/rad): all of D_qq
            when constant, the null-space share otherwise.
        compensation: applies tau_comp = M_qr rdd + C_qr rd of eq. (17). Gravity g_q
            is compensated either way: a torque-controlled arm never runs without it,
            so "without compensation" in the paper's experiments means without the
            inertia and Coriolis/centrifugal coupling terms only.
        nullspace: secondary tasks.
        model_error: how the controller's model differs from the plant
            (robot/model_error.py); zero by default.

    Examples
    --------
    >>> from wbimp_drake import ImpedanceConfig
    >>> config = ImpedanceConfig(stiffness=[50.0])
    >>> config.validate(num_upper=2)
    >>> config.translation_axes, config.compensation
    ('x', True)
    """

    translation_axes: str = "x"
    rotation: bool = False
    stiffness: list[float] = dataclasses.field(default_factory=lambda: [1.0])
    damping: str = "constant"
    damping_ratio: float = 0.7
    joint_damping: list[float] = dataclasses.field(default_factory=lambda: [1.0, 1.0])
    compensation: bool = True
    nullspace: NullspaceConfig = dataclasses.field(default_factory=NullspaceConfig)
    model_error: ModelErrorConfig = dataclasses.field(default_factory=ModelErrorConfig)

    def task_dimension(self):
        return len(self.translation_axes) + (3 if self.rotation else 0)

    def validate(self, num_upper=None):
        axes = self.translation_axes
        if any(a not in AXES for a in axes) or len(set(axes)) != len(axes) or list(
            axes
        ) != sorted(axes):
            raise ConfigError(
                f"impedance.translation_axes must be distinct letters of 'xyz' in "
                f"order, got {axes!r}"
            )
        if self.task_dimension() == 0:
            raise ConfigError("impedance: the task is empty (no translation axes, no rotation)")
        require_positive_vector(
            self.stiffness, "impedance.stiffness", size=self.task_dimension()
        )
        if self.damping not in DAMPING_MODES:
            raise ConfigError(
                f"impedance.damping must be one of {', '.join(DAMPING_MODES)}, got {self.damping!r}"
            )
        require_positive(self.damping_ratio, "impedance.damping_ratio")
        require_positive_vector(self.joint_damping, "impedance.joint_damping", size=num_upper)
        self.nullspace.validate()
        self.model_error.validate()


@dataclasses.dataclass(frozen=True)
class ImpedanceLawSetup:
    """What the configuration and the robot model fix for the control law: indices in
    y = (r, q), flags and constant gains (the tunable gains are the controller's
    numeric parameters). Built by ``from_config``, which checks the joint names."""

    nr: int  # base coordinates
    S: np.ndarray  # coupling matrix: plant coordinates = S y
    has_couplings: bool
    num_positions: int  # of the plant
    independent: np.ndarray  # plant coordinates of y
    axes: np.ndarray  # world axes of the translation task
    rotation: bool
    double_diagonalization: bool
    damping_ratio: float
    torso: np.ndarray  # positions in y of the torso joints
    torso_stiffness: np.ndarray
    torso_damping: np.ndarray
    posture: np.ndarray  # nominal y
    arm: np.ndarray  # positions in y of the manipulability joints
    arm_columns: np.ndarray  # their plant position columns
    manipulability_gain: float
    manipulability_threshold: float
    has_nullspace_tasks: bool
    uses_mbar: bool  # whether the law reads M_adm (through Mbar of eq. (20))
    torque_limits: np.ndarray
    limited: bool

    @classmethod
    def from_config(cls, model, config):
        """From a RobotModel and a validated ImpedanceConfig."""
        nullspace = config.nullspace
        torso = _upper_indices(model, nullspace.torso_joints, "nullspace.torso_joints")
        arm = _upper_indices(
            model, nullspace.manipulability_joints, "nullspace.manipulability_joints"
        )
        has_nullspace_tasks = nullspace.is_active()
        return cls(
            nr=model.num_base,
            S=model.coupling_matrix,
            has_couplings=model.has_couplings(),
            num_positions=model.num_positions,
            independent=model.independent,
            axes=np.array([AXES.index(a) for a in config.translation_axes], dtype=int),
            rotation=config.rotation,
            double_diagonalization=config.damping != "constant",
            damping_ratio=config.damping_ratio,
            torso=torso,
            torso_stiffness=np.asarray(nullspace.torso_stiffness, dtype=float),
            torso_damping=np.asarray(nullspace.torso_damping, dtype=float),
            posture=model.posture[model.independent],
            arm=arm,
            arm_columns=model.independent[arm],
            manipulability_gain=nullspace.manipulability_gain,
            manipulability_threshold=nullspace.manipulability_threshold,
            has_nullspace_tasks=has_nullspace_tasks,
            uses_mbar=config.damping != "constant" or has_nullspace_tasks,
            torque_limits=model.torque_limits,
            limited=bool(np.isfinite(model.torque_limits).any()),
        )


def _upper_indices(model, names, field):
    """Positions in y of the named upper-body joints."""
    indices = []
    for name in names:
        if name not in model.joint_names[model.num_base :]:
            raise ConfigError(f"{field}: {name!r} is not a controlled upper-body joint")
        indices.append(model.joint_names.index(name))
    return np.array(indices, dtype=int)
