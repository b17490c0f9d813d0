"""Putting an arm whose URDF welds it to ``world`` on the planar base of robot.base.

Stock arm descriptions (UR5, UR10, xArm7, Z1) weld their base link to a ``world``
link, which Drake's parser takes as the world itself. ``robot.base: {kind: planar,
link: base_link}`` then removes that weld, so that the planar joint is the link's
only joint to the world, and the load report says so.
"""

from __future__ import annotations

from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import Joint

from wbimp_drake.common.errors import ConfigError
from wbimp_drake.robot.config import RobotConfig


def world_weld(plant: MultibodyPlant, link: str) -> Joint | None:
    """The weld joint from the world to the link ``link``, or None."""
    if not plant.HasBodyNamed(link):
        return None
    body, world = plant.GetBodyByName(link), plant.world_body()
    for index in plant.GetJointIndices():
        joint = plant.get_joint(index)
        if (joint.child_body().index() == body.index() and joint.type_name() == "weld"
                and joint.parent_body().index() == world.index()):
            return joint
    return None


def rerooting_lines(plant: MultibodyPlant, config: RobotConfig) -> tuple[str, ...]:
    """The load report's line for the weld that robot.base will remove, if any."""
    base = config.base
    joint = world_weld(plant, base.link) if base.kind else None
    if joint is None:
        return ()
    return (
        f"robot.base: removed the weld {joint.name()!r} of {base.link!r} to the world; "
        f"{base.joint!r} ({base.kind}) is its joint instead",
    )


def require_not_world(plant: MultibodyPlant, config: RobotConfig) -> None:
    """Refuses robot.base.link naming the world itself, naming the link welded to it."""
    base = config.base
    if not plant.HasBodyNamed(base.link):
        return
    if plant.GetBodyByName(base.link).index() != plant.world_body().index():
        return
    welded = [
        plant.get_joint(i).child_body().name() for i in plant.GetJointIndices()
        if plant.get_joint(i).type_name() == "weld"
        and plant.get_joint(i).parent_body().index() == plant.world_body().index()
    ]
    hint = f"; the link welded to it is {welded[0]!r}" if welded else ""
    raise ConfigError(
        f"robot.base.link: {base.link!r} is the world itself, not a link of the robot{hint}"
    )


def remove_world_weld(plant: MultibodyPlant, config: RobotConfig) -> None:
    """Removes the weld of robot.base.link to the world (before the planar joint is added)."""
    joint = world_weld(plant, config.base.link)
    if joint is not None:
        plant.RemoveJoint(joint)
