"""The numerics of the whole-body impedance law on small arrays (control/impedance_law.py).

Functions of numpy arrays, numbers and NamedTuples only: no pydrake objects, no
loops over Python objects, no closures. Each is ``jitable`` (common/jit.py): run as
written for float arrays and for object arrays of AutoDiffXd (Linearize), and
compiled by numba on the float path from the same source; the few calls whose
implementation depends on the scalar type are common/scalars.py's. ``step_terms``
(what WholeBodyImpedanceController caches) and ``commands_kernel`` (that, and the
torques of eq. (16), for FastImpedanceController) are the compiled entry points.
"""

from typing import NamedTuple

import numpy as np

from wbimp_drake.common.jit import FloatKernel, jitable
from wbimp_drake.common.scalars import (
    cast_like,
    congruence,
    float_values,
    saturate,
    spd_inverse,
    times_sparse,
    zeros,
)
from wbimp_drake.common.jit_cache import compiled_from
from wbimp_drake.control.damping import PAPER, damping_over_y, modal_damping, singularity_damping
from wbimp_drake.control.hierarchy import hierarchy_torque
from wbimp_drake.control.manipulability import manipulability_shortfall
from wbimp_drake.control.nullspace import NullspaceState, tasks_torque
from wbimp_drake.control.self_collision import jacobians_over_independent

compiled_from(__file__)

# The law's ImpedanceLawSetup (control/impedance_config.py, a NamedTuple) in annotations.
LawSetup = tuple

# Smallest eigenvalue of J Mbar^-1 J^T (1/kg scale) kept near singular configurations.
TASK_INERTIA_REGULARIZATION = 1e-6

# No collision points (a robot without collision capsules).
NO_POINTS = np.zeros((0, 3))
NO_JACOBIANS = np.zeros((0, 0))


class PlantTerms(NamedTuple):
    """The plant's terms at the state, over its own coordinates."""

    p_WT: np.ndarray  # TCP position (3,)
    R_WT: np.ndarray  # TCP orientation (3, 3)
    quaternion: np.ndarray  # of R_WT, (w, x, y, z)
    J: np.ndarray  # TCP spatial-velocity Jacobian: rows 0-2 angular, 3-5 translational
    M: np.ndarray  # mass matrix
    bias: np.ndarray  # C v at (q, v)
    bias_without_base: np.ndarray  # C v at (q, v with rd = 0)
    gravity_forces: np.ndarray  # tau_g
    points: np.ndarray = NO_POINTS  # collision capsules' end points (control/self_collision.py)
    point_jacobians: np.ndarray = NO_JACOBIANS  # their translational Jacobians, 3 rows each


class RobotAtState(NamedTuple):
    """What the torque law reads from the plant at one state, over y."""

    p_WT: np.ndarray
    R_WT: np.ndarray
    quaternion: np.ndarray
    J: np.ndarray  # TCP spatial-velocity Jacobian over yd
    M: np.ndarray  # mass matrix in y coordinates, S^T M S
    points: np.ndarray = NO_POINTS  # as PlantTerms'
    point_jacobians: np.ndarray = NO_JACOBIANS  # over yd


class Gains(NamedTuple):
    """The tunable gains of one step (the controller's numeric parameters)."""

    stiffness: np.ndarray  # diag K
    stiffness_values: np.ndarray  # its float values
    joint_damping: np.ndarray
    m_adm: np.ndarray  # admittance inertia, for Mbar (ones where the law does not read it)


class CompensationScales(NamedTuple):
    """Factors of the compensation's terms (ImpedanceConfig.compensation_scales)."""

    inertia: float  # of M_qr rdd
    coriolis: float  # of C_qr rd
    gravity: float  # of g_q


class StepTerms(NamedTuple):
    """Everything of one control step that does not depend on rdd_des."""

    tau: np.ndarray  # tau_imp + tau_damp + projected null-space torque, over y
    energy: float  # V_imp
    M: np.ndarray  # mass matrix over y
    coriolis_coupling: np.ndarray  # C_qr rd
    gravity: np.ndarray  # g_q


# --- the plant's terms over the independent coordinates y (plant coordinates = S y) ---


@jitable
def over_independent(J: np.ndarray, M: np.ndarray, S: np.ndarray, coupled: bool
                     ) -> tuple[np.ndarray, np.ndarray]:
    """(J S, S^T M S): the TCP Jacobian and the mass matrix over y (M as it is without
    couplings, where S = I)."""
    if coupled:
        return times_sparse(J, S), congruence(M, S)
    return times_sparse(J, S), np.ascontiguousarray(M)


@jitable
def coupling_and_gravity_over_q(S: np.ndarray, bias: np.ndarray, bias_without_base: np.ndarray,
                                gravity_forces: np.ndarray, nr: int
                                ) -> tuple[np.ndarray, np.ndarray]:
    """(C_qr rd, g_q) from the plant's bias term C v at (q, v) and at (q, v with rd = 0)
    and its gravity forces tau_g: the upper-body rows of S^T (C v) - S^T (C v)_rd=0
    and of -S^T tau_g."""
    S_T = cast_like(S, bias).T
    return (S_T @ bias)[nr:] - (S_T @ bias_without_base)[nr:], -(S_T @ gravity_forces)[nr:]


# --- the TCP task ----------------------------------------------------------------------


@jitable
def task_jacobian(R_WT: np.ndarray, J: np.ndarray, axes: np.ndarray, rotation: bool) -> np.ndarray:
    """d x~ / d yd for small errors: the translation rows of the task axes, then (with
    rotation) the TCP's angular velocity in its own frame, where K_r acts."""
    rows = J[3:][axes]
    if rotation:
        return np.vstack((rows, R_WT.T @ J[:3]))
    return np.vstack((rows,))


@jitable
def rotation_error(quaternion: np.ndarray, quaternion_des: np.ndarray) -> tuple[float, np.ndarray]:
    """(eta, eps) of the quaternion of R_des^T R_WT, as conj(q_des) q_WT.

    In scalar arithmetic: for four-element products far cheaper than numpy calls.
    The sign is chosen with eta >= 0 (the same rotation; V and tau do not depend on it).
    """
    w_d, x_d, y_d, z_d = quaternion_des[0], quaternion_des[1], quaternion_des[2], quaternion_des[3]
    norm = (w_d * w_d + x_d * x_d + y_d * y_d + z_d * z_d) ** 0.5
    w_d, x_d, y_d, z_d = w_d / norm, x_d / norm, y_d / norm, z_d / norm
    w, x, y, z = quaternion[0], quaternion[1], quaternion[2], quaternion[3]
    eta = w_d * w + x_d * x + y_d * y + z_d * z
    # eps = w_d v - w v_d - v_d x v
    eps = np.array([
        w_d * x - w * x_d - (y_d * z - z_d * y),
        w_d * y - w * y_d - (z_d * x - x_d * z),
        w_d * z - w * z_d - (x_d * y - y_d * x),
    ])
    if eta < 0:
        return -eta, -eps
    return eta, eps


@jitable
def task_error(p_WT: np.ndarray, quaternion: np.ndarray, pose_des: np.ndarray, axes: np.ndarray,
               rotation: bool) -> np.ndarray:
    """x~ of eq. (11): the translation error on the task axes, then eps (rotation)."""
    translation = (p_WT - pose_des[:3])[axes]
    if not rotation:
        return translation
    return np.concatenate((translation, rotation_error(quaternion, pose_des[3:])[1]))


@jitable
def spring(p_WT: np.ndarray, quaternion: np.ndarray, J_task: np.ndarray, pose_des: np.ndarray,
           stiffness: np.ndarray, axes: np.ndarray, rotation: bool) -> tuple[np.ndarray, float]:
    """(tau_imp over y, V_imp): eqs. (12)-(13), tau_imp = -(dV_imp/dy)^T.

    V_imp = 1/2 x~_t^T K_t x~_t + 2 eps^T K_r eps: the translation spring, plus the
    rotation error as the vector part eps of the quaternion of R_des^T R, whose
    stiffness is K_r for small angles.
    """
    n_t = len(axes)
    error = (p_WT - pose_des[:3])[axes]
    force = stiffness[:n_t] * error
    energy = 0.5 * error @ force
    if rotation:
        eta, eps = rotation_error(quaternion, pose_des[3:])
        k_eps = stiffness[n_t:] * eps
        a, b, c = k_eps[0], k_eps[1], k_eps[2]
        e_x, e_y, e_z = eps[0], eps[1], eps[2]
        # dV/dt = m_T . w_T for V = 2 eps^T K_r eps, with w_T the TCP's angular
        # velocity in its own frame (the task Jacobian's rotation rows):
        # m_T = 2 (eta K_r eps - eps x K_r eps).
        m_T = np.array([
            2.0 * (eta * a - (e_y * c - e_z * b)),
            2.0 * (eta * b - (e_z * a - e_x * c)),
            2.0 * (eta * c - (e_x * b - e_y * a)),
        ])
        force = np.concatenate((force, m_T))
        energy = energy + 2.0 * (e_x * a + e_y * b + e_z * c)
    return -J_task.T @ force, energy


# --- Mbar of eq. (20) and the task space ----------------------------------------------


@jitable
def inertia_bar(M: np.ndarray, m_adm: np.ndarray, nr: int) -> np.ndarray:
    """Mbar of eq. (20): the admittance inertia for the base, M_qq for q."""
    Mbar = 0.0 * M
    Mbar[nr:, nr:] = M[nr:, nr:]
    for i in range(nr):
        Mbar[i, i] = m_adm[i]
    return Mbar


@jitable
def upper_inverse(M: np.ndarray, nr: int) -> np.ndarray:
    """M_qq^-1: one inverse per step, which every solve with Mbar reuses."""
    return spd_inverse(M[nr:, nr:])


@jitable
def solve_inertia_bar(m_adm: np.ndarray, M_qq_inv: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Mbar^-1 b for the block-diagonal Mbar of eq. (20), b a vector."""
    nr = m_adm.shape[0]
    return np.concatenate((b[:nr] / m_adm, M_qq_inv @ b[nr:]))


@jitable
def solve_inertia_bar_columns(m_adm: np.ndarray, M_qq_inv: np.ndarray, B: np.ndarray) -> np.ndarray:
    """Mbar^-1 B for a matrix B."""
    nr = m_adm.shape[0]
    return np.concatenate((B[:nr] / m_adm.reshape((nr, 1)), M_qq_inv @ B[nr:]))


@jitable
def task_space(J_task: np.ndarray, m_adm: np.ndarray, M_qq_inv: np.ndarray, regularization: float
               ) -> tuple[np.ndarray, np.ndarray]:
    """(values of J Mbar^-1 J^T + damping I, Lambda = its inverse in the scalar type).

    The damping (control/damping.py) is zero away from singularities, so that Lambda
    is exact there, and keeps it finite near them.
    """
    inner = J_task @ solve_inertia_bar_columns(m_adm, M_qq_inv, np.ascontiguousarray(J_task.T))
    inner_values = float_values(inner)
    damping = singularity_damping(inner_values, regularization)
    identity = np.eye(J_task.shape[0])
    return inner_values + damping * identity, spd_inverse(inner + damping * identity)


@jitable
def damping_matrix(joint_damping: np.ndarray, J_task: np.ndarray, inner_values: np.ndarray | None,
                   stiffness: np.ndarray, damping_ratio: float, nr: int,
                   double_diagonalization: bool) -> np.ndarray:
    """D_qq over q, eq. (14): diag(joint_damping), plus with double diagonalization
    J_q^T D_x J_q, D_x giving every TCP mode of (Lambda, K) the damping ratio.

    ``inner_values`` and ``stiffness`` are float values: the derivatives of D_x
    multiply qd, which is zero at rest.
    """
    D = np.diag(joint_damping)
    if not double_diagonalization:
        return D
    D_x = modal_damping(inner_values, stiffness, damping_ratio)
    J_q = np.ascontiguousarray(J_task[:, nr:])
    return J_q.T @ cast_like(D_x, J_q) @ J_q + D


# --- the null space (its tasks: control/nullspace.py) ----------------------------------


@jitable
def project_nullspace(tau0: np.ndarray, J_task: np.ndarray, task_inertia: np.ndarray,
                      m_adm: np.ndarray, M_qq_inv: np.ndarray) -> np.ndarray:
    """N^T tau0 = tau0 - J^T Lambda J Mbar^-1 tau0: torques that do not move the TCP."""
    return tau0 - J_task.T @ (task_inertia @ (J_task @ solve_inertia_bar(m_adm, M_qq_inv, tau0)))


# --- the torques -----------------------------------------------------------------------


@jitable
def compensation_torque(M: np.ndarray, rdd: np.ndarray, coriolis_coupling: np.ndarray,
                        weight: float, scales: CompensationScales, nr: int) -> np.ndarray:
    """s_M M_qr rdd + s_C C_qr rd of eq. (17), ``scales`` a CompensationScales, all
    times ``weight`` (1 on, 0 off)."""
    inertial = np.ascontiguousarray(M[nr:, :nr]) @ rdd
    return weight * (scales.inertia * inertial + scales.coriolis * coriolis_coupling)


@jitable
def upper_body_torque(terms: StepTerms, rdd: np.ndarray, weight: float, setup: LawSetup
                      ) -> tuple[np.ndarray, np.ndarray]:
    """(tau_q of eq. (16), tau_comp) from a step's StepTerms: the spring, damping and
    null-space torques on q, plus the compensation and s_g g_q, clipped to the
    torque limits when there are any."""
    nr, scales = setup.nr, setup.compensation_scales
    compensation = compensation_torque(terms.M, rdd, terms.coriolis_coupling, weight, scales, nr)
    tau_q = terms.tau[nr:] + compensation + scales.gravity * terms.gravity
    if setup.limited:
        return saturate(tau_q, setup.torque_limits), compensation
    return tau_q, compensation


@jitable
def torque_kernel(robot: RobotAtState, y: np.ndarray, yd: np.ndarray, pose_des: np.ndarray,
                  gains: Gains, setup: LawSetup, shortfall: float, gradient: np.ndarray
                  ) -> tuple[np.ndarray, float]:
    """(tau over y, V_imp): tau_imp + tau_damp + the projected null-space torque, for
    the RobotAtState ``robot``, the Gains and the ImpedanceLawSetup ``setup``.
    ``shortfall`` and ``gradient``: m_0 - m and dm/dq_arm where the singularity
    avoidance acts (shortfall > 0), else 0 and zeros."""
    nr, m_adm = setup.nr, gains.m_adm
    J_task = task_jacobian(robot.R_WT, robot.J, setup.axes, setup.rotation)
    tau, energy = spring(robot.p_WT, robot.quaternion, J_task, pose_des, gains.stiffness,
                         setup.axes, setup.rotation)
    if setup.uses_mbar:
        M_qq_inv = upper_inverse(robot.M, nr)
        inner_values, task_inertia = task_space(J_task, m_adm, M_qq_inv, setup.regularization)
    else:  # placeholders, not read: constant damping and no null-space tasks
        M_qq_inv = zeros((robot.M.shape[0] - nr, robot.M.shape[0] - nr), robot.M)
        inner_values = np.zeros((J_task.shape[0], J_task.shape[0]))
        task_inertia = zeros((J_task.shape[0], J_task.shape[0]), J_task)
    if setup.damping_design == PAPER:
        D = damping_matrix(gains.joint_damping, J_task, inner_values, gains.stiffness_values,
                           setup.damping_ratio, nr, setup.double_diagonalization)
        tau[nr:] = tau[nr:] - cast_like(D, yd) @ yd[nr:]
    else:  # D_x over the whole body (control/damping.py): its base rows reach tau_virt
        D_x = modal_damping(inner_values, gains.stiffness_values, setup.damping_ratio)
        D = damping_over_y(D_x, J_task, gains.joint_damping, nr, setup.damping_design)
        tau = tau - cast_like(D, yd) @ yd
    if setup.has_nullspace_tasks:
        state = NullspaceState(y, yd, shortfall, gradient, robot.points, robot.point_jacobians,
                               m_adm, M_qq_inv)
        if setup.strict_hierarchy:
            tau = tau + hierarchy_torque(setup.nullspace_tasks, state, J_task, task_inertia)
        else:
            tau0 = tasks_torque(setup.nullspace_tasks, state)
            tau = tau + project_nullspace(tau0, J_task, task_inertia, m_adm, M_qq_inv)
    return tau, energy


@jitable
def step_terms(gradient: np.ndarray, plant_terms: PlantTerms, x: np.ndarray, pose_des: np.ndarray,
               gains: Gains, setup: LawSetup) -> tuple[StepTerms, float]:
    """(StepTerms, m_0 - m): one control step's terms from the PlantTerms at the plant
    state x, under the gradient protocol of impedance_law.evaluate_step.

    ``gradient``: dm/dq_arm, read only where the singularity avoidance acts
    (m_0 - m > 0); empty for "not known", and then, where it acts, the terms are
    empty: call again with it.
    """
    J, M = over_independent(plant_terms.J, plant_terms.M, setup.S, setup.has_couplings)
    avoidance, nr = setup.avoidance, setup.nr
    shortfall = 0.0
    if avoidance.gain > 0:
        shortfall = manipulability_shortfall(J, avoidance.arm, avoidance.threshold)
    if not shortfall > 0:
        shortfall, gradient = 0.0, zeros(avoidance.arm.size, gradient)
    elif gradient.size == 0:
        empty = zeros(0, x)
        return StepTerms(empty, 0.0 * x[0], zeros((0, 0), x), empty, empty), shortfall
    npos = setup.num_positions
    y, yd = x[:npos][setup.independent], x[npos:][setup.independent]
    robot = RobotAtState(plant_terms.p_WT, plant_terms.R_WT, plant_terms.quaternion, J, M,
                         plant_terms.points, jacobians_over_independent(plant_terms.point_jacobians, setup.S))
    tau, energy = torque_kernel(robot, y, yd, pose_des, gains, setup, shortfall, gradient)
    coupling, gravity = coupling_and_gravity_over_q(
        setup.S, plant_terms.bias, plant_terms.bias_without_base, plant_terms.gravity_forces, nr)
    return StepTerms(tau, energy, M, coupling, gravity), shortfall


@jitable
def commands_kernel(gradient: np.ndarray, plant_terms: PlantTerms, x: np.ndarray,
                    pose_des: np.ndarray, gains: Gains, setup: LawSetup, rdd_des: np.ndarray,
                    weight: float) -> tuple[np.ndarray, float]:
    """((tau_virt, tau_q, tau_comp) as one vector, m_0 - m): ``step_terms`` and then
    the torques of eq. (16) at rdd_des, in one compiled call; empty as step_terms'
    terms are."""
    terms, shortfall = step_terms(gradient, plant_terms, x, pose_des, gains, setup)
    if terms.tau.size == 0:
        return zeros(0, x), shortfall
    tau_q, compensation = upper_body_torque(terms, rdd_des, weight, setup)
    return np.concatenate((terms.tau[: setup.nr], tau_q, compensation)), shortfall


STEP_TERMS = FloatKernel(step_terms)
UPPER_BODY_TORQUE = FloatKernel(upper_body_torque)
COMMANDS_KERNEL = FloatKernel(commands_kernel)
