"""Configuration of the whole-body impedance: gains, damping design, null-space tasks."""

import dataclasses
from typing import NamedTuple

import numpy as np

from wbimp_drake.common.errors import ConfigError
from wbimp_drake.common.validation import (
    require_finite_vector,
    require_nonnegative_vector,
    require_positive,
    require_positive_vector,
)
from wbimp_drake.control.damping import DAMPING_DESIGNS
from wbimp_drake.control.impedance_numerics import TASK_INERTIA_REGULARIZATION, CompensationScales
from wbimp_drake.control.nullspace import SingularityAvoidance, TorsoTask
from wbimp_drake.control.self_collision import (
    NO_COLLISION,
    SelfCollisionAvoidance,
    SelfCollisionConfig,
)
from wbimp_drake.robot.config import RobotModel
from wbimp_drake.robot.model_error import ModelErrorConfig

AXES = "xyz"
DAMPING_MODES = ("constant", "double_diagonalization")
HIERARCHIES = ("single", "strict")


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
        self_collision: capsules on the bodies and the pairs kept apart
            (control/self_collision.py); off by default.
        hierarchy: "single": the tasks' torques summed and projected once into
            the TCP task's null space (the paper's description); "strict": each
            task projected into the null spaces of the TCP and of the tasks before
            it, in the order self-collision, torso, singularity
            (control/hierarchy.py).
    """

    torso_joints: list[str] = dataclasses.field(default_factory=list)
    torso_stiffness: list[float] = dataclasses.field(default_factory=list)
    torso_damping: list[float] = dataclasses.field(default_factory=list)
    manipulability_joints: list[str] = dataclasses.field(default_factory=list)
    manipulability_threshold: float = 0.0
    manipulability_gain: float = 0.0
    self_collision: SelfCollisionConfig = dataclasses.field(default_factory=SelfCollisionConfig)
    hierarchy: str = "single"

    def validate(self) -> None:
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
        self.self_collision.validate()
        if self.hierarchy not in HIERARCHIES:
            raise ConfigError(f"nullspace.hierarchy must be one of {', '.join(HIERARCHIES)}, "
                              f"got {self.hierarchy!r}")

    def is_active(self) -> bool:
        return (bool(self.torso_joints) or self.manipulability_gain > 0
                or self.self_collision.gain > 0)


@dataclasses.dataclass
class CompensationScalesConfig:
    """Scales of the terms of the compensation, each 1 by default.

    tau_comp = s_M M_qr rdd + s_C C_qr rd is applied with ``compensation`` on, and
    s_g g_q always: a scale other than 1 models a controller that over- or
    under-compensates that term (0 drops it, -1 flips its sign). Any finite number.

    Attributes:
        inertia: s_M, of the inertial coupling M_qr rdd.
        coriolis: s_C, of the Coriolis/centrifugal coupling C_qr rd.
        gravity: s_g, of the gravity torque g_q.
    """

    inertia: float = 1.0
    coriolis: float = 1.0
    gravity: float = 1.0

    def validate(self) -> None:
        for name in ("inertia", "coriolis", "gravity"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float)) \
                    or not np.isfinite(value):
                raise ConfigError(f"impedance.compensation_scales.{name} must be a finite "
                                  f"number, got {value!r}")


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
        damping_design: where D_x acts (control/damping.py, docs/architecture.md
            section 7): "paper" through the upper body's joints only (eq. (22)), the
            base damped by D_adm alone; "whole_body" as J^T D_x J over (r, q), its
            base rows added to tau_virt, so the TCP modes approach xi; "block" only
            its diagonal blocks J_r^T D_x J_r and J_q^T D_x J_q. Beyond the paper;
            needs double_diagonalization.
        joint_damping: one per upper-body coordinate (kg/s or Nms/rad): all of D_qq
            when constant, the null-space share otherwise.
        compensation: applies tau_comp = M_qr rdd + C_qr rd of eq. (17). Gravity g_q
            is compensated either way: a torque-controlled arm never runs without it,
            so "without compensation" in the paper's experiments means without the
            inertia and Coriolis/centrifugal coupling terms only.
        compensation_scales: a factor on each term of the compensation (inertial,
            Coriolis, gravity), 1 each by default.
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
    damping_design: str = "paper"
    joint_damping: list[float] = dataclasses.field(default_factory=lambda: [1.0, 1.0])
    compensation: bool = True
    compensation_scales: CompensationScalesConfig = dataclasses.field(
        default_factory=CompensationScalesConfig)
    nullspace: NullspaceConfig = dataclasses.field(default_factory=NullspaceConfig)
    model_error: ModelErrorConfig = dataclasses.field(default_factory=ModelErrorConfig)

    def task_dimension(self) -> int:
        return len(self.translation_axes) + (3 if self.rotation else 0)

    def validate(self, num_upper: int | None = None) -> None:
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
        if self.damping_design not in DAMPING_DESIGNS:
            raise ConfigError(f"impedance.damping_design must be one of "
                              f"{', '.join(DAMPING_DESIGNS)}, got {self.damping_design!r}")
        if self.damping_design != "paper" and self.damping == "constant":
            raise ConfigError(f"impedance.damping_design {self.damping_design!r} needs "
                              "impedance.damping: double_diagonalization (it applies D_x)")
        require_positive_vector(self.joint_damping, "impedance.joint_damping", size=num_upper)
        self.compensation_scales.validate()
        self.nullspace.validate()
        self.model_error.validate()


# The null-space tasks built from NullspaceConfig (control/nullspace.py), besides the
# singularity avoidance, which the law also reads for its gradient; in this order
# they are the levels of the strict hierarchy (control/hierarchy.py) below the TCP.
NULLSPACE_TASKS = (SelfCollisionAvoidance, TorsoTask)


class ImpedanceLawSetup(NamedTuple):
    """What the configuration and the robot model fix for the control law: indices in
    y = (r, q), flags and constant gains (the tunable gains are the controller's
    numeric parameters). A NamedTuple, so the compiled float path takes it as it is.
    Built by ``from_config``, which checks the joint names."""

    nr: int  # base coordinates
    S: np.ndarray  # coupling matrix: plant coordinates = S y
    has_couplings: bool
    num_positions: int  # of the plant
    independent: np.ndarray  # plant coordinates of y
    axes: np.ndarray  # world axes of the translation task
    rotation: bool
    double_diagonalization: bool
    damping_ratio: float
    regularization: float  # TASK_INERTIA_REGULARIZATION
    nullspace_tasks: tuple  # NULLSPACE_TASKS' settings, then ``avoidance``
    avoidance: SingularityAvoidance
    has_nullspace_tasks: bool
    uses_mbar: bool  # whether the law reads M_adm (through Mbar of eq. (20))
    compensation_scales: CompensationScales
    torque_limits: np.ndarray
    limited: bool
    damping_design: int = 0  # index of DAMPING_DESIGNS (control/damping.py)
    collision: SelfCollisionAvoidance = NO_COLLISION  # whose points the plant evaluations add
    strict_hierarchy: bool = False  # control/hierarchy.py rather than one projection

    @classmethod
    def from_config(cls, model: RobotModel, config: ImpedanceConfig) -> "ImpedanceLawSetup":
        """From a RobotModel and a validated ImpedanceConfig."""
        nullspace = config.nullspace
        avoidance = SingularityAvoidance.from_config(model, nullspace)
        tasks = tuple(task.from_config(model, nullspace) for task in NULLSPACE_TASKS) + (avoidance,)
        has_nullspace_tasks = any(task.is_active() for task in tasks)
        scales = config.compensation_scales
        return cls(
            nr=model.num_base,
            S=np.ascontiguousarray(model.coupling_matrix, dtype=float),
            has_couplings=bool(model.has_couplings()),
            num_positions=model.num_positions,
            independent=model.independent,
            axes=np.array([AXES.index(a) for a in config.translation_axes], dtype=int),
            rotation=bool(config.rotation),
            double_diagonalization=config.damping != "constant",
            damping_ratio=float(config.damping_ratio),
            regularization=TASK_INERTIA_REGULARIZATION,
            nullspace_tasks=tasks,
            avoidance=avoidance,
            collision=SelfCollisionAvoidance.from_config(model, nullspace),
            strict_hierarchy=nullspace.hierarchy == "strict",
            has_nullspace_tasks=has_nullspace_tasks,
            uses_mbar=config.damping != "constant" or has_nullspace_tasks,
            compensation_scales=CompensationScales(
                float(scales.inertia), float(scales.coriolis), float(scales.gravity)),
            torque_limits=np.asarray(model.torque_limits, dtype=float),
            limited=bool(np.isfinite(model.torque_limits).any()),
            damping_design=DAMPING_DESIGNS.index(config.damping_design),
        )
