"""wbimp_drake.robot.model and robot.config: the loaded robot's sizes and indices, and its plants."""

import dataclasses

import numpy as np
import pytest
from numpy.testing import assert_allclose
from pydrake.autodiffutils import AutoDiffXd

from wbimp_drake.common.errors import ConfigError
from wbimp_drake.robot.config import RobotConfig
from wbimp_drake.robot.model import (
    RobotPlants,
    describe_robot,
    make_robot_plant,
    models_directory,
    vertical_reach,
)


@pytest.fixture(scope="module")
def linear3dof():
    return RobotPlants(RobotConfig())


def test_the_3dof_robot_model(linear3dof):
    model = linear3dof.model
    assert (model.num_base, model.num_upper, model.num_positions, model.num_states) == (1, 2, 3, 6)
    assert model.num_plant_upper == 2 and not model.has_couplings()
    assert model.joint_names == ("r", "q1", "q2")
    assert_allclose(model.coupling_matrix, np.eye(3), rtol=0, atol=0)
    assert_allclose(model.posture, [0.0, 0.5, 0.5], rtol=0, atol=0)
    # The URDF's <limit effort="1000">, scenario gives none.
    assert_allclose(model.torque_limits, [1000.0, 1000.0], rtol=0, atol=0)


def test_plants_per_scalar_type_and_one_context_per_owner(linear3dof):
    assert linear3dof.plant_for(float) is linear3dof.float_plant
    assert linear3dof.plant_for(AutoDiffXd) is linear3dof.autodiff_plant
    first = linear3dof.context_for(float, "controller")
    assert linear3dof.context_for(float, "controller") is first
    assert linear3dof.context_for(float, "admittance") is not first
    assert linear3dof.context_for(AutoDiffXd, "controller") is not first


def test_prismatic_chain_has_unbounded_reach(linear3dof):
    assert vertical_reach(linear3dof) == (0.0, np.inf)


def test_models_directory_holds_the_package():
    assert (models_directory() / "package.xml").is_file()


@pytest.mark.parametrize(
    "change, message",
    [
        ({"tcp_frame": "tcpp"}, r"^robot.tcp_frame: no frame 'tcpp' in the model"),
        ({"base_joints": []}, r"^robot.base_joints must name at least one joint, got \[\]$"),
        ({"base_joints": ["q1"]}, r"^robot.base_joints: joint 'q1' has coordinates starting at 1, expected 0"),
        ({"base_joints": ["nope"]}, r"^robot.base_joints: no joint 'nope' in the model \(joints: "),
        ({"base_joints": ["r", "q1", "q2"]}, r"no upper-body joints besides the base$"),
        ({"torque_limits": {"r": 5.0}}, r"^robot.torque_limits: 'r' is not a controlled upper-body joint$"),
        ({"torque_limits": {"q1": -1.0}}, r"^robot.torque_limits\['q1'\] must be > 0, got -1.0$"),
        ({"posture": [0.0, 0.5]}, r"^robot.posture must have 3 entries, got 2"),
        ({"joint_groups": {"arm": ["q3"]}}, r"^robot.joint_groups\['arm'\]: 'q3' is not a controlled"),
    ],
)
def test_describe_robot_names_the_bad_field(linear3dof, change, message):
    config = dataclasses.replace(RobotConfig(), **change)
    with pytest.raises(ConfigError, match=message):
        describe_robot(linear3dof.float_plant, config)


def test_make_robot_plant_is_finalized():
    plant = make_robot_plant(RobotConfig())
    assert plant.is_finalized()
    assert plant.num_positions() == 3
