"""The numerics of the whole-body impedance law on small arrays (control/impedance_law.py).

Functions of numpy arrays and numbers only: no pydrake objects, no loops over Python
objects, no closures. Each is ``jitable`` (common/jit.py): run as written for float
arrays and for object arrays of AutoDiffXd, and compiled by numba on the float path
from the same source. The calls that depend on the scalar type are ``inverse``,
``float_values``, ``saturate`` and ``determinant``, each with a float implementation
for numba. ``torque_kernel`` and ``upper_body_torque`` are the compiled entry points
of WholeBodyImpedanceController, ``commands_kernel`` (both, and the plant's terms
over y) the fast simulation's.

The float implementations avoid ``np.linalg``: numba's LAPACK wrappers took most of
a fresh process's start (the cold start); common/small_linalg.py holds the loops that
replace them (Cholesky inverse, LU determinant, cyclic Jacobi eigen-decomposition).
"""

import numpy as np
from numba.extending import overload

from wbimp_drake.common.jit import FloatKernel, jitable
from wbimp_drake.common import small_linalg
from wbimp_drake.common.scalars import congruence, float_values, inverse, saturate, times_sparse
from wbimp_drake.control.damping import modal_damping_from_inverse, singularity_damping
from wbimp_drake.common.jit_cache import compiled_from

compiled_from(__file__)

# Smallest eigenvalue of J Mbar^-1 J^T (1/kg scale) kept near singular configurations.
TASK_INERTIA_REGULARIZATION = 1e-6


# --- the calls whose float implementation is a small_linalg loop --------------------


def spd_inverse(matrix):
    """The inverse of a symmetric positive definite matrix, for any scalar type."""
    return inverse(matrix)


@overload(spd_inverse)
def _spd_inverse_of_floats(matrix):
    return lambda matrix: small_linalg.spd_inverse(matrix)


def task_damping(inner_values, regularization):
    """``singularity_damping`` (control/damping.py) of J Mbar^-1 J^T's values."""
    return singularity_damping(inner_values, regularization)


@overload(task_damping)
def _task_damping_of_floats(inner_values, regularization):
    def implementation(inner_values, regularization):
        n = inner_values.shape[0]
        ok = small_linalg.cholesky_factor(inner_values - regularization * np.eye(n))[1]
        if ok:
            return 0.0
        smallest = small_linalg.jacobi_eigh(inner_values)[0].min()
        return max(0.0, regularization - smallest)

    return implementation


def modal_damping(inner, stiffness, damping_ratio):
    """``modal_damping_from_inverse`` (control/damping.py): D_x of double diagonalization."""
    return modal_damping_from_inverse(inner, stiffness, damping_ratio)


@overload(modal_damping)
def _modal_damping_of_floats(inner, stiffness, damping_ratio):
    # D_x = 2 xi K^1/2 S^-1/2 K^1/2 with S = K^1/2 Lambda^-1 K^1/2, as damping.py says.
    def implementation(inner, stiffness, damping_ratio):
        root = np.sqrt(stiffness)
        S = root.reshape((-1, 1)) * inner * root.reshape((1, -1))
        middle = small_linalg.inverse_square_root(S)
        return 2.0 * damping_ratio * (root.reshape((-1, 1)) * middle * root.reshape((1, -1)))

    return implementation


# --- the plant's terms over the independent coordinates y (plant coordinates = S y) ---


@jitable
def over_independent(J, M, S, coupled):
    """(J S, S^T M S): the TCP Jacobian and the mass matrix over y (M as it is without
    couplings, where S = I)."""
    if coupled:
        return times_sparse(J, S), congruence(M, S)
    return times_sparse(J, S), np.ascontiguousarray(M)


@jitable
def coupling_and_gravity_over_q(S, bias, bias_without_base, gravity_forces, nr):
    """(C_qr rd, g_q) from the plant's bias term C v at (q, v) and at (q, v with rd = 0)
    and its gravity forces tau_g: the upper-body rows of S^T (C v) - S^T (C v)_rd=0
    and of -S^T tau_g."""
    coriolis = (S.T @ bias)[nr:]
    coriolis_qq = (S.T @ bias_without_base)[nr:]
    return coriolis - coriolis_qq, -(S.T @ gravity_forces)[nr:]


# --- the TCP task ----------------------------------------------------------------------


@jitable
def task_jacobian(R_WT, J, axes, rotation):
    """d x~ / d yd for small errors: the translation rows of the task axes, then (with
    rotation) the TCP's angular velocity in its own frame, where K_r acts."""
    rows = J[3:][axes]
    if rotation:
        return np.vstack((rows, R_WT.T @ J[:3]))
    return np.vstack((rows,))


@jitable
def rotation_error(quaternion, quaternion_des):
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
def task_error(p_WT, quaternion, pose_des, axes, rotation):
    """x~ of eq. (11): the translation error on the task axes, then eps (rotation)."""
    translation = (p_WT - pose_des[:3])[axes]
    if not rotation:
        return translation
    return np.concatenate((translation, rotation_error(quaternion, pose_des[3:])[1]))


@jitable
def spring(p_WT, quaternion, J_task, pose_des, stiffness, axes, rotation):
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
def inertia_bar(M, m_adm, nr):
    """Mbar of eq. (20): the admittance inertia for the base, M_qq for q."""
    Mbar = 0.0 * M
    Mbar[nr:, nr:] = M[nr:, nr:]
    for i in range(nr):
        Mbar[i, i] = m_adm[i]
    return Mbar


@jitable
def upper_inverse(M, nr):
    """M_qq^-1: one inverse per step, which every solve with Mbar reuses."""
    return spd_inverse(M[nr:, nr:])


@jitable
def solve_inertia_bar(m_adm, M_qq_inv, b):
    """Mbar^-1 b for the block-diagonal Mbar of eq. (20), b a vector."""
    nr = m_adm.shape[0]
    return np.concatenate((b[:nr] / m_adm, M_qq_inv @ b[nr:]))


@jitable
def solve_inertia_bar_columns(m_adm, M_qq_inv, B):
    """Mbar^-1 B for a matrix B."""
    nr = m_adm.shape[0]
    return np.concatenate((B[:nr] / m_adm.reshape((nr, 1)), M_qq_inv @ B[nr:]))


@jitable
def task_space(J_task, m_adm, M_qq_inv, regularization):
    """(values of J Mbar^-1 J^T + damping I, Lambda = its inverse in the scalar type).

    The damping is zero away from singularities, so that Lambda is exact there, and
    keeps it finite near them (regularization: TASK_INERTIA_REGULARIZATION).
    """
    inner = J_task @ solve_inertia_bar_columns(m_adm, M_qq_inv, np.ascontiguousarray(J_task.T))
    inner_values = float_values(inner)
    damping = task_damping(inner_values, regularization)
    identity = np.eye(J_task.shape[0])
    return inner_values + damping * identity, spd_inverse(inner + damping * identity)


@jitable
def damping_matrix(joint_damping, J_task, inner_values, stiffness, damping_ratio, nr,
                   double_diagonalization):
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
    return J_q.T @ D_x @ J_q + D


# --- the null space --------------------------------------------------------------------


def determinant(matrix):
    """Determinant of a symmetric positive definite matrix, for any scalar type."""
    if matrix.dtype != object:
        return np.linalg.det(matrix)
    a = np.array(matrix, dtype=object)
    result = 1.0
    for k in range(a.shape[0]):
        result = result * a[k, k]
        a[k + 1 :, k + 1 :] = a[k + 1 :, k + 1 :] - np.outer(a[k + 1 :, k], a[k, k + 1 :]) / a[k, k]
    return result


@overload(determinant)
def _determinant_of_floats(matrix):
    return lambda matrix: small_linalg.determinant_lu(matrix)


@jitable
def manipulability(J, arm):
    """m = sqrt(det(J_a J_a^T)) of the TCP Jacobian's arm columns."""
    J_arm = J[:, arm]
    return determinant(J_arm @ J_arm.T) ** 0.5


@jitable
def manipulability_shortfall(J, arm, threshold):
    """m_0 - m: positive where the singularity avoidance acts."""
    return threshold - manipulability(J, arm)


@jitable
def torso_torque(y, yd, torso, stiffness, damping, posture):
    """The torso joint impedance over y: -K (y - y_0) - D yd on the torso joints."""
    tau0 = np.zeros(y.size) * y[0]
    # A loop, not fancy indexing: the same arithmetic, and numba compiles it far faster.
    for k in range(torso.size):
        j = torso[k]
        tau0[j] = -stiffness[k] * (y[j] - posture[j]) - damping[k] * yd[j]
    return tau0


@jitable
def add_manipulability_torque(tau0, arm, gain, shortfall, gradient):
    """tau0 plus -dV/dq on the arm for V = 1/2 k (m_0 - m)^2 (shortfall = m_0 - m > 0)."""
    tau0[arm] = tau0[arm] + gain * shortfall * gradient
    return tau0


@jitable
def project_nullspace(tau0, J_task, task_inertia, m_adm, M_qq_inv):
    """N^T tau0 = tau0 - J^T Lambda J Mbar^-1 tau0: torques that do not move the TCP."""
    return tau0 - J_task.T @ (task_inertia @ (J_task @ solve_inertia_bar(m_adm, M_qq_inv, tau0)))


# --- the torques -----------------------------------------------------------------------


@jitable
def compensation_torque(M, rdd, coriolis_coupling, weight, nr):
    """M_qr rdd + C_qr rd of eq. (17), scaled by ``weight`` (1 on, 0 off)."""
    return weight * (np.ascontiguousarray(M[nr:, :nr]) @ rdd + coriolis_coupling)


@jitable
def upper_body_torque(tau, M, rdd, coriolis_coupling, weight, gravity, nr, torque_limits, limited):
    """(tau_q of eq. (16), tau_comp): the spring, damping and null-space torques on q,
    plus the compensation and g_q, clipped to the torque limits when there are any."""
    compensation = compensation_torque(M, rdd, coriolis_coupling, weight, nr)
    tau_q = tau[nr:] + compensation + gravity
    if limited:
        return saturate(tau_q, torque_limits), compensation
    return tau_q, compensation


@jitable
def torque_kernel(p_WT, R_WT, quaternion, J, M, y, yd, pose_des, stiffness, stiffness_values,
                  joint_damping, m_adm, axes, flags, damping_ratio, nullspace, shortfall,
                  gradient, gains, indices):
    """(tau over y, V_imp): tau_imp + tau_damp + the projected null-space torque, for
    the pose, Jacobian (over y) and mass matrix at the state.

    ``flags``: (rotation, uses_mbar, double_diagonalization, has_nullspace_tasks);
    ``nullspace``: (torso stiffness, torso damping, posture); ``gains``:
    (manipulability gain, regularization); ``indices``: (nr, torso, arm).
    """
    rotation, uses_mbar, double_diagonalization, has_nullspace_tasks = flags
    nr, torso, arm = indices
    J_task = task_jacobian(R_WT, J, axes, rotation)
    tau, energy = spring(p_WT, quaternion, J_task, pose_des, stiffness, axes, rotation)
    if uses_mbar:
        M_qq_inv = upper_inverse(M, nr)
        inner_values, task_inertia = task_space(J_task, m_adm, M_qq_inv, gains[1])
    else:  # placeholders, not read: constant damping and no null-space tasks
        M_qq_inv = np.zeros((M.shape[0] - nr, M.shape[0] - nr))
        inner_values = task_inertia = np.zeros((J_task.shape[0], J_task.shape[0]))
    D = damping_matrix(joint_damping, J_task, inner_values, stiffness_values, damping_ratio, nr,
                       double_diagonalization)
    tau[nr:] = tau[nr:] - D @ yd[nr:]
    if has_nullspace_tasks:
        tau0 = torso_torque(y, yd, torso, nullspace[0], nullspace[1], nullspace[2])
        if shortfall > 0:
            tau0 = add_manipulability_torque(tau0, arm, gains[0], shortfall, gradient)
        tau = tau + project_nullspace(tau0, J_task, task_inertia, m_adm, M_qq_inv)
    return tau, energy


@jitable
def commands_kernel(plant_terms, x, rdd_des, pose_des, gradient, gradient_known, gains,
                    coordinates, torque_settings):
    """((tau_virt, tau_q, tau_comp), m_0 - m): one control step of the law, from the
    plant's terms at the state x, in one compiled call.

    ``plant_terms``: (p_WT, R_WT, quaternion, J, M, C v, C v at rd = 0, tau_g) over the
    plant's coordinates. ``gradient``: dm/dq_arm, read where the singularity
    avoidance acts (m_0 - m > 0) and ``gradient_known``; where it acts and the
    gradient is not known, the commands are empty: call again with it.
    ``gains``: (K, its float values, joint damping, m_adm, compensation weight);
    ``coordinates``: (S, coupled, plant columns of y, plant positions, m_0, torque
    limits, limited); ``torque_settings``: torque_kernel's (axes, flags, damping
    ratio, null-space gains, manipulability gains, indices).
    """
    p_WT, R_WT, quaternion, J_plant, M_plant, bias, bias_without_base, gravity_forces = plant_terms
    stiffness, stiffness_values, joint_damping, m_adm, weight = gains
    S, coupled, independent, npos, threshold, torque_limits, limited = coordinates
    axes, flags, damping_ratio, nullspace, manipulability_gains, indices = torque_settings
    nr, arm = indices[0], indices[2]
    J, M = over_independent(J_plant, M_plant, S, coupled)
    shortfall = 0.0
    if manipulability_gains[0] > 0:
        shortfall = manipulability_shortfall(J, arm, threshold)
    if not shortfall > 0:
        shortfall, gradient = 0.0, np.zeros(arm.size)
    elif not gradient_known:
        return np.empty(0), shortfall
    y, yd = x[:npos][independent], x[npos:][independent]
    tau, _ = torque_kernel(p_WT, R_WT, quaternion, J, M, y, yd, pose_des, stiffness,
                           stiffness_values, joint_damping, m_adm, axes, flags, damping_ratio,
                           nullspace, shortfall, gradient, manipulability_gains, indices)
    coupling, gravity = coupling_and_gravity_over_q(S, bias, bias_without_base, gravity_forces, nr)
    tau_q, compensation = upper_body_torque(tau, M, rdd_des, coupling, weight, gravity, nr,
                                            torque_limits, limited)
    return np.concatenate((tau[:nr], tau_q, compensation)), shortfall


TORQUE_KERNEL = FloatKernel(torque_kernel)
UPPER_BODY_TORQUE = FloatKernel(upper_body_torque)
COMMANDS_KERNEL = FloatKernel(commands_kernel)
