"""The operator's hand of E2 and E3: its force law, its system, and both simulation paths."""

import numpy as np
import pytest

from wbimp_drake.common.errors import ConfigError
from wbimp_drake.control.operator_hand import OperatorHand, OperatorHandConfig
from wbimp_drake.control.tcp_commands import PushConfig
from wbimp_drake.loop.closed_loop import fast_unsupported
from wbimp_drake.robot.model import RobotPlants
from wbimp_drake.loop.simulation import build_simulation, simulate
from wbimp_drake.scenario.loading import load_scenario, shipped_scenario

HAND = OperatorHandConfig(stiffness=4000.0, damping=100.0, displacement=[0.04, 0.0, 0.0],
                          start=0.5, move=0.4, hold=0.6)


def test_the_hand_pulls_like_a_spring_and_damper_and_lets_go_at_once():
    anchor = np.array([0.5, -0.3, 1.0])
    np.testing.assert_allclose(HAND.force_at(0.49, anchor, anchor, np.zeros(3)), 0.0, rtol=0, atol=0)
    # Holding: the point is 4 cm on; the TCP 1 cm on, moving at 0.1 m/s.
    held = HAND.force_at(1.2, anchor, anchor + [0.01, 0, 0], np.array([0.1, 0, 0]))
    np.testing.assert_allclose(held, [4000 * 0.03 - 100 * 0.1, 0, 0], rtol=0, atol=1e-9)
    assert HAND.release_time() == pytest.approx(1.5, abs=1e-12)
    np.testing.assert_allclose(HAND.force_at(1.5, anchor, anchor, np.zeros(3)), 0.0, rtol=0, atol=0)
    # Half way through the move: half the displacement, the minimum-jerk path's peak speed.
    point, speed = HAND.hand_point(0.7, anchor)
    np.testing.assert_allclose(point, anchor + [0.02, 0, 0], rtol=0, atol=1e-12)
    np.testing.assert_allclose(speed, [1.875 * 0.04 / 0.4, 0, 0], rtol=0, atol=1e-12)


@pytest.mark.parametrize("field, value, match", [
    ("stiffness", -1.0, r"operator_hand.stiffness must be a finite number >= 0, got -1.0"),
    ("move", 0.0, r"operator_hand.move must be a finite number > 0, got 0.0"),
    ("displacement", [0.04, 0.0], r"operator_hand.displacement"),
])
def test_a_bad_hand_names_its_field(field, value, match):
    config = OperatorHandConfig(stiffness=1000.0)
    setattr(config, field, value)
    with pytest.raises(ConfigError, match=match):
        config.validate()


def test_a_damper_without_a_grip_and_a_hand_beside_a_push_are_refused():
    with pytest.raises(ConfigError, match=r"operator_hand.damping is 10.0 with operator_hand.stiffness 0"):
        OperatorHandConfig(damping=10.0).validate()
    scenario = load_scenario(shipped_scenario("justin_e2.yaml"))
    scenario.push = PushConfig(force=[10.0, 0, 0], start=0.1, duration=0.5)
    with pytest.raises(ConfigError, match=r"a push or an operator's hand at the TCP, not both"):
        scenario.validate()


def test_the_system_reads_the_tcp_from_the_state():
    scenario = load_scenario(shipped_scenario("justin_e2.yaml"))
    plants = RobotPlants(scenario.robot)
    plant = plants.float_plant
    context = plant.CreateDefaultContext()
    plant.SetPositions(context, plants.model.posture)
    frame = plant.GetFrameByName(plants.model.tcp_frame)
    p_WT = frame.CalcPoseInWorld(context).translation()
    hand = OperatorHand(plant, plants.model.tcp_frame, HAND, anchor=p_WT - [0.01, 0, 0])
    hand_context = hand.CreateDefaultContext()
    hand_context.SetTime(1.2)  # holding at anchor + 4 cm: 3 cm beyond the TCP
    hand.get_state_input_port().FixValue(hand_context, plant.GetPositionsAndVelocities(context))
    np.testing.assert_allclose(hand.GetOutputPort("force_W").Eval(hand_context), [120.0, 0, 0],
                               rtol=0, atol=1e-9)
    forces = hand.GetOutputPort("spatial_forces").Eval(hand_context)
    np.testing.assert_allclose(forces[0].F_Bq_W.translational(), [120.0, 0, 0], rtol=0, atol=1e-9)


def test_both_simulation_paths_carry_the_hand_and_agree():
    scenario = load_scenario(shipped_scenario("justin_e2.yaml"))
    scenario.simulation.duration = 0.9  # into the move
    assert fast_unsupported(scenario, RobotPlants(scenario.robot)) is None
    diagram = build_simulation(scenario, fast=False)[0]
    assert diagram.HasSubsystemNamed("operator_hand")
    fast, slow = simulate(scenario), simulate(scenario, fast=False)
    assert np.abs(fast.push_force[:, 0]).max() > 20.0  # the hand pulls
    np.testing.assert_allclose(fast.push_force, slow.push_force, rtol=0, atol=1e-6)
    np.testing.assert_allclose(fast.q, slow.q, rtol=0, atol=1e-9)
