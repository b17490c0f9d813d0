"""wbimp_drake.robot.coordinates: coordinate names, the resolved config, gravity load."""

import dataclasses

import pytest
from numpy.testing import assert_allclose

from wbimp_drake.common.errors import ConfigError
from wbimp_drake.robot.coordinates import (
    check_posture_holds,
    coordinate_names,
    gravity_torques,
    resolve_robot_config,
)
from wbimp_drake.robot.config import RobotConfig
from wbimp_drake.robot.model import RobotPlants


def test_coordinate_names_of_a_planar_base_carry_drakes_suffixes(arm_robot):
    names = coordinate_names(arm_robot.float_plant)
    assert names[:3] == ["base_planar_x", "base_planar_y", "base_planar_qz"]
    assert len(names) == 5


def test_posture_by_joint_and_urdf_limits(arm_robot):
    plant = arm_robot.float_plant
    names = coordinate_names(plant)
    config = dataclasses.replace(arm_robot.config, posture=[], posture_by_joint={names[3]: 0.7})
    resolved = resolve_robot_config(plant, config)
    assert resolved.posture == [0.0, 0.0, 0.0, 0.7, 0.0]
    with pytest.raises(ConfigError, match=r"^robot.posture_by_joint: no coordinate 'elbo' in the model"):
        resolve_robot_config(plant, dataclasses.replace(config, posture_by_joint={"elbo": 1.0}))
    # Scenario limits override the file's.
    limited = resolve_robot_config(plant, dataclasses.replace(config, torque_limits={names[3]: 2.0}))
    assert limited.torque_limits[names[3]] == 2.0


def test_gravity_torques_and_the_limit_check():
    plants = RobotPlants(RobotConfig())
    # The 3-DOF linear robot moves horizontally: gravity does no work on it.
    assert_allclose(gravity_torques(plants.float_plant, plants.model), [0.0, 0.0], rtol=0, atol=1e-12)
    check_posture_holds(plants.float_plant, plants.model)


def test_a_posture_over_a_torque_limit_is_refused(arm_robot):
    model = arm_robot.model
    holding = gravity_torques(arm_robot.float_plant, model)
    assert abs(holding).max() > 0
    worst = int(abs(holding).argmax())
    limits = model.torque_limits.copy()
    limits[worst] = abs(holding[worst]) / 2
    weak = dataclasses.replace(model, torque_limits=limits)
    with pytest.raises(ConfigError, match=r"^robot.posture: holding it against gravity takes .* over its torque limit"):
        check_posture_holds(arm_robot.float_plant, weak)
