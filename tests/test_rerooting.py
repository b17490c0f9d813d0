"""An arm whose URDF welds it to `world` (UR5 of example-robot-data) on a planar
base (robot/rerooting.py)."""

import pytest

from wbimp_drake import cli
from wbimp_drake.robot import parsing
from wbimp_drake.robot.model import RobotPlants
from wbimp_drake.robot.rerooting import world_weld
from wbimp_drake.scenario.loading import load_scenario, shipped_scenario

UR5_ARM = ("shoulder_pan_joint", "shoulder_lift_joint", "elbow_joint",
           "wrist_1_joint", "wrist_2_joint", "wrist_3_joint")


@pytest.fixture(scope="module")
def ur5():
    return load_scenario(shipped_scenario("ur5.yaml"))


def test_the_weld_to_the_world_gives_way_to_the_planar_base(ur5):
    plants = RobotPlants(ur5.robot)
    plant = plants.float_plant
    assert not plant.HasJointNamed("world_joint") and world_weld(plant, "base_link") is None
    joint = plant.GetJointByName("base_planar")
    assert (joint.parent_body().name(), joint.child_body().name()) == ("world", "base_link")
    assert plants.model.joint_names == ("base_planar",) * 3 + UR5_ARM
    assert "robot.base: removed the weld 'world_joint' of 'base_link' to the world; 'base_planar' " \
           "(planar) is its joint instead" in parsing.load_report(ur5.robot).warnings


def test_a_base_on_the_world_itself_is_one_line(capsys):
    code = cli.main(["robot", str(shipped_scenario("ur5.yaml")), "--set", "robot.base.link=world"])
    err = capsys.readouterr().err
    assert code == 2
    assert err.strip().splitlines() == [
        "wbimp robot: error: robot.base.link: 'world' is the world itself, not a link of the "
        "robot; the link welded to it is 'base_link'"]
