"""wbimp_drake.analysis.clearance, on the run where the operator's hand pushes the TCP
toward the torso (diagrams/justin_self_collision.yaml): the hand stays clear of the
torso with the self-collision avoidance and goes into it without, on both
simulation paths, which agree."""

import numpy as np
import pytest

from wbimp_drake.analysis.clearance import clearance_of_run
from wbimp_drake.loop.simulation import simulate
from wbimp_drake.robot.model import RobotPlants
from wbimp_drake.scenario.loading import load_scenario, shipped_scenario

# Past the closest approach of both runs.
DURATION = 1.5


def run(gain):
    scenario = load_scenario(shipped_scenario("justin_self_collision.yaml"))
    scenario.simulation.duration = DURATION
    if gain is not None:
        scenario.impedance.nullspace.self_collision.gain = gain
    drake, fast = simulate(scenario, fast=False), simulate(scenario)
    assert (drake.path, fast.path) == ("drake", "fast")
    # The run into the torso saturates the torques and rounding grows there (to
    # about 1e-7 rad by 0.8 s); the run that stays clear agrees to 1e-12 rad.
    tolerance = 1e-12 if scenario.impedance.nullspace.self_collision.gain > 0 else 1e-6
    np.testing.assert_allclose(fast.q, drake.q, rtol=0, atol=tolerance)
    robot_plants = RobotPlants(scenario.robot)
    return scenario, [clearance_of_run(robot_plants, scenario.impedance, scenario.admittance.mass,
                                       log.time, log.q, log.v) for log in (drake, fast)]


@pytest.mark.parametrize("avoidance", [True, False])
def test_the_hand_stays_clear_of_the_torso_only_with_the_avoidance(avoidance):
    scenario, (drake, fast) = run(None if avoidance else 0.0)
    activation = scenario.impedance.nullspace.self_collision.activation_distance
    if avoidance:
        np.testing.assert_allclose(fast.distances, drake.distances, rtol=0, atol=1e-11)
        for path in (drake, fast):
            assert 0.0 < path.minimum < activation  # it acted, and kept every pair apart
            assert path.largest_torque > 10.0
    else:
        for path in (drake, fast):
            assert path.minimum < 0.0  # the hand went into the torso
            assert path.largest_torque == 0.0
