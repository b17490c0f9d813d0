"""The whole-body impedance law, eqs. (11)-(17) and (20), as pure functions.

Two kinds of function, kept apart:

- **Plant evaluations** (``evaluate_robot``, ``coupling_and_gravity``,
  ``manipulability_gradient``) read a MultibodyPlant at a state held in a plant
  context the caller owns: the TCP pose and Jacobian, M, the bias terms and gravity,
  once per control step.
- **Numerics** (everything else) are functions of numpy arrays and numbers only: no
  pydrake objects, no loops over Python objects, no closures, so that a float path
  can compile them. The scalar type is the arrays' own: float arrays, or object
  arrays of AutoDiffXd for Linearize; the only calls that depend on it are
  ``common.scalars.inverse`` and ``float_values`` and this module's ``determinant``.

Coordinates are the robot's independent ones, y = (r, q); ``ImpedanceLawSetup``
(control/impedance_config.py) holds the indices and gains fixed by the
configuration. Section numbers refer to the paper; the math map is in
docs/architecture.md.
"""

import dataclasses

import numpy as np

from pydrake.multibody.tree import JacobianWrtVariable

from wbimp_drake.common.scalars import float_values, inverse, saturate
from wbimp_drake.control.damping import modal_damping_from_inverse, singularity_damping

# Smallest eigenvalue of J Mbar^-1 J^T (1/kg scale) kept near singular configurations.
TASK_INERTIA_REGULARIZATION = 1e-6
# Step of the central differences of the manipulability (rad).
MANIPULABILITY_STEP = 1e-6


# --- plant evaluations ----------------------------------------------------------------


@dataclasses.dataclass
class RobotAtState:
    """What the control law reads from the plant at one state, over y."""

    p_WT: np.ndarray  # TCP position (3,)
    R_WT: np.ndarray  # TCP orientation (3, 3)
    quaternion: np.ndarray  # of R_WT, (w, x, y, z)
    J: np.ndarray  # TCP spatial-velocity Jacobian over yd: rows 0-2 angular, 3-5 translational
    M: np.ndarray  # mass matrix in y coordinates, S^T M S


def tcp_pose(plant, plant_context, tcp):
    """(p_WT, R_WT, quaternion w x y z) of the TCP frame."""
    X_WT = tcp.CalcPoseInWorld(plant_context)
    rotation = X_WT.rotation()
    q = rotation.ToQuaternion()
    return X_WT.translation(), rotation.matrix(), np.array([q.w(), q.x(), q.y(), q.z()])


def plant_tcp_jacobian(plant, plant_context, tcp):
    """The TCP's spatial-velocity Jacobian over all of the plant's velocities."""
    world = plant.world_frame()
    return plant.CalcJacobianSpatialVelocity(
        plant_context, JacobianWrtVariable.kV, tcp, np.zeros(3), world, world
    )


def evaluate_robot(plant, plant_context, tcp, setup):
    """The TCP pose, its Jacobian over y and the mass matrix over y (a RobotAtState)."""
    p_WT, R_WT, quaternion = tcp_pose(plant, plant_context, tcp)
    J = plant_tcp_jacobian(plant, plant_context, tcp) @ setup.S
    M = plant.CalcMassMatrix(plant_context)
    if setup.has_couplings:
        M = setup.S.T @ M @ setup.S
    return RobotAtState(p_WT=p_WT, R_WT=R_WT, quaternion=quaternion, J=J, M=M)


def coupling_and_gravity(plant, plant_context, context_without_base, setup):
    """(C_qr rd, g_q) over q.

    C_qr rd is the part of the upper body's Coriolis and centrifugal force that
    vanishes with rd = 0: the bias term at (q, v) less the bias term at the same q
    with the base velocities zeroed. The second one is read from its own plant
    context, ``context_without_base`` (the caller keeps it at (q, v with rd = 0)),
    so no context is changed and restored here; it costs one more position
    kinematics pass, and keeps the split exactly the plant's own Newton-Euler.
    """
    S_T, nr = setup.S.T, setup.nr
    coriolis = (S_T @ plant.CalcBiasTerm(plant_context))[nr:]
    coriolis_qq = (S_T @ plant.CalcBiasTerm(context_without_base))[nr:]
    gravity = -(S_T @ plant.CalcGravityGeneralizedForces(plant_context))[nr:]
    return coriolis - coriolis_qq, gravity


def state_without_base_velocity(x, num_positions, num_base):
    """The plant state x with the base velocities zeroed (for ``coupling_and_gravity``)."""
    x = np.array(x)
    x[num_positions : num_positions + num_base] = 0.0 * x[num_positions : num_positions + num_base]
    return x


def manipulability_gradient(plant, scratch_context, q, tcp, setup, step=MANIPULABILITY_STEP):
    """d m / d q_arm by central differences at the plant positions q.

    Works in ``scratch_context``, a plant context of its own (only its positions are
    set, the velocities do not matter), so the context of the step stays as it is.
    """
    gradient = []
    for i, column in zip(setup.arm, setup.arm_columns):
        values = []
        for sign in (1.0, -1.0):
            shifted = q.copy()
            shifted[column] = shifted[column] + sign * step
            plant.SetPositions(scratch_context, shifted)
            J = plant_tcp_jacobian(plant, scratch_context, tcp) @ setup.S
            values.append(manipulability(J, setup.arm))
        gradient.append((values[0] - values[1]) / (2 * step))
    return np.array(gradient)


# --- numerics: the TCP task -----------------------------------------------------------


def task_jacobian(R_WT, J, axes, rotation):
    """d x~ / d yd for small errors: the translation rows of the task axes, then (with
    rotation) the TCP's angular velocity in its own frame, where K_r acts."""
    rows = J[3:][axes]
    if rotation:
        return np.vstack((rows, R_WT.T @ J[:3]))
    return np.vstack((rows,))


def rotation_error(quaternion, quaternion_des):
    """(eta, eps) of the quaternion of R_des^T R_WT, as conj(q_des) q_WT.

    In scalar arithmetic: for four-element products far cheaper than numpy calls.
    The sign is chosen with eta >= 0 (the same rotation; V and tau do not depend on it).
    """
    w_d, x_d, y_d, z_d = quaternion_des
    norm = (w_d * w_d + x_d * x_d + y_d * y_d + z_d * z_d) ** 0.5
    w_d, x_d, y_d, z_d = w_d / norm, x_d / norm, y_d / norm, z_d / norm
    w, x, y, z = quaternion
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


def task_error(p_WT, quaternion, pose_des, axes, rotation):
    """x~ of eq. (11): the translation error on the task axes, then eps (rotation)."""
    translation = (p_WT - pose_des[:3])[axes]
    if not rotation:
        return translation
    return np.concatenate([translation, rotation_error(quaternion, pose_des[3:])[1]])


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
        a, b, c = stiffness[n_t:] * eps
        e_x, e_y, e_z = eps
        # dV/dt = m_T . w_T for V = 2 eps^T K_r eps, with w_T the TCP's angular
        # velocity in its own frame (the task Jacobian's rotation rows):
        # m_T = 2 (eta K_r eps - eps x K_r eps).
        m_T = [
            2.0 * (eta * a - (e_y * c - e_z * b)),
            2.0 * (eta * b - (e_z * a - e_x * c)),
            2.0 * (eta * c - (e_x * b - e_y * a)),
        ]
        force = np.concatenate([force, m_T])
        energy = energy + 2.0 * (e_x * a + e_y * b + e_z * c)
    return -J_task.T @ force, energy


# --- numerics: Mbar of eq. (20) and the task space ------------------------------------


def inertia_bar(M, m_adm, nr):
    """Mbar of eq. (20): the admittance inertia for the base, M_qq for q."""
    Mbar = 0.0 * M
    Mbar[nr:, nr:] = M[nr:, nr:]
    for i in range(nr):
        Mbar[i, i] = m_adm[i]
    return Mbar


def upper_inverse(M, nr):
    """M_qq^-1: one inverse per step, which every solve with Mbar reuses."""
    return inverse(M[nr:, nr:])


def solve_inertia_bar(m_adm, M_qq_inv, b):
    """Mbar^-1 b for the block-diagonal Mbar of eq. (20) (b: a vector or a matrix)."""
    nr = m_adm.shape[0]
    b_r = b[:nr] / (m_adm[:, None] if b.ndim == 2 else m_adm)
    return np.concatenate([b_r, M_qq_inv @ b[nr:]])


def task_space(J_task, m_adm, M_qq_inv, regularization=TASK_INERTIA_REGULARIZATION):
    """(values of J Mbar^-1 J^T + damping I, Lambda = its inverse in the scalar type).

    The damping is zero away from singularities, so that Lambda is exact there, and
    keeps it finite near them.
    """
    inner = J_task @ solve_inertia_bar(m_adm, M_qq_inv, J_task.T)
    inner_values = float_values(inner)
    damping = singularity_damping(inner_values, regularization)
    identity = np.eye(J_task.shape[0])
    return inner_values + damping * identity, inverse(inner + damping * identity)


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
    D_x = modal_damping_from_inverse(inner_values, stiffness, damping_ratio)
    J_q = J_task[:, nr:]
    return J_q.T @ D_x @ J_q + D


# --- numerics: the null space ---------------------------------------------------------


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


def manipulability(J, arm):
    """m = sqrt(det(J_a J_a^T)) of the TCP Jacobian's arm columns."""
    J_arm = J[:, arm]
    return determinant(J_arm @ J_arm.T) ** 0.5


def manipulability_shortfall(J, arm, threshold):
    """m_0 - m: positive where the singularity avoidance acts."""
    return threshold - manipulability(J, arm)


def torso_torque(y, yd, torso, stiffness, damping, posture):
    """The torso joint impedance over y: -K (y - y_0) - D yd on the torso joints."""
    tau0 = np.zeros(y.size) * y[0]
    if torso.size:
        tau0[torso] = -stiffness * (y[torso] - posture[torso]) - damping * yd[torso]
    return tau0


def add_manipulability_torque(tau0, arm, gain, shortfall, gradient):
    """tau0 plus -dV/dq on the arm for V = 1/2 k (m_0 - m)^2 (shortfall = m_0 - m > 0)."""
    tau0[arm] = tau0[arm] + gain * shortfall * gradient
    return tau0


def project_nullspace(tau0, J_task, task_inertia, m_adm, M_qq_inv):
    """N^T tau0 = tau0 - J^T Lambda J Mbar^-1 tau0: torques that do not move the TCP."""
    return tau0 - J_task.T @ (task_inertia @ (J_task @ solve_inertia_bar(m_adm, M_qq_inv, tau0)))


# --- numerics: the torques ------------------------------------------------------------


def compensation_torque(M, rdd, coriolis_coupling, weight, nr):
    """M_qr rdd + C_qr rd of eq. (17), scaled by ``weight`` (1 on, 0 off)."""
    return weight * (M[nr:, :nr] @ rdd + coriolis_coupling)


def upper_body_torque(tau, compensation, gravity, nr, torque_limits, limited):
    """tau_q of eq. (16): the spring, damping and null-space torques on q, plus the
    compensation and g_q, clipped to the torque limits when there are any."""
    tau_q = tau[nr:] + compensation + gravity
    if limited:
        return saturate(tau_q, torque_limits)
    return tau_q


def whole_body_torque(robot, y, yd, pose_des, stiffness, joint_damping, m_adm, setup,
                      shortfall=0.0, gradient=None):
    """(tau over y, V_imp): tau_imp + tau_damp + the projected null-space torque.

    Everything of one control step that does not depend on rdd_des. ``shortfall``
    and ``gradient``: m_0 - m and dm/dq_arm when the manipulability task acts
    (shortfall > 0), from ``manipulability_shortfall`` and ``manipulability_gradient``.
    """
    nr = setup.nr
    J_task = task_jacobian(robot.R_WT, robot.J, setup.axes, setup.rotation)
    tau, energy = spring(
        robot.p_WT, robot.quaternion, J_task, pose_des, stiffness, setup.axes, setup.rotation
    )
    inner_values = task_inertia = M_qq_inv = None
    if setup.uses_mbar:
        M_qq_inv = upper_inverse(robot.M, nr)
        inner_values, task_inertia = task_space(J_task, m_adm, M_qq_inv)
    D = damping_matrix(joint_damping, J_task, inner_values, float_values(stiffness),
                       setup.damping_ratio, nr, setup.double_diagonalization)
    tau[nr:] = tau[nr:] - D @ yd[nr:]
    if setup.has_nullspace_tasks:
        tau0 = torso_torque(y, yd, setup.torso, setup.torso_stiffness, setup.torso_damping,
                            setup.posture)
        if shortfall > 0:
            tau0 = add_manipulability_torque(tau0, setup.arm, setup.manipulability_gain,
                                             shortfall, gradient)
        tau = tau + project_nullspace(tau0, J_task, task_inertia, m_adm, M_qq_inv)
    return tau, energy
