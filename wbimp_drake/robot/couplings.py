"""Mechanically coupled passive joints, realized as a stiff spring-damper in the plant."""

import numpy as np

from pydrake.systems.primitives import MatrixGain


def coupling_gradients(robot):
    """dphi/dq of each coupling error phi = q_j - sum(ratio_i q_i), one row each,
    over the plant's coordinates (RobotConfig.couplings)."""
    nv = robot.num_velocities
    dependent = [i for i in range(nv) if i not in set(robot.independent)]
    gradients = np.zeros((len(dependent), nv))
    for row, index in enumerate(dependent):
        gradients[row, index] = 1.0
        gradients[row, robot.independent] = -robot.coupling_matrix[index]
    return gradients


def coupling_error(robot, x):
    """phi for a plant state x (positions then velocities)."""
    return coupling_gradients(robot) @ np.asarray(x)[: robot.num_positions]


def coupling_force_matrix(robot):
    """G with G x = the mechanism's generalized force on the upper-body coordinates.

    For the coupling error phi, the force -(k phi + d phi') dphi/dq acts on the
    passive joint and its leaders, like a stiff linkage: linear in the state x.
    """
    gradients = coupling_gradients(robot)
    couplings = robot.config.couplings
    stiffness = np.array([c.stiffness for c in couplings], dtype=float)
    damping = np.array([c.damping for c in couplings], dtype=float)
    force = -np.hstack(
        [gradients.T @ (stiffness[:, None] * gradients), gradients.T @ (damping[:, None] * gradients)]
    )
    return force[robot.num_base :]


def joint_couplings(robot):
    """The coupling mechanism as a System: a MatrixGain from the plant state to
    ``coupling_force_matrix``'s force.

    Smooth and state-only, so the closed loop stays continuous and linearizable
    (Drake's coupler constraint needs a discrete SAP plant, which does not
    linearize); a Drake primitive, so the integrator evaluates it at every stage
    without a Python call.

    Args:
        robot: the RobotModel (sizes, the coupling matrix and the couplings).
    """
    return MatrixGain(coupling_force_matrix(robot))


def active_torque_map(robot):
    """E: upper-body torques on the controlled joints -> the plant's upper coordinates."""
    nr = robot.num_base
    E = np.zeros((robot.num_plant_upper, robot.num_upper))
    E[robot.independent[nr:] - nr, np.arange(robot.num_upper)] = 1.0
    return E
