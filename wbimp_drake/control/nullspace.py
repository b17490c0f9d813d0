"""The null-space tasks of the whole-body impedance (Sect. 4.2.2 (iii), Sect. 5).

A task is a NamedTuple of its settings (numba compiles it) and a ``jitable``
torque function registered for that type with :func:`nullspace_torque`; the torque
law (control/impedance_numerics.py) adds the torques of every task in
``ImpedanceLawSetup.nullspace_tasks`` and projects their sum with the dynamically
consistent projector N^T = I - J^T Lambda J Mbar^-1, so the tasks do not disturb
the TCP. A new task is one module (its NamedTuple with ``from_config``, its
torque) and one entry of ``impedance_config.NULLSPACE_TASKS``.
"""

from __future__ import annotations

import inspect
from collections.abc import Callable
from typing import NamedTuple, Protocol

import numpy as np
from numba import literal_unroll
from numba.extending import overload

from wbimp_drake.common.errors import ConfigError
from wbimp_drake.common.jit import jitable
from wbimp_drake.common.jit_cache import compiled_from
from wbimp_drake.robot.config import RobotModel

compiled_from(__file__)

# The torque function of each task type: add(task, state, tau0) -> tau0.
_TORQUES: dict[type, Callable] = {}


# No collision points, and no Mbar: what a state without them holds.
_NO_POINTS = np.zeros((0, 3))
_NO_JACOBIANS = np.zeros((0, 0))
_NO_VECTOR = np.zeros(0)


class NullspaceSettings(Protocol):
    """What the tasks here read of impedance_config.NullspaceConfig, which imports this module."""

    torso_joints: list[str]
    torso_stiffness: list[float]
    torso_damping: list[float]
    manipulability_joints: list[str]
    manipulability_threshold: float
    manipulability_gain: float


class NullspaceState(NamedTuple):
    """What a task's torque reads at the step: the state over y, the singularity
    avoidance's m_0 - m (> 0 where it acts) with its gradient dm/dq_arm, the
    collision capsules' end points (world) with their translational Jacobians over
    y (rows 3k..3k+2 for point k; control/self_collision.py), and Mbar^-1's blocks
    (1 / M_adm and M_qq^-1 through m_adm and M_qq_inv)."""

    y: np.ndarray
    yd: np.ndarray
    shortfall: float
    gradient: np.ndarray
    points: np.ndarray = _NO_POINTS
    point_jacobians: np.ndarray = _NO_JACOBIANS
    m_adm: np.ndarray = _NO_VECTOR
    M_qq_inv: np.ndarray = _NO_JACOBIANS


def upper_indices(model: RobotModel, names: list[str], field: str) -> np.ndarray:
    """Positions in y of the named upper-body joints; ``field`` names them in errors."""
    indices = []
    for name in names:
        if name not in model.joint_names[model.num_base :]:
            raise ConfigError(f"{field}: {name!r} is not a controlled upper-body joint")
        indices.append(model.joint_names.index(name))
    return np.array(indices, dtype=int)


def nullspace_torque(task_type: type) -> Callable:
    """Registers the decorated ``add(task, state, tau0) -> tau0`` as the torque of the
    tasks of ``task_type`` (the argument names must be these three)."""

    def register(add: Callable) -> Callable:
        names = tuple(inspect.signature(add).parameters)
        if names != ("task", "state", "tau0"):  # numba's overload (not strict) passes them so
            raise TypeError(f"{add.__qualname__}: the arguments must be (task, state, tau0), not {names}")
        _TORQUES[task_type] = jitable(add)
        return add

    return register


def add_task_torque(task: NamedTuple, state: NullspaceState, tau0: np.ndarray) -> np.ndarray:
    """tau0 plus the torque of ``task`` (its registered function)."""
    return _TORQUES[type(task)](task, state, tau0)


# Not strict: numba's strict check compares the parameters' annotations too, and each
# task's torque is annotated with its own task type.
@overload(add_task_torque, strict=False)
def _add_task_torque_compiled(task, state, tau0):
    return _TORQUES[task.instance_class]


class TorsoTask(NamedTuple):
    """A joint impedance holding the torso joints near the nominal posture."""

    joints: np.ndarray  # positions in y
    stiffness: np.ndarray  # Nm/rad, one per joint
    damping: np.ndarray  # Nms/rad, one per joint
    posture: np.ndarray  # nominal y

    @classmethod
    def from_config(cls, model: RobotModel, nullspace: NullspaceSettings) -> "TorsoTask":
        """From a RobotModel and a validated NullspaceConfig."""
        return cls(joints=upper_indices(model, nullspace.torso_joints, "nullspace.torso_joints"),
                   stiffness=np.asarray(nullspace.torso_stiffness, dtype=float),
                   damping=np.asarray(nullspace.torso_damping, dtype=float),
                   posture=np.ascontiguousarray(model.posture[model.independent], dtype=float))

    def is_active(self) -> bool:
        return self.joints.size > 0


@nullspace_torque(TorsoTask)
def add_torso_torque(task: TorsoTask, state: NullspaceState, tau0: np.ndarray) -> np.ndarray:
    """-K (y - y_0) - D yd on the torso joints."""
    y, yd = state.y, state.yd
    # A loop, not fancy indexing: the same arithmetic, and numba compiles it far faster.
    for k in range(task.joints.size):
        j = task.joints[k]
        spring = -task.stiffness[k] * (y[j] - task.posture[j]) - task.damping[k] * yd[j]
        tau0[j] = tau0[j] + spring
    return tau0


class SingularityAvoidance(NamedTuple):
    """The potential 1/2 k (m_0 - m)^2 on the arm's manipulability m below m_0."""

    arm: np.ndarray  # positions in y of the manipulability joints
    arm_columns: np.ndarray  # their plant position columns
    gain: float  # k; 0 turns the task off
    threshold: float  # m_0

    @classmethod
    def from_config(cls, model: RobotModel, nullspace: NullspaceSettings
                    ) -> "SingularityAvoidance":
        """From a RobotModel and a validated NullspaceConfig."""
        arm = upper_indices(model, nullspace.manipulability_joints,
                            "nullspace.manipulability_joints")
        return cls(arm=arm, arm_columns=model.independent[arm],
                   gain=float(nullspace.manipulability_gain),
                   threshold=float(nullspace.manipulability_threshold))

    def is_active(self) -> bool:
        return self.gain > 0


@nullspace_torque(SingularityAvoidance)
def add_avoidance_torque(task: SingularityAvoidance, state: NullspaceState, tau0: np.ndarray
                         ) -> np.ndarray:
    """-dV/dq on the arm for V = 1/2 k (m_0 - m)^2, where m < m_0."""
    if state.shortfall > 0:
        tau0[task.arm] = tau0[task.arm] + task.gain * state.shortfall * state.gradient
    return tau0


@jitable
def tasks_torque(tasks: tuple, state: NullspaceState) -> np.ndarray:
    """tau0: the sum of the torques of ``tasks``, over y (in y's scalar type)."""
    tau0 = np.zeros(state.y.size) * state.y[0]
    for task in literal_unroll(tasks):
        tau0 = add_task_torque(task, state, tau0)
    return tau0
