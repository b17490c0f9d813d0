"""A robot plant with each group of welded bodies merged into one: the same dynamics, fewer bodies.

MultibodyPlant's recursions (mass matrix, inverse dynamics, kinematics) visit every
body, welded to its parent or not: of Rollin' Justin's 23 bodies, 11 are the locked
left arm, the head and the palm, welded to the torso or a hand (robot.locked_joints).
The fast simulation (platforms/prescribed_base.py) asks for M, C v and tau_g twice per step;
on a plant where every group of bodies welded together is one rigid body with their
combined spatial inertia, the same quantities cost about 40% less and equal the
original plant's to rounding (tests/test_merged_welds.py). Contacts and geometry are
not carried over: the plants of the fast simulation's law and prescribed base have
none to evaluate.
"""

from collections.abc import Sequence

from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import (
    BodyIndex,
    FixedOffsetFrame,
    Frame,
    PlanarJoint,
    PrismaticJoint,
    RevoluteJoint,
    SpatialInertia,
)

# The joints a merged plant copies; a plant with any other moving joint is not merged.
COPIED_JOINTS = ("revolute", "prismatic", "planar")


def merge_welded_bodies(plant: MultibodyPlant,
                        frame_names: Sequence[str] = ()) -> MultibodyPlant | None:
    """A finalized continuous plant with ``plant``'s moving joints, coordinates and
    gravity, each group of bodies welded together one body (named after the group's
    innermost body), and the frames ``frame_names`` at their places on it.

    None where ``plant`` has a moving joint of a kind not in COPIED_JOINTS, or where
    the merged plant would order its coordinates differently.
    """
    joints = [plant.get_joint(index) for index in plant.GetJointIndices()]
    if any(j.num_velocities() and j.type_name() not in COPIED_JOINTS for j in joints):
        return None
    context = plant.CreateDefaultContext()  # welds hold the same relative pose everywhere
    root = _weld_roots(plant, joints)
    merged = MultibodyPlant(time_step=0.0)
    instances = {plant.world_body().model_instance(): merged.world_body().model_instance()}
    bodies = {plant.world_body().index(): merged.world_body()}
    for index, group_root in root.items():
        if index != group_root or index == plant.world_body().index():
            continue
        body = plant.get_body(index)
        instance = _instance(plant, merged, instances, body.model_instance())
        bodies[index] = merged.AddRigidBody(
            body.name(), instance, _group_inertia(plant, context, body, root))

    def frame_on_merged(frame: Frame, name: str) -> Frame:
        """``frame`` as a frame of the merged body of its group (named ``name`` unless
        it is that body's own frame)."""
        group_root = plant.get_body(root[frame.body().index()])
        body = bodies[group_root.index()]
        if frame.index() == group_root.body_frame().index():
            return body.body_frame()
        X_RF = plant.CalcRelativeTransform(context, group_root.body_frame(), frame)
        return merged.AddFrame(FixedOffsetFrame(name, body.body_frame(), X_RF, body.model_instance()))

    for joint in joints:
        if joint.num_velocities():
            _copy_joint(merged, joint, frame_on_merged(joint.frame_on_parent(), f"{joint.name()}_parent"),
                        frame_on_merged(joint.frame_on_child(), f"{joint.name()}_child"))
    for name in frame_names:
        if not merged.HasFrameNamed(name):
            frame_on_merged(plant.GetFrameByName(name), name)
    merged.mutable_gravity_field().set_gravity_vector(plant.gravity_field().gravity_vector())
    merged.Finalize()
    same_layout = all(
        (merged.GetJointByName(j.name()).position_start(), merged.GetJointByName(j.name()).velocity_start())
        == (j.position_start(), j.velocity_start())
        for j in joints if j.num_velocities())
    return merged if same_layout and merged.num_positions() == plant.num_positions() else None


def _weld_roots(plant, joints):
    """{body index: the innermost body of its welded group} (the world for bodies
    welded to it)."""
    inboard = {joint.child_body().index(): joint for joint in joints}
    roots = {}
    for i in range(plant.num_bodies()):
        body = plant.get_body(BodyIndex(i))
        while body.index() in inboard and inboard[body.index()].type_name() == "weld":
            body = inboard[body.index()].parent_body()
        roots[BodyIndex(i)] = body.index()
    return roots


def _group_inertia(plant, context, body, root):
    """The spatial inertia of ``body``'s welded group about its origin, in its frame."""
    total = SpatialInertia.Zero()
    for member, group_root in root.items():
        if group_root == body.index():
            other = plant.get_body(member)
            X_BM = plant.CalcRelativeTransform(context, body.body_frame(), other.body_frame())
            M_MMo_B = other.default_spatial_inertia().ReExpress(X_BM.rotation())
            total += M_MMo_B.Shift(-X_BM.translation())
    return total


def _instance(plant, merged, instances, instance):
    if instance not in instances:
        instances[instance] = merged.AddModelInstance(plant.GetModelInstanceName(instance))
    return instances[instance]


def _copy_joint(merged, joint, frame_on_parent, frame_on_child):
    """Adds ``joint`` (of COPIED_JOINTS) between the merged bodies, with its damping,
    limits and default positions."""
    kind, name, damping = joint.type_name(), joint.name(), joint.default_damping_vector()
    if kind == "revolute":
        copy = RevoluteJoint(name, frame_on_parent, frame_on_child, joint.revolute_axis(), damping[0])
    elif kind == "prismatic":
        copy = PrismaticJoint(name, frame_on_parent, frame_on_child, joint.translation_axis(),
                              damping=damping[0])
    else:
        copy = PlanarJoint(name, frame_on_parent, frame_on_child, damping)
    copy = merged.AddJoint(copy)
    copy.set_position_limits(joint.position_lower_limits(), joint.position_upper_limits())
    copy.set_velocity_limits(joint.velocity_lower_limits(), joint.velocity_upper_limits())
    copy.set_acceleration_limits(joint.acceleration_lower_limits(), joint.acceleration_upper_limits())
    copy.set_default_positions(joint.default_positions())
    return copy

