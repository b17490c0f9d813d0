"""A strict hierarchy of the null-space tasks (Sect. 4.2.2 (iii); Dietrich et al. 2015).

Level 1 is the TCP impedance; below it the tasks of ``ImpedanceLawSetup.nullspace_tasks``
in their order (self-collision avoidance, torso impedance, singularity avoidance:
docs/architecture.md, section 2, says why). Each level's torque is projected into
the null space of every level above it with the augmented, dynamically consistent
projector with respect to Mbar of eq. (20),

    P_i = I - J_aug,i^T (J_aug,i Mbar^-1 J_aug,i^T)^-1 J_aug,i Mbar^-1,
    J_aug,i = [J_1; ...; J_{i-1}],   tau = sum_i P_i tau_i,

so that J_j Mbar^-1 P_i tau_i = 0 for j < i: a lower task accelerates no higher
task's coordinates. P is built row by row: with P the projector of the rows so
far, a row g enters as P <- P - a P g^T (g Mbar^-1 P g^T)^-1 g Mbar^-1 P, which is
the augmented projector's update (P^T Mbar^-1 P = Mbar^-1 P), and its activation
a in [0, 1] ("continuous null space projections") makes the projector, hence the
torque, continuous when a row enters or leaves: a pair of the collision avoidance
enters with a(d) = min(1, (d_0 - d) / d_0).

A task's rows are registered for its type with :func:`nullspace_rows`; a task
without rows projects nothing below it.
"""

from collections.abc import Callable

import numpy as np
from numba import literal_unroll
from numba.extending import overload

from wbimp_drake.common.jit import jitable
from wbimp_drake.common.jit_cache import compiled_from
from wbimp_drake.common.scalars import float_values
from wbimp_drake.control.nullspace import (
    NullspaceState,
    SingularityAvoidance,
    TorsoTask,
    add_task_torque,
)
from wbimp_drake.control.self_collision import (
    SelfCollisionAvoidance,
    distance_gradient,
    pair_geometry,
)

compiled_from(__file__)

# The rows function of each task type: rows(task, state) -> (rows (k, n), activations (k)).
_ROWS: dict[type, Callable] = {}

# Smallest g Mbar^-1 P g^T of a row that enters (below it the row is within the
# span of the rows above it and has nothing left to project).
ROW_REGULARIZATION = 1e-9


def nullspace_rows(task_type: type) -> Callable:
    """Registers the decorated ``rows(task, state) -> (rows, activations)`` as the
    Jacobian rows that the tasks of ``task_type`` hold in the hierarchy."""

    def register(rows: Callable) -> Callable:
        _ROWS[task_type] = jitable(rows)
        return rows

    return register


@jitable
def _no_rows(task, state):
    return np.zeros((0, state.y.size)) * state.y[0], np.zeros(0)


def task_rows(task: tuple, state: NullspaceState) -> tuple[np.ndarray, np.ndarray]:
    """(rows over y, activations in [0, 1]) of ``task`` in the hierarchy."""
    return _ROWS.get(type(task), _no_rows)(task, state)


# Not strict: numba's strict check compares the parameters' annotations too, and each
# task's rows are annotated with its own task type.
@overload(task_rows, strict=False)
def _task_rows_compiled(task, state):
    return _ROWS.get(task.instance_class, _no_rows)


@nullspace_rows(TorsoTask)
def torso_rows(task: TorsoTask, state: NullspaceState) -> tuple[np.ndarray, np.ndarray]:
    """The torso joints' coordinates: unit rows, always active."""
    rows = np.zeros((task.joints.size, state.y.size)) * state.y[0]
    for k in range(task.joints.size):
        rows[k, task.joints[k]] = rows[k, task.joints[k]] + 1.0
    return rows, np.ones(task.joints.size)


@nullspace_rows(SingularityAvoidance)
def manipulability_rows(task: SingularityAvoidance, state: NullspaceState
                        ) -> tuple[np.ndarray, np.ndarray]:
    """dm/dy on the arm, active with the avoidance (ramped over m_0 / 10 below m_0)."""
    rows = np.zeros((1, state.y.size)) * state.y[0]
    # The activation in the shortfall's scalar type on both branches (complex steps).
    ramp = 10.0 * state.shortfall / task.threshold
    if task.gain > 0 and state.shortfall > 0:
        for k in range(task.arm.size):
            rows[0, task.arm[k]] = rows[0, task.arm[k]] + state.gradient[k]
        return rows, np.array([ramp if ramp < 1.0 else 0.0 * ramp + 1.0])
    return rows, np.array([0.0 * ramp])


@nullspace_rows(SelfCollisionAvoidance)
def collision_rows(task: SelfCollisionAvoidance, state: NullspaceState
                   ) -> tuple[np.ndarray, np.ndarray]:
    """g = dd/dy of each pair, active by a(d) = min(1, (d_0 - d) / d_0) below d_0."""
    rows = np.zeros((task.first.size, state.y.size)) * state.y[0]
    activations = np.zeros(task.first.size)
    if task.gain <= 0.0:
        return rows, activations
    for pair in range(task.first.size):
        d, s, t, between = pair_geometry(task, state.points, pair)
        length = (between[0] * between[0] + between[1] * between[1] + between[2] * between[2]) ** 0.5
        if d < task.activation and length > 0.0:
            rows[pair] = distance_gradient(task, state.point_jacobians, pair, s, t, between / length)
            activations[pair] = min(1.0, float_values(np.array([(task.activation - d)
                                                                / task.activation]))[0])
    return rows, activations


@jitable
def _solve_mbar(m_adm: np.ndarray, M_qq_inv: np.ndarray, B: np.ndarray) -> np.ndarray:
    """Mbar^-1 B for a matrix B (Mbar = diag(M_adm, M_qq))."""
    nr = m_adm.shape[0]
    return np.concatenate((B[:nr] / m_adm.reshape((nr, 1)), M_qq_inv @ B[nr:]))


@jitable
def add_rows(P: np.ndarray, rows: np.ndarray, activations: np.ndarray, m_adm: np.ndarray,
             M_qq_inv: np.ndarray) -> np.ndarray:
    """The projector P after the rows enter it, each scaled by its activation."""
    for k in range(activations.size):
        if activations[k] > 0.0:
            g = rows[k]
            Pg = P @ g
            inverse_P = _solve_mbar(m_adm, M_qq_inv, P)  # Mbar^-1 P
            inner = g @ (inverse_P @ g)
            if float_values(np.array([inner]))[0] > ROW_REGULARIZATION:
                P = P - (activations[k] / inner) * np.outer(Pg, g @ inverse_P)
    return P


@jitable
def tcp_projector(J_task: np.ndarray, task_inertia: np.ndarray, m_adm: np.ndarray,
                  M_qq_inv: np.ndarray) -> np.ndarray:
    """N_1^T = I - J^T Lambda J Mbar^-1 of the TCP task (level 1)."""
    n = J_task.shape[1]
    inverse_J = _solve_mbar(m_adm, M_qq_inv, np.ascontiguousarray(J_task.T))  # Mbar^-1 J^T
    return np.eye(n) - J_task.T @ (task_inertia @ np.ascontiguousarray(inverse_J.T))


@jitable
def hierarchy_torque(tasks: tuple, state: NullspaceState, J_task: np.ndarray,
                     task_inertia: np.ndarray) -> np.ndarray:
    """sum_i P_i tau_i over the levels below the TCP, ``tasks`` in their order."""
    P = tcp_projector(J_task, task_inertia, state.m_adm, state.M_qq_inv) + 0.0 * state.y[0]
    tau = np.zeros(state.y.size) * state.y[0]
    for task in literal_unroll(tasks):
        tau = tau + P @ add_task_torque(task, state, np.zeros(state.y.size) * state.y[0])
        rows, activations = task_rows(task, state)
        P = add_rows(P, rows, activations, state.m_adm, state.M_qq_inv)
    return tau


def level_projectors(tasks: tuple, state: NullspaceState, J_task: np.ndarray,
                     task_inertia: np.ndarray) -> list[np.ndarray]:
    """P_i of each level below the TCP (for tests and reports), in ``tasks``' order."""
    P = tcp_projector(J_task, task_inertia, state.m_adm, state.M_qq_inv)
    projectors = []
    for task in tasks:
        projectors.append(P)
        rows, activations = task_rows(task, state)
        P = add_rows(P, rows, activations, state.m_adm, state.M_qq_inv)
    return projectors
