"""The joints the toolkit adds to and welds in a parsed model, before Finalize:
``robot.base``'s planar joint to the world and the joints ``robot.locked_joints`` names."""

from __future__ import annotations

import fnmatch

import numpy as np
from pydrake.common.eigen_geometry import AngleAxis
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import BodyIndex, JointActuatorIndex, JointIndex, PlanarJoint, WeldJoint

from wbimp_drake.common.errors import ConfigError
from wbimp_drake.robot import mimic_joints, parsing, posture_check, rerooting
from wbimp_drake.robot.config import BASE_KINDS, RobotConfig


def mount_base(plant: MultibodyPlant, config: RobotConfig) -> None:
    """Adds ``robot.base``'s joint from the world to the root link (before Finalize)."""
    base = config.base
    if base.kind not in BASE_KINDS:
        raise ConfigError(
            f"robot.base.kind must be one of '', 'planar', got {base.kind!r}"
        )
    if not base.kind:
        return
    if not plant.HasBodyNamed(base.link):
        names = [plant.get_body(BodyIndex(i)).name() for i in range(plant.num_bodies())]
        raise ConfigError(
            f"robot.base.link: no link {base.link!r} in the model" + parsing.close_matches(base.link, names, "link")
        )
    rerooting.require_not_world(plant, config)
    rerooting.remove_world_weld(plant, config)
    if plant.HasJointNamed(base.joint):
        raise ConfigError(
            f"robot.base.joint: the model already has a joint {base.joint!r}; name the "
            "added base joint otherwise (default base_planar)"
        )
    body = plant.GetBodyByName(base.link)
    for index in plant.GetJointIndices():
        joint = plant.get_joint(JointIndex(index))
        if joint.child_body().index() == body.index():
            raise ConfigError(
                f"robot.base.link: {base.link!r} is not the root link: joint "
                f"{joint.name()!r} connects it to {joint.parent_body().name()!r}"
            )
    plant.AddJoint(PlanarJoint(base.joint, plant.world_frame(), body.body_frame()))


def lock_joints(plant: MultibodyPlant, config: RobotConfig) -> tuple[tuple[str, float], ...]:
    """Welds every joint ``robot.locked_joints`` names (globs allowed) at its posture value.

    The value is ``robot.posture_by_joint[name]`` where given, else 0; a locked
    leader's ``<mimic>`` followers are locked with it where the mimic puts them.
    Returns ((joint name, value), ...).
    """
    posture_check.require_finite_posture(config)
    joints = [plant.get_joint(JointIndex(i)) for i in plant.GetJointIndices()]
    names = [joint.name() for joint in joints]
    chosen = []
    for pattern in config.locked_joints:
        matched = [j for j in joints if fnmatch.fnmatchcase(j.name(), pattern)]
        if not matched:
            raise ConfigError(
                f"robot.locked_joints: {pattern!r} matches no joint" + parsing.close_matches(pattern, names, "joint")
            )
        chosen.extend(j for j in matched if j.num_velocities() > 0 and j not in chosen)
    report = parsing.load_report(config)
    values = mimic_joints.with_locked_followers(
        report.mimics if report is not None else (),
        {j.name(): float(config.posture_by_joint.get(j.name(), 0.0)) for j in chosen})
    chosen.extend(j for j in joints if j.name() in values and j not in chosen and j.num_velocities() > 0)
    # Before Finalize the plant lists no actuators per model instance: take all.
    actuators = [JointActuatorIndex(k) for k in range(plant.num_actuators())]
    locked, limits = [], {}
    for joint in chosen:
        value = values[joint.name()]
        if joint.num_positions() == 1:
            limits[joint.name()] = (
                value, joint.position_lower_limits()[0], joint.position_upper_limits()[0])
        X_FM = _joint_pose(joint, value)
        parent, child, name = joint.frame_on_parent(), joint.frame_on_child(), joint.name()
        for index in actuators:
            if plant.has_joint_actuator(index):
                actuator = plant.get_joint_actuator(index)
                if actuator.joint().index() == joint.index():
                    plant.RemoveJointActuator(actuator)
        plant.RemoveJoint(joint)
        plant.AddJoint(WeldJoint(name, parent, child, X_FM))
        locked.append((name, value))
    parsing.record_locked_joints(config, locked, limits)
    return tuple(locked)


def _joint_pose(joint, value):
    """X_FM of a one-coordinate joint at ``value``."""
    kind = joint.type_name()
    if kind == "revolute":
        return RigidTransform(RotationMatrix(AngleAxis(value, np.asarray(joint.revolute_axis()))))
    if kind == "prismatic":
        return RigidTransform(value * np.asarray(joint.translation_axis()))
    raise ConfigError(
        f"robot.locked_joints: {joint.name()!r} is a {kind} joint; only revolute, continuous "
        "and prismatic joints can be locked"
    )
