"""Properties of the compensated loop over random mobile manipulators (issue 15.4).

The robots come from wbimp_drake/studies/random_robots.py (ranges in its docstring and
docs/robustness.md); hypothesis draws the numbers they are made from.
"""

import types

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from pydrake.systems.analysis import Simulator

from wbimp_drake.analysis.energy import analyze_run
from wbimp_drake.analysis.admittance_sweep import AdmittanceSweep
from wbimp_drake.analysis.polemap import max_real_exact, max_real_fast
from wbimp_drake.studies.robustness import random_robot_verdict, robot_tolerance
from wbimp_drake.loop.closed_loop import build_closed_loop
from wbimp_drake.control.loop_parts import nominal_tcp_pose
from wbimp_drake.robot.model import RobotPlants
from wbimp_drake.studies.random_robots import (
    MAX_JOINTS,
    MIN_JOINTS,
    UNIT_SIZE,
    RandomRobot,
    draw_robot,
    robot_from_unit,
)
from wbimp_drake.scenario.schema import Scenario

unit_numbers = st.lists(st.floats(0.0, 1.0, exclude_max=True), min_size=UNIT_SIZE, max_size=UNIT_SIZE)
robots = st.builds(robot_from_unit, st.integers(MIN_JOINTS, MAX_JOINTS), unit_numbers)


def scenario_of(robot, directory):
    path = directory / "robot.urdf"
    path.write_text(robot.urdf())
    return robot.apply_to(Scenario(), path)


def examples(least):
    """``least`` examples under the default profile (40), ten times as many under
    ``thorough`` (400; HYPOTHESIS_PROFILE)."""
    return settings(max_examples=least * max(1, settings().max_examples // 40), deadline=None)


@examples(200)
@given(robot=robots)
def test_the_compensated_loop_of_any_random_robot_is_stable(robot, tmp_path_factory):
    scenario = scenario_of(robot, tmp_path_factory.mktemp("robot"))
    verdict = random_robot_verdict(scenario)
    assert verdict["max_real_compensated"] <= verdict["tolerance"], verdict


@examples(15)
@given(robot=robots, points=st.lists(st.floats(0.0, 1.0), min_size=4, max_size=4))
def test_the_fast_pole_map_equals_linearize_per_point(robot, points, tmp_path_factory):
    sweep = AdmittanceSweep(scenario_of(robot, tmp_path_factory.mktemp("robot")))
    m_values = np.sort(np.exp(np.log(0.5) + np.log(200.0) * np.array(points[:2])))
    d_values = np.sort(np.exp(np.log(1.0) + np.log(200.0) * np.array(points[2:])))
    for compensation in (False, True):
        fast, _ = max_real_fast(sweep, m_values, d_values, compensation)
        exact, _ = max_real_exact(sweep, m_values, d_values, compensation)
        scale = max(1.0, np.abs(sweep.linearize_at(m_values[0], d_values[0], compensation)).max())
        np.testing.assert_allclose(fast, exact, rtol=0, atol=1e-9 * scale)


def simulate_from(loop, context, initial, duration=2.0, samples=201):
    """(time, plant states, admittance states) from ``initial`` (the Diagram's state)."""
    context.SetContinuousState(initial)
    simulator = Simulator(loop.diagram, context)
    simulator.get_mutable_integrator().set_target_accuracy(1e-9)
    simulator.Initialize()
    layout = loop.state_layout(context)
    times, states = np.linspace(0.0, duration, samples), []
    for t in times:
        simulator.AdvanceTo(t)
        states.append(context.get_continuous_state_vector().CopyToVector())
    return times, np.array(states), layout


# One 2 s simulation at accuracy 1e-9 costs about a minute on 2 cores: one example here,
# ten under HYPOTHESIS_PROFILE=thorough (scripts/random_robots.py runs the many).
@examples(1)
@given(robot=robots, seed=st.integers(0, 2**32 - 1))
def test_the_storage_function_never_increases_without_external_force(robot, seed, tmp_path_factory):
    scenario = scenario_of(robot, tmp_path_factory.mktemp("robot"))
    loop = build_closed_loop(scenario)
    context = loop.create_context()
    layout = loop.state_layout(context)
    rng = np.random.default_rng(seed)
    x = context.get_continuous_state_vector().CopyToVector()
    nr = layout.num_base
    x[layout.q[nr:]] += rng.uniform(-0.3, 0.3, layout.q.size - nr)
    x[layout.v[nr:]] = rng.uniform(-0.5, 0.5, layout.v.size - nr)
    # The ideal platform tracks exactly from zero tracking error: rd = rd_des.
    base_velocity = rng.uniform(-0.2, 0.2, nr)
    x[layout.v[:nr]] = x[layout.rd_des] = base_velocity
    times, states, layout = simulate_from(loop, context, x)
    pose = nominal_tcp_pose(loop.systems.robot_plants)
    log = types.SimpleNamespace(
        time=times, q=states[:, layout.q], v=states[:, layout.v], rd_des=states[:, layout.rd_des],
        tcp_des=np.tile(pose, (times.size, 1)), push_force=np.zeros((times.size, 3)))
    V = analyze_run(scenario, log, RobotPlants(scenario.robot)).storage
    rise = np.max(V - np.minimum.accumulate(V))
    assert V[0] > 0
    assert rise <= 1e-6 * V[0] + 1e-9, (rise, V[0])


def test_the_robot_is_what_its_numbers_say(tmp_path):
    robot = robot_from_unit(3, np.full(UNIT_SIZE, 0.5))
    assert isinstance(robot, RandomRobot) and len(robot.links) == 3
    plants = RobotPlants(scenario_of(robot, tmp_path).robot)
    assert plants.model.num_base == 3 and plants.model.num_upper == 3
    mass = plants.float_plant.CalcTotalMass(plants.float_plant.CreateDefaultContext())
    np.testing.assert_allclose(mass, robot.base_mass + sum(link.mass for link in robot.links), rtol=1e-12)
    np.testing.assert_allclose(robot.links[0].mass, np.sqrt(0.1 * 20.0), rtol=1e-12)  # log midpoint
    assert draw_robot(np.random.default_rng(3)) == draw_robot(np.random.default_rng(3))
    with pytest.raises(ValueError, match="num_joints must be 2-7"):
        robot_from_unit(8, np.zeros(UNIT_SIZE))


def test_without_compensation_some_random_robots_are_unstable(tmp_path):
    """The property above can fail: the same check finds unstable uncompensated loops."""
    rng = np.random.default_rng(1)
    verdicts = [random_robot_verdict(scenario_of(draw_robot(rng), tmp_path)) for _ in range(20)]
    unstable = [v for v in verdicts if v["max_real_uncompensated"] > v["tolerance"]]
    assert len(unstable) >= 2
    assert all(v["max_real_compensated"] <= v["tolerance"] for v in verdicts)
    assert robot_tolerance(np.eye(3) * 1e6) == pytest.approx(1e-3)
