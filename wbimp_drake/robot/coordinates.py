"""The scenario's robot fields in the plant's own terms, and the posture's load check.

``resolve_robot_config`` turns what a user writes (a posture by joint name, a base
the toolkit mounts, limits the URDF already has) into what ``describe_robot``
checks: base joints in order, a posture in the plant's coordinate order (Drake's
tree order, which ``wbimp robot`` prints), torque limits per joint.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import JointIndex

from wbimp_drake.common.errors import ConfigError
from wbimp_drake.robot import mimic_joints, parsing, posture_check
from wbimp_drake.robot.config import DEFAULT_POSTURE, RobotConfig, RobotModel


def posture_written(config: RobotConfig) -> bool:
    """Whether robot.posture holds a posture of the scenario's rather than the default.

    The default is the 3-DOF robot's; on another model it is a posture nobody wrote.
    An empty posture is none either.
    """
    return bool(config.posture) and tuple(config.posture) != DEFAULT_POSTURE


def coordinate_names(plant: MultibodyPlant) -> list[str]:
    """One name per generalized position: the joint's, with Drake's suffix when it has several."""
    names = [""] * plant.num_positions()
    for index in plant.GetJointIndices():
        joint = plant.get_joint(JointIndex(index))
        for k in range(joint.num_positions()):
            suffix = f"_{joint.position_suffix(k)}" if joint.num_positions() > 1 else ""
            names[joint.position_start() + k] = joint.name() + suffix
    return names


def resolve_robot_config(plant: MultibodyPlant, config: RobotConfig) -> RobotConfig:
    """A copy of ``config`` with base_joints, posture and torque_limits resolved on ``plant``.

    - ``robot.base`` set: base_joints is its joint;
    - ``robot.posture_by_joint`` set: posture is built from it (0 where unnamed);
    - torque limits default to the URDF's ``<limit effort>`` of each moving joint,
      the scenario's values override;
    - each ``<mimic>`` joint that moves is a coupling after robot.couplings.
    """
    base_joints = list(config.base_joints)
    if config.base.kind:
        base_joints = [config.base.joint]
    posture = list(config.posture)
    written = posture_written(config)
    if config.posture_by_joint and written:
        raise ConfigError(
            f"robot.posture ({posture!r}) and robot.posture_by_joint are both set: give one"
        )
    if config.posture_by_joint:
        posture = _posture_from_mapping(plant, config)
    elif len(posture) != plant.num_positions():
        given = (f"robot.posture must have {plant.num_positions()} entries, got {len(posture)}: "
                 f"{posture!r}; or give") if written else (
            f"robot.posture is not given (the model has {plant.num_positions()} coordinates): give it,")
        raise ConfigError(
            f"{given} robot.posture_by_joint: {{joint: value}}, or lock joints with "
            f"robot.locked_joints (coordinates in order: {', '.join(coordinate_names(plant))})"
        )
    report = parsing.load_report(config)
    limits = {}
    if report is not None:
        moving = {
            plant.get_joint(JointIndex(i)).name()
            for i in plant.GetJointIndices()
            if plant.get_joint(JointIndex(i)).num_velocities() == 1
        }
        config = mimic_joints.couplings_with_mimics(
            plant, dataclasses.replace(config, posture=posture), report.mimics)
        coupled = {coupling.joint for coupling in config.couplings}
        limits = {
            name: effort for name, effort in report.effort_limits.items()
            if name in moving and name not in base_joints and name not in coupled
        }
    limits.update(config.torque_limits)
    return dataclasses.replace(
        config, base_joints=base_joints, posture=posture, torque_limits=limits
    )


def _posture_from_mapping(plant, config):
    names = coordinate_names(plant)
    locked = {
        plant.get_joint(JointIndex(i)).name()
        for i in plant.GetJointIndices()
        if plant.get_joint(JointIndex(i)).num_velocities() == 0
    }
    posture = np.zeros(plant.num_positions())
    for name, value in config.posture_by_joint.items():
        if name in names:
            posture[names.index(name)] = value
        elif name not in locked:
            raise ConfigError(
                f"robot.posture_by_joint: no coordinate {name!r} in the model"
                + parsing.close_matches(name, names, "coordinate")
            )
    return posture.tolist()


def gravity_torques(plant: MultibodyPlant, model: RobotModel) -> np.ndarray:
    """The torque each upper-body independent coordinate needs to hold the posture."""
    context = plant.CreateDefaultContext()
    plant.SetPositions(context, model.posture)
    tau_g = plant.CalcGravityGeneralizedForces(context)
    holding = -(model.coupling_matrix.T @ tau_g)
    return holding[model.num_base:]


def check_posture_holds(plant: MultibodyPlant, model: RobotModel) -> None:
    """Refuses a posture whose gravity torque exceeds a torque limit, naming every such joint."""
    over = posture_check.over_torque_limits(plant, model, gravity_torques(plant, model))
    if over:
        raise posture_check.gravity_error(over)
