"""Mechanically coupled passive joints, realized as a stiff spring-damper in the plant."""

import numpy as np

from pydrake.systems.primitives import MatrixGain

from wbimp_drake.common.errors import ConfigError
from wbimp_drake.common.validation import require_finite_vector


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


def coupling_matrix(config, joints_by_name, num_base, nv):
    """(independent coordinates, S, the coupled passive coordinates) of robot.couplings."""
    S_full = np.eye(nv)
    dependent = []
    for i, coupling in enumerate(config.couplings):
        field = f"robot.couplings[{i}]"
        index = _single_coordinate(joints_by_name, coupling.joint, f"{field}.joint")
        if index < num_base:
            raise ConfigError(f"{field}.joint: {coupling.joint!r} is a base joint")
        if len(coupling.ratios) != len(coupling.leaders) or not coupling.leaders:
            raise ConfigError(
                f"{field}: needs one ratio per leader, got {len(coupling.leaders)} leaders "
                f"and {len(coupling.ratios)} ratios"
            )
        require_finite_vector(coupling.ratios, f"{field}.ratios")
        if not all(np.isfinite(g) and g > 0 for g in (coupling.stiffness, coupling.damping)):
            raise ConfigError(
                f"{field}: stiffness and damping must be > 0, got "
                f"{coupling.stiffness} and {coupling.damping}"
            )
        row = np.zeros(nv)
        for leader, ratio in zip(coupling.leaders, coupling.ratios):
            row[_single_coordinate(joints_by_name, leader, f"{field}.leaders")] = ratio
        S_full[index] = row
        dependent.append(index)
    independent = np.array([i for i in range(nv) if i not in dependent], dtype=int)
    if dependent and np.any(S_full[np.ix_(dependent, dependent)]):
        raise ConfigError("robot.couplings: a passive joint may only follow independent joints")
    return independent, S_full[:, independent], dependent


def coupled_rest_posture(plant, config, posture, independent, S, dependent):
    """The posture with each coupled joint where its mechanism holds it under gravity.

    The mechanism's spring balances the passive joint's gravity load with the
    deflection phi = tau_g / k; a few fixed-point steps settle it.
    """
    if not dependent:
        return posture
    context = plant.CreateDefaultContext()
    rest = posture.copy()
    stiffness = np.array([c.stiffness for c in config.couplings])
    for _ in range(5):
        rest[dependent] = S[dependent] @ rest[independent]
        plant.SetPositions(context, rest)
        rest[dependent] += plant.CalcGravityGeneralizedForces(context)[dependent] / stiffness
    return rest


def _single_coordinate(joints_by_name, name, field):
    joint = joints_by_name.get(name)
    if joint is None:
        raise ConfigError(f"{field}: no joint {name!r} in the model")
    if joint.num_velocities() != 1:
        raise ConfigError(f"{field}: joint {name!r} must have one coordinate")
    return joint.velocity_start()
