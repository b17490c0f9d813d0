"""control/fast_controller.py: CapsuleEnds, the float path's collision points."""

import numpy as np
import pytest

from wbimp_drake.control.fast_controller import CapsuleEnds
from wbimp_drake.control.impedance_config import ImpedanceLawSetup
from wbimp_drake.control.impedance_law import collision_points
from wbimp_drake.robot.model import RobotPlants
from wbimp_drake.scenario.loading import load_scenario, shipped_scenario


@pytest.fixture(scope="module")
def justin_stack():
    scenario = load_scenario(shipped_scenario("justin_stack.yaml"))
    robot_plants = RobotPlants(scenario.robot)
    return robot_plants, ImpedanceLawSetup.from_config(robot_plants.model, scenario.impedance).collision


@pytest.mark.parametrize("merged", [False, True])
def test_capsule_ends_are_the_collision_points(justin_stack, merged):
    """The same points and Jacobians, bit for bit, as collision_points gives, at
    random states, on the plant and on the one with the welded groups merged."""
    robot_plants, task = justin_stack
    assert task.is_active() and len(task.bodies) >= 2
    plant = robot_plants.merged_plant if merged else robot_plants.float_plant
    capsules, context = CapsuleEnds(plant, task), plant.CreateDefaultContext()
    rng = np.random.default_rng(4)
    for _ in range(4):
        q = robot_plants.model.posture + 0.3 * rng.standard_normal(plant.num_positions())
        plant.SetPositionsAndVelocities(context, np.r_[q, rng.standard_normal(plant.num_velocities())])
        points, jacobians = capsules.points(context)
        expected_points, expected_jacobians = collision_points(plant, context, task)
        assert points.shape == (2 * len(task.bodies), 3) and points.flags.c_contiguous
        assert jacobians.shape == (6 * len(task.bodies), plant.num_velocities())
        np.testing.assert_array_equal(points, expected_points)
        np.testing.assert_array_equal(jacobians, expected_jacobians)
        assert np.abs(jacobians).max() > 0.1  # the capsules move with the joints
