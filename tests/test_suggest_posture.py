"""wbimp_drake.studies.suggest_posture: what it prints is a posture the toolkit accepts.

Each suggestion is checked on its own terms, from the printed YAML block: every
controlled coordinate inside its position limits, every gravity torque within the
asked share of its torque limit, and the scenario at that posture loading without
a refusal.
"""

from pathlib import Path

import numpy as np
import pytest
import yaml

from wbimp_drake import cli
from wbimp_drake.common.errors import ConfigError
from wbimp_drake.robot import coordinates, tcp_check
from wbimp_drake.robot.config import DEFAULT_POSTURE, RobotBaseConfig, RobotConfig
from wbimp_drake.robot.model import RobotPlants
from wbimp_drake.studies.suggest_posture import PostureTargets, posture_block, suggest_posture
from wbimp_drake.scenario.loading import load_scenario

FIXTURES = Path(__file__).parent / "fixtures"
DIAGRAMS = Path(__file__).parents[1] / "diagrams"
# TIAGo dual as diagrams/tiago.yaml loads TIAGo, with TIAGo's home posture on both arms.
TIAGO_HOME = "1_joint: 0.2, {a}_2_joint: -1.34, {a}_3_joint: -0.2, {a}_4_joint: 1.94, " \
    "{a}_5_joint: -1.57, {a}_6_joint: 1.37, {a}_7_joint: 0.0"
TIAGO_DUAL = f"""\
robot:
  model: package://example-robot-data/robots/tiago_description/robots/tiago_dual.urdf
  base: {{kind: planar, link: base_footprint}}
  locked_joints: ["wheel_*", "head_*", "hand_*", "caster_*", "suspension_*"]
  repair_inertias: true
  tcp_frame: arm_right_tool_link
  posture_by_joint: {{torso_lift_joint: 0.15,
    arm_left_{TIAGO_HOME.format(a="arm_left")},
    arm_right_{TIAGO_HOME.format(a="arm_right")}}}
impedance: {{translation_axes: xyz, rotation: true, stiffness: [500, 500, 500, 20, 20, 20]}}
"""


def _arm(name, **fields):
    values = dict(model=str(FIXTURES / f"{name}.urdf"),
                  base=RobotBaseConfig(kind="planar", link="base_footprint"),
                  locked_joints=["finger_joint"], tcp_frame="tcp",
                  posture_by_joint={"shoulder_pitch_joint": 0.6, "elbow_joint": 0.9})
    values.update(fields)
    return RobotConfig(**values)


def _assert_fits(config, block, fraction):
    """The printed block's posture, on ``config``'s robot: inside the limits, the torques
    within ``fraction`` of the limits, and accepted by RobotPlants."""
    posture_by_joint = yaml.safe_load(block)["robot"]["posture_by_joint"]
    config = RobotConfig(**{**vars(config), "posture": list(DEFAULT_POSTURE),
                            "posture_by_joint": posture_by_joint})
    plants = RobotPlants(config)  # refuses a posture outside the limits or over a torque limit
    plant, model = plants.float_plant, plants.model
    upper_body = model.independent[model.num_base:]
    q = model.posture[upper_body]
    assert np.all(q >= plant.GetPositionLowerLimits()[upper_body])
    assert np.all(q <= plant.GetPositionUpperLimits()[upper_body])
    torques = np.abs(coordinates.gravity_torques(plant, model))
    assert np.all(torques <= fraction * model.torque_limits), (torques, model.torque_limits)
    return plants


def test_a_posture_over_the_torque_limit_gets_one_that_holds():
    config = _arm("gravity_over_limit")
    with pytest.raises(ConfigError, match="over its torque limit"):
        RobotPlants(config)
    suggestion = suggest_posture(RobotPlants(config, check_posture=False),
                                 PostureTargets(effort_fraction=0.5, min_manipulability=0.01))
    plants = _assert_fits(config, posture_block(suggestion), 0.5)
    rows = tcp_check.task_rows("xyz", False)
    assert tcp_check.manipulability(plants.float_plant, plants.model, plants.model.posture,
                                    rows=rows) >= 0.01 * (1 - 1e-6)


def test_a_posture_outside_the_limits_is_moved_inside():
    config = _arm("no_base", posture_by_joint={"shoulder_pitch_joint": 2.6, "elbow_joint": -2.9})
    with pytest.raises(ConfigError, match="outside the position limits"):
        RobotPlants(config)
    suggestion = suggest_posture(RobotPlants(config, check_posture=False), PostureTargets())
    _assert_fits(config, posture_block(suggestion), 0.5)


@pytest.mark.parametrize("name", ["fig4_linear3dof", "justin"])
def test_the_shipped_robots_get_a_posture_that_holds(name):
    scenario = load_scenario(DIAGRAMS / f"{name}.yaml")
    plants = RobotPlants(scenario.robot, check_posture=False)
    targets = PostureTargets(translation_axes=scenario.impedance.translation_axes,
                             rotation=scenario.impedance.rotation)
    block = posture_block(suggest_posture(plants, targets), replaces_posture=True)
    assert "delete that line" in block
    _assert_fits(scenario.robot, block, 0.5)


def test_the_tcp_goes_where_it_is_asked():
    config = _arm("no_base")
    plants = RobotPlants(config)
    point = (0.5, 0.0, 0.6)
    suggestion = suggest_posture(plants, PostureTargets(tcp_at=point))
    _assert_fits(config, posture_block(suggestion), 0.5)
    plant = plants.float_plant
    context = plant.CreateDefaultContext()
    plant.SetPositions(context, suggestion.posture)
    p_WT = plant.GetFrameByName("tcp").CalcPoseInWorld(context).translation()
    np.testing.assert_allclose(p_WT, point, atol=2e-3)  # 1e-4 asked, then rounded to 1e-4 rad


def test_no_posture_found_says_what_to_relax():
    config = _arm("gravity_over_limit")
    targets = PostureTargets(effort_fraction=0.5, min_manipulability=1e3, attempts=2)
    with pytest.raises(ConfigError, match="no posture .* in 2 attempts; raise --effort-fraction"):
        suggest_posture(RobotPlants(config, check_posture=False), targets)


def test_tiago_dual_from_tiagos_home_posture(tmp_path, capsys):
    """TIAGo's home posture on both arms of TIAGo dual puts arm_*_2 at -1.34, below its
    -1.178 limit; the suggestion fits, printed as a block and written as a scenario."""
    scenario = tmp_path / "tiago_dual.yaml"
    scenario.write_text(TIAGO_DUAL)
    assert cli.main(["robot", str(scenario)]) == 2
    assert "arm_right_2_joint = -1.34 (limits [-1.178" in capsys.readouterr().err
    assert cli.main(["robot", str(scenario), "--suggest-posture"]) == 0
    block = capsys.readouterr().out
    config = load_scenario(scenario).robot
    config.posture_by_joint = {}
    _assert_fits(config, block, 0.5)
    written = tmp_path / "fitted.yaml"
    assert cli.main(["robot", str(scenario), "--suggest-posture", "--write", str(written)]) == 0
    RobotPlants(load_scenario(written).robot)
