"""wbimp_drake.robot.merged_welds: a plant with its welded groups merged has the original's dynamics."""

import numpy as np
import pytest

from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import BallRpyJoint, JacobianWrtVariable, RevoluteJoint, SpatialInertia, UnitInertia

from wbimp_drake.robot.merged_welds import merge_welded_bodies
from wbimp_drake.robot.config import RobotConfig
from wbimp_drake.robot.model import RobotPlants
from wbimp_drake.scenario.loading import load_scenario, shipped_scenario

LINK = '<link name="{0}"><inertial><origin xyz="{1}" rpy="{2}"/><mass value="{3}"/>' \
       '<inertia ixx="0.02" ixy="0.001" ixz="0" iyy="0.025" iyz="0.001" izz="0.015"/></inertial></link>'

# A stand welded to the world, a damped cart on it, an arm whose forearm carries a
# welded wrist, hand and sensor, the TCP on the hand; a revolute joint on the wrist.
URDF = f"""<?xml version="1.0"?>
<robot name="welded_arm">
  {LINK.format("stand", "0 0 0.1", "0 0 0", 5.0)}
  <joint name="stand_weld" type="fixed"><parent link="world"/><child link="stand"/>
    <origin xyz="0.2 0 0.05"/></joint>
  {LINK.format("cart", "0.1 0 0", "0 0 0", 4.0)}
  <joint name="r" type="prismatic"><parent link="stand"/><child link="cart"/><axis xyz="1 0 0"/>
    <origin xyz="0 0.1 0.2"/><limit lower="-10" upper="10" effort="1" velocity="1"/>
    <dynamics damping="6.0"/></joint>
  {LINK.format("upper_arm", "0.4 0 0", "0.1 0.2 0", 1.5)}
  <joint name="shoulder" type="revolute"><parent link="cart"/><child link="upper_arm"/>
    <origin xyz="0 0 0.3" rpy="0.3 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-3" upper="3" effort="100" velocity="10"/><dynamics damping="0.8"/></joint>
  {LINK.format("forearm", "0.3 0 0", "0 0 0.4", 0.8)}
  <joint name="elbow" type="revolute"><parent link="upper_arm"/><child link="forearm"/>
    <origin xyz="0.4 0 0"/><axis xyz="0 1 1"/><limit lower="-3" upper="3" effort="100" velocity="10"/></joint>
  {LINK.format("wrist", "0.05 0.02 0", "0.2 0 0", 0.4)}
  <joint name="wrist_weld" type="fixed"><parent link="forearm"/><child link="wrist"/>
    <origin xyz="0.3 0 0" rpy="0 0.5 0"/></joint>
  {LINK.format("hand", "0.03 0 0.01", "0 0 0.7", 0.3)}
  <joint name="hand_weld" type="fixed"><parent link="wrist"/><child link="hand"/>
    <origin xyz="0.1 0 0" rpy="0.2 0 0.1"/></joint>
  {LINK.format("sensor", "0 0 0.02", "0 0 0", 0.1)}
  <joint name="sensor_weld" type="fixed"><parent link="wrist"/><child link="sensor"/>
    <origin xyz="0 0.05 0"/></joint>
  {LINK.format("finger", "0.02 0 0", "0 0 0", 0.05)}
  <joint name="finger_joint" type="revolute"><parent link="wrist"/><child link="finger"/>
    <origin xyz="0.05 0.05 0"/><axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
  <frame name="tcp" link="hand" xyz="0.1 0 0.02" rpy="0 0 0.3"/>
</robot>
"""


@pytest.fixture(scope="module")
def welded_arm(tmp_path_factory):
    path = tmp_path_factory.mktemp("welded_arm") / "welded_arm.urdf"
    path.write_text(URDF)
    return RobotPlants(RobotConfig(model=str(path), base_joints=["r"], tcp_frame="tcp",
                                   posture=[0.0, 0.5, 0.9, 0.1]))


def justin():
    return RobotPlants(load_scenario(shipped_scenario("justin_e1.yaml")).robot)


def assert_same_dynamics(plant, merged, tcp_frame, seed):
    """M, C v, tau_g, the TCP pose and its Jacobian at random states, to 1e-14 of each's size."""
    contexts = plant.CreateDefaultContext(), merged.CreateDefaultContext()
    tcps = plant.GetFrameByName(tcp_frame), merged.GetFrameByName(tcp_frame)
    rng = np.random.default_rng(seed)
    for _ in range(5):
        x = rng.uniform(-1.0, 1.0, plant.num_positions() + plant.num_velocities())
        results = []
        for p, context, tcp in zip((plant, merged), contexts, tcps):
            p.SetPositionsAndVelocities(context, x)
            world = p.world_frame()
            results.append((p.CalcMassMatrix(context), p.CalcBiasTerm(context),
                            p.CalcGravityGeneralizedForces(context), tcp.CalcPoseInWorld(context).GetAsMatrix34(),
                            p.CalcJacobianSpatialVelocity(context, JacobianWrtVariable.kV, tcp, np.zeros(3), world, world)))
        for theirs, mine in zip(*results):
            np.testing.assert_allclose(mine, theirs, rtol=0, atol=1e-14 * max(1.0, np.abs(theirs).max()))


def test_the_welded_arm_merges_into_its_moving_bodies(welded_arm):
    plant = welded_arm.float_plant
    merged = merge_welded_bodies(plant, ["tcp"])
    # world, cart, upper arm, forearm (+ wrist, hand, sensor), finger; the stand is the world's.
    assert (plant.num_bodies(), merged.num_bodies()) == (9, 5)
    assert_same_dynamics(plant, merged, "tcp", seed=1)
    for name, damping in (("r", 6.0), ("shoulder", 0.8), ("elbow", 0.0)):
        joint = merged.GetJointByName(name)
        assert joint.default_damping_vector()[0] == damping
        original = plant.GetJointByName(name)
        assert (joint.position_start(), joint.velocity_start()) == (original.position_start(), original.velocity_start())
        np.testing.assert_array_equal(joint.position_upper_limits(), original.position_upper_limits())


def test_justin_merges_its_locked_arm_head_and_palm():
    robot_plants = justin()
    plant, merged = robot_plants.float_plant, robot_plants.merged_plant
    assert (plant.num_bodies(), merged.num_bodies()) == (24, 13)
    assert merged.gravity_field().gravity_vector() @ [0, 0, 1] == pytest.approx(-9.81)
    assert_same_dynamics(plant, merged, robot_plants.model.tcp_frame, seed=2)


def test_a_plant_without_welds_merges_to_itself():
    robot_plants = RobotPlants(load_scenario(shipped_scenario("linear3dof_push.yaml")).robot)
    plant = robot_plants.float_plant
    merged = merge_welded_bodies(plant, [robot_plants.model.tcp_frame])
    assert merged.num_bodies() == plant.num_bodies() - sum(
        plant.get_joint(j).type_name() == "weld" for j in plant.GetJointIndices())
    assert_same_dynamics(plant, merged, robot_plants.model.tcp_frame, seed=3)


def test_other_joint_kinds_are_not_merged():
    plant = MultibodyPlant(time_step=0.0)
    inertia = SpatialInertia(1.0, np.zeros(3), UnitInertia(0.01, 0.01, 0.01))
    upper, lower = plant.AddRigidBody("upper", inertia), plant.AddRigidBody("lower", inertia)
    plant.AddJoint(RevoluteJoint("hinge", plant.world_frame(), upper.body_frame(), [0, 0, 1]))
    plant.AddJoint(BallRpyJoint("ball", upper.body_frame(), lower.body_frame()))
    plant.Finalize()
    assert merge_welded_bodies(plant) is None


def test_a_model_error_keeps_the_original_plant():
    from wbimp_drake.robot.model_error import ModelErrorConfig

    config = load_scenario(shipped_scenario("justin_e1.yaml")).robot
    robot_plants = RobotPlants(config, ModelErrorConfig(mass_scale=0.1))
    assert robot_plants.merged_plant is robot_plants.float_plant
