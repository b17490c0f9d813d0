"""Mechanically coupled passive joints, realized as a stiff spring-damper in the plant.

Justin's torso4_joint is one; so is every URDF ``<mimic>`` joint (robot/mimic_joints.py).
"""

from collections.abc import Mapping

import numpy as np

from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import Joint
from pydrake.systems.primitives import AffineSystem, MatrixGain

from wbimp_drake.common.errors import ConfigError
from wbimp_drake.common.validation import require_finite_vector
from wbimp_drake.robot.config import RobotConfig, RobotModel


def coupling_gradients(robot: RobotModel) -> np.ndarray:
    """dphi/dq of each coupling error phi = q_j - sum(ratio_i q_i) - offset, one row
    per coupling of RobotConfig.couplings, in its order, over the plant's coordinates."""
    gradients = np.zeros((len(robot.coupled), robot.num_velocities))
    for row, index in enumerate(robot.coupled):
        gradients[row, index] = 1.0
        gradients[row, robot.independent] = -robot.coupling_matrix[index]
    return gradients


def coupling_offsets(robot: RobotModel) -> np.ndarray:
    """The offset of each coupling of RobotConfig.couplings, in its order."""
    return np.array([c.offset for c in robot.config.couplings], dtype=float)


def coupling_error(robot: RobotModel, x: np.ndarray) -> np.ndarray:
    """phi for a plant state x (positions then velocities)."""
    q = np.asarray(x)[: robot.num_positions]
    return coupling_gradients(robot) @ q - coupling_offsets(robot)


def coupling_force_matrix(robot: RobotModel) -> np.ndarray:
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


def coupling_offset_force(robot: RobotModel) -> np.ndarray:
    """g0, the mechanism's force at x = 0 from the couplings' offsets: the force is
    G x + g0 (zero without offsets)."""
    stiffness = np.array([c.stiffness for c in robot.config.couplings], dtype=float)
    force = coupling_gradients(robot).T @ (stiffness * coupling_offsets(robot))
    return force[robot.num_base :]


def joint_couplings(robot: RobotModel) -> MatrixGain | AffineSystem:
    """The coupling mechanism as a System: a MatrixGain from the plant state to
    ``coupling_force_matrix``'s force, an AffineSystem adding
    ``coupling_offset_force`` where a coupling has an offset.

    Smooth and state-only, so the closed loop stays continuous and linearizable
    (Drake's coupler constraint needs a discrete SAP plant, which does not
    linearize); a Drake primitive, so the integrator evaluates it at every stage
    without a Python call.

    Args:
        robot: the RobotModel (sizes, the coupling matrix and the couplings).
    """
    G, g0 = coupling_force_matrix(robot), coupling_offset_force(robot)
    if not np.any(g0):
        return MatrixGain(G)
    return AffineSystem(
        A=np.zeros((0, 0)), B=np.zeros((0, G.shape[1])), f0=np.zeros(0),
        C=np.zeros((G.shape[0], 0)), D=G, y0=g0)


def active_torque_map(robot: RobotModel) -> np.ndarray:
    """E: upper-body torques on the controlled joints -> the plant's upper coordinates."""
    nr = robot.num_base
    E = np.zeros((robot.num_plant_upper, robot.num_upper))
    E[robot.independent[nr:] - nr, np.arange(robot.num_upper)] = 1.0
    return E


def coupling_matrix(config: RobotConfig, joints_by_name: Mapping[str, Joint], num_base: int,
                    nv: int) -> tuple[np.ndarray, np.ndarray, list[int]]:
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
        if not np.isfinite(coupling.offset):
            raise ConfigError(f"{field}.offset must be finite, got {coupling.offset}")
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


def coupled_rest_posture(plant: MultibodyPlant, config: RobotConfig, posture: np.ndarray,
                         independent: np.ndarray, S: np.ndarray,
                         dependent: list[int]) -> np.ndarray:
    """The posture with each coupled joint where its mechanism holds it under gravity.

    The mechanism's spring balances the passive joint's gravity load with the
    deflection phi = tau_g / k; a few fixed-point steps settle it.
    """
    if not dependent:
        return posture
    context = plant.CreateDefaultContext()
    rest = posture.copy()
    stiffness = np.array([c.stiffness for c in config.couplings])
    offsets = np.array([c.offset for c in config.couplings])
    for _ in range(5):
        rest[dependent] = S[dependent] @ rest[independent] + offsets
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
