"""The exact base force (platforms/base_force.py) on a robot with URDF joint damping,
and the plant bias it is solved from (robot/dynamics.py)."""

import numpy as np
import pytest

from pydrake.autodiffutils import AutoDiffXd

import damped_arm
from wbimp_drake.common.scalars import float_values
from wbimp_drake.loop.closed_loop import build_closed_loop
from wbimp_drake.analysis.stability import closed_loop_poles
from wbimp_drake.platforms.ideal import IdealPlatform, IdealPlatformConfig
from wbimp_drake.platforms.lag import LagPlatform, LagPlatformConfig
from wbimp_drake.robot.dynamics import generalized_bias
from wbimp_drake.robot.model import RobotPlants

Q = np.array([0.2, 0.6, 0.7])
V = np.array([0.8, -1.1, 1.7])
TAU_Q = np.array([3.0, -1.5])


@pytest.fixture(scope="module")
def damped_path(tmp_path_factory):
    return damped_arm.write_urdf(tmp_path_factory.mktemp("damped_arm"))


@pytest.fixture(scope="module")
def damped_robot(damped_path):
    return RobotPlants(damped_arm.robot_config(damped_path))


def test_the_bias_holds_every_force_the_plant_applies(damped_robot):
    """h = C v - tau_g + B v: the joints' damping is in, as in forward dynamics."""
    plant = damped_robot.float_plant
    context = plant.CreateDefaultContext()
    plant.SetPositionsAndVelocities(context, np.concatenate([Q, V]))
    expected = (
        plant.CalcBiasTerm(context)
        - plant.CalcGravityGeneralizedForces(context)
        + damped_arm.DAMPING * V
    )
    np.testing.assert_allclose(generalized_bias(plant, context), expected, rtol=1e-12, atol=1e-12)


def _f_r(platform, rd_des, r_des=None):
    context = platform.CreateDefaultContext()
    platform.get_state_input_port().FixValue(context, np.concatenate([Q, V]))
    platform.get_tau_q_input_port().FixValue(context, TAU_Q)
    platform.get_rd_des_input_port().FixValue(context, rd_des)
    if r_des is not None:
        platform.get_r_des_input_port().FixValue(context, r_des)
        platform.get_rdd_des_input_port().FixValue(context, [0.4])
    return float_values(platform.get_f_r_output_port().Eval(context))


def _forward_dynamics(robot, f_r):
    """vdot of the plant's own forward dynamics with (f_r, TAU_Q) applied."""
    plant = robot.float_plant
    context = plant.CreateDefaultContext()
    plant.SetPositionsAndVelocities(context, np.concatenate([Q, V]))
    plant.get_applied_generalized_force_input_port().FixValue(context, np.concatenate([f_r, TAU_Q]))
    return plant.EvalTimeDerivatives(context).get_generalized_velocity().CopyToVector()


@pytest.mark.parametrize("scalar", [float, AutoDiffXd])
def test_ideal_platform_gives_the_commanded_acceleration_despite_damping(damped_robot, scalar):
    config = IdealPlatformConfig(kp=30.0, kd=9.0)
    platform = IdealPlatform(damped_robot, config)
    if scalar is AutoDiffXd:
        platform = platform.ToAutoDiffXd()
    r_des, rd_des = np.array([0.5]), np.array([-0.3])
    vdot = _forward_dynamics(damped_robot, _f_r(platform, rd_des, r_des))
    a = 0.4 + config.kd * (rd_des - V[:1]) + config.kp * (r_des - Q[:1])
    np.testing.assert_allclose(vdot[:1], a, rtol=1e-12, atol=1e-10)


@pytest.mark.parametrize("scalar", [float, AutoDiffXd])
def test_lag_platform_gives_the_commanded_acceleration_despite_damping(damped_robot, scalar):
    platform = LagPlatform(damped_robot, LagPlatformConfig(bandwidth=7.0))
    if scalar is AutoDiffXd:
        platform = platform.ToAutoDiffXd()
    rd_des = np.array([1.3])
    vdot = _forward_dynamics(damped_robot, _f_r(platform, rd_des))
    np.testing.assert_allclose(vdot[:1], 7.0 * (rd_des - V[:1]), rtol=1e-12, atol=1e-10)


def test_two_contexts_evaluated_interleaved_give_each_ones_own_force(damped_robot):
    """The plant context is a cache entry of each Context, not shared between them."""
    platform = LagPlatform(damped_robot, LagPlatformConfig())
    states = [np.concatenate([Q, V]), np.concatenate([-Q, 2 * V])]
    contexts = []
    for state in states:
        context = platform.CreateDefaultContext()
        platform.get_state_input_port().FixValue(context, state)
        platform.get_tau_q_input_port().FixValue(context, TAU_Q)
        platform.get_rd_des_input_port().FixValue(context, [0.2])
        contexts.append(context)
    alone = [platform.get_f_r_output_port().Eval(c.Clone()) for c in contexts]
    for _ in range(2):
        for context, expected in zip(contexts, alone):
            np.testing.assert_array_equal(platform.get_f_r_output_port().Eval(context), expected)
    assert not np.allclose(alone[0], alone[1])
    # A new state input invalidates the cached plant context.
    platform.get_state_input_port().FixValue(contexts[0], states[1])
    np.testing.assert_array_equal(platform.get_f_r_output_port().Eval(contexts[0]), alone[1])


@pytest.mark.parametrize("kind", ["ideal", "lag"])
def test_the_pole_map_splits_on_a_damped_robot(damped_path, kind):
    """The tracking error splits off exactly (ideal), r_des is a zero mode (lag), and
    the parts make up every pole of A."""
    scenario = damped_arm.scenario(damped_path, kind)
    loop = build_closed_loop(scenario)
    report = closed_loop_poles(loop, loop.create_context())
    if kind == "ideal":
        kp, kd = scenario.platform.ideal.kp, scenario.platform.ideal.kd
        np.testing.assert_allclose(
            np.sort_complex(report.tracking), np.sort_complex(np.roots([1, kd, kp])), atol=1e-8
        )
    else:
        assert report.tracking.size == 0
    together = np.concatenate([report.tracking, report.structural, report.remaining])
    np.testing.assert_allclose(np.sort_complex(together), np.sort_complex(report.poles), atol=1e-7)
    assert np.all(np.isfinite(report.remaining)) and report.max_real < 0
