"""The whole-body impedance law, eqs. (11)-(17) and (20), as pure functions.

Two kinds of function, kept apart:

- **Plant evaluations** (``evaluate_robot``, ``coupling_and_gravity``,
  ``manipulability_gradient``) read a MultibodyPlant at a state held in a plant
  context the caller owns: the TCP pose and Jacobian, M, the bias terms and gravity,
  once per control step.
- **Numerics** (control/impedance_numerics.py, re-exported here) are functions of
  numpy arrays and numbers only, for float arrays and object arrays of AutoDiffXd
  (Linearize) alike; numba compiles them for the float path from the same source.

Coordinates are the robot's independent ones, y = (r, q); ``ImpedanceLawSetup``
(control/impedance_config.py) holds the indices and gains fixed by the
configuration. Section numbers refer to the paper; the math map is in
docs/architecture.md.
"""

import dataclasses

import numpy as np

from pydrake.multibody.tree import JacobianWrtVariable

from wbimp_drake.common.scalars import float_values
from wbimp_drake.control.impedance_numerics import (  # noqa: F401 (the law's numerics, re-exported)
    TASK_INERTIA_REGULARIZATION,
    TORQUE_KERNEL,
    UPPER_BODY_TORQUE,
    add_manipulability_torque,
    compensation_torque,
    coupling_and_gravity_over_q,
    damping_matrix,
    determinant,
    inertia_bar,
    manipulability,
    manipulability_shortfall,
    over_independent,
    project_nullspace,
    rotation_error,
    solve_inertia_bar,
    solve_inertia_bar_columns,
    spring,
    task_error,
    task_jacobian,
    task_space,
    torque_kernel,
    torso_torque,
    upper_body_torque,
    upper_inverse,
)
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
    return X_WT.translation(), rotation.matrix(), rotation.ToQuaternion().wxyz()


def plant_tcp_jacobian(plant, plant_context, tcp):
    """The TCP's spatial-velocity Jacobian over all of the plant's velocities."""
    world = plant.world_frame()
    return plant.CalcJacobianSpatialVelocity(
        plant_context, JacobianWrtVariable.kV, tcp, np.zeros(3), world, world
    )


def evaluate_robot(plant, plant_context, tcp, setup):
    """The TCP pose, its Jacobian over y and the mass matrix over y (a RobotAtState)."""
    p_WT, R_WT, quaternion = tcp_pose(plant, plant_context, tcp)
    J, M = over_independent(plant_tcp_jacobian(plant, plant_context, tcp),
                            plant.CalcMassMatrix(plant_context), setup.S, setup.has_couplings)
    # Writable C-ordered arrays, whatever the plant returns: one signature for numba.
    return RobotAtState(p_WT=np.array(p_WT), R_WT=np.ascontiguousarray(R_WT),
                        quaternion=quaternion, J=np.ascontiguousarray(J), M=np.ascontiguousarray(M))


def coupling_and_gravity(plant, plant_context, context_without_base, setup):
    """(C_qr rd, g_q) over q.

    C_qr rd is the part of the upper body's Coriolis and centrifugal force that
    vanishes with rd = 0: the bias term at (q, v) less the bias term at the same q
    with the base velocities zeroed. The second one is read from its own plant
    context, ``context_without_base`` (the caller keeps it at (q, v with rd = 0)),
    so no context is changed and restored here; it costs one more position
    kinematics pass, and keeps the split exactly the plant's own Newton-Euler.
    """
    return coupling_and_gravity_over_q(
        setup.S, plant.CalcBiasTerm(plant_context), plant.CalcBiasTerm(context_without_base),
        plant.CalcGravityGeneralizedForces(plant_context), setup.nr)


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


# --- the step's torque -----------------------------------------------------------------


def whole_body_torque(robot, y, yd, pose_des, stiffness, joint_damping, m_adm, setup,
                      shortfall=0.0, gradient=None, compiled=False):
    """(tau over y, V_imp): tau_imp + tau_damp + the projected null-space torque.

    Everything of one control step that does not depend on rdd_des (``torque_kernel``).
    ``shortfall`` and ``gradient``: m_0 - m and dm/dq_arm when the manipulability
    task acts (shortfall > 0), from ``manipulability_shortfall`` and
    ``manipulability_gradient``. ``compiled``: numba's float path (float inputs only).
    """
    if not shortfall > 0:
        shortfall, gradient = 0.0, np.zeros(setup.arm.size)
    if m_adm is None:  # not read: constant damping and no null-space tasks
        m_adm = np.ones(setup.nr)
    axes, flags, damping_ratio, nullspace, gains, indices = torque_settings(setup)
    return TORQUE_KERNEL(compiled)(
        robot.p_WT, robot.R_WT, robot.quaternion, robot.J, robot.M, y, yd, pose_des,
        stiffness, float_values(stiffness), joint_damping, m_adm, axes, flags, damping_ratio,
        nullspace, shortfall, gradient, gains, indices,
    )


def torque_settings(setup):
    """torque_kernel's arguments that ``setup`` fixes: (axes, flags, damping ratio,
    null-space gains, manipulability gains, indices)."""
    return (
        setup.axes,
        (setup.rotation, setup.uses_mbar, setup.double_diagonalization, setup.has_nullspace_tasks),
        setup.damping_ratio, (setup.torso_stiffness, setup.torso_damping, setup.posture),
        (float(setup.manipulability_gain), TASK_INERTIA_REGULARIZATION),
        (setup.nr, setup.torso, setup.arm),
    )
