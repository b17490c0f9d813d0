"""A TCP the upper body can move in every axis the impedance commands.

The Cartesian impedance pulls the TCP with upper-body torques tau = J_q^T F. A TCP
frame on the base or on a welded link (``tcp_frame: base_link``), or a commanded
axis no joint moves, has a zero row of J_q there: the controller then applies no
torque whatever the TCP error, a push finds the loop "stable" and a pole map
"0 % unstable", all about a task nobody controls. Such a TCP is refused.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Protocol

import numpy as np

from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import JacobianWrtVariable
from pydrake.systems.framework import Context

from wbimp_drake.common.errors import ConfigError
from wbimp_drake.robot.config import RobotModel
from wbimp_drake.robot.model import RobotPlants

AXES = "xyz"
# A row of J_q counts as empty below this norm (m/rad or rad/rad).
EMPTY_ROW = 1e-9


def upper_body_jacobian(plant: MultibodyPlant, model: RobotModel, posture: np.ndarray,
                        context: Context | None = None) -> np.ndarray:
    """J_q: the TCP's spatial velocity in the world (rotation rows first) per upper-body
    independent coordinate, at ``posture`` (plant positions)."""
    context = context or plant.CreateDefaultContext()
    plant.SetPositions(context, posture)
    frame = plant.GetFrameByName(model.tcp_frame)
    J = plant.CalcJacobianSpatialVelocity(
        context, JacobianWrtVariable.kV, frame, np.zeros(3), plant.world_frame(), plant.world_frame()
    ) @ model.coupling_matrix
    return J[:, model.num_base:]


def manipulability(plant: MultibodyPlant, model: RobotModel, posture: np.ndarray,
                   context: Context | None = None,
                   rows: Sequence[tuple[str, int]] | None = None) -> float:
    """The product of the singular values of J_q (or of its ``rows``): sqrt(det(J J^T))
    with as many joints as rows or more, sqrt(det(J^T J)) with fewer."""
    J_q = upper_body_jacobian(plant, model, posture, context)
    if rows is not None:
        J_q = J_q[[row for _, row in rows]]
    return float(np.prod(np.linalg.svd(J_q, compute_uv=False)))


def task_rows(translation_axes: str, rotation: bool) -> list[tuple[str, int]]:
    """(axis name, row of the spatial Jacobian) of each axis the impedance commands."""
    rows = [(axis, 3 + AXES.index(axis)) for axis in translation_axes]
    if rotation:
        rows += [(f"rot_{axis}", k) for k, axis in enumerate(AXES)]
    return rows


def immovable_axes(plant: MultibodyPlant, model: RobotModel, translation_axes: str,
                   rotation: bool) -> list[str]:
    """The commanded TCP axes (``x``, ``rot_z``, ...) that no upper-body joint moves at the posture."""
    J_q = upper_body_jacobian(plant, model, model.posture)
    rows = task_rows(translation_axes, rotation)
    return [name for name, row in rows if np.linalg.norm(J_q[row]) <= EMPTY_ROW]


class CommandedAxes(Protocol):
    """The axes the impedance commands (control's ImpedanceConfig, which sits above robot)."""

    translation_axes: str
    rotation: bool


def check_tcp_moves(robot_plants: RobotPlants, impedance: CommandedAxes) -> None:
    """Refuses a TCP whose Jacobian over the upper-body joints is empty in a commanded axis."""
    model = robot_plants.model
    axes = immovable_axes(
        robot_plants.float_plant, model, impedance.translation_axes, impedance.rotation)
    if axes:
        raise ConfigError(
            f"robot.tcp_frame: no upper-body joint moves {model.tcp_frame!r} along "
            f"{', '.join(axes)} (its Jacobian is empty there; impedance.translation_axes "
            f"{impedance.translation_axes!r}, rotation {impedance.rotation}): choose a frame on "
            "a link the arm moves (wbimp robot lists the candidates) or command fewer axes"
        )
