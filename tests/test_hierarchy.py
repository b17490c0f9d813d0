"""wbimp_drake.control.hierarchy: the strict task hierarchy's projectors."""

import numpy as np
import pytest

from wbimp_drake.control import impedance_law as law
from wbimp_drake.control import impedance_numerics as numerics
from wbimp_drake.control.hierarchy import hierarchy_torque, level_projectors, task_rows
from wbimp_drake.control.impedance import WholeBodyImpedanceController
from wbimp_drake.control.impedance_config import ImpedanceLawSetup
from wbimp_drake.control.nullspace import NullspaceState
from wbimp_drake.control.self_collision import pair_distances
from wbimp_drake.robot.model import RobotPlants
from wbimp_drake.scenario.loading import preset

from test_self_collision import HAND_AT_CHEST


def justin(chest_radius=None, hierarchy="strict"):
    scenario = preset("justin")
    nullspace = scenario.impedance.nullspace
    nullspace.self_collision.gain = 3000.0
    nullspace.hierarchy = hierarchy
    if chest_radius is not None:  # overlapping capsules: the pair is fully active
        nullspace.self_collision.capsules[2].radius = chest_radius
    robot_plants = RobotPlants(scenario.robot)
    return scenario, robot_plants, ImpedanceLawSetup.from_config(robot_plants.model, scenario.impedance)


def law_at(scenario, robot_plants, setup, q, qd):
    """(NullspaceState, J_task, Lambda, Mbar^-1) of the law at plant state (q, qd)."""
    plant = robot_plants.float_plant
    context = plant.CreateDefaultContext()
    plant.SetPositionsAndVelocities(context, np.concatenate([q, qd]))
    tcp = plant.GetFrameByName(robot_plants.model.tcp_frame)
    robot = law.evaluate_robot(plant, context, tcp, setup)
    nr, m_adm = setup.nr, np.array(scenario.admittance.mass)
    J_task = numerics.task_jacobian(robot.R_WT, robot.J, setup.axes, setup.rotation)
    M_qq_inv = numerics.upper_inverse(robot.M, nr)
    _, Lambda = numerics.task_space(J_task, m_adm, M_qq_inv, setup.regularization)
    state = NullspaceState(q[setup.independent], qd[setup.independent], 0.0,
                           np.zeros(setup.avoidance.arm.size), robot.points,
                           robot.point_jacobians, m_adm, M_qq_inv)
    return state, J_task, Lambda, np.linalg.inv(numerics.inertia_bar(robot.M, m_adm, nr))


def test_a_lower_task_accelerates_no_higher_tasks_coordinates():
    """J_j Mbar^-1 P_i tau = 0 for every level j above level i, for any tau."""
    scenario, robot_plants, setup = justin(chest_radius=0.2)
    q = np.array(HAND_AT_CHEST)
    state, J_task, Lambda, Mbar_inv = law_at(scenario, robot_plants, setup, q, np.zeros(q.size))
    tasks = setup.nullspace_tasks
    rows = [task_rows(task, state) for task in tasks]
    collision_rows, activations = rows[0]
    assert activations[0] == 1.0  # the hand-chest pair overlaps: fully active
    higher = [J_task]
    tau = np.random.default_rng(0).standard_normal((q.size - 1, 5)) * 50.0
    for level, P in enumerate(level_projectors(tasks, state, J_task, Lambda)):
        for J in higher:
            acceleration = J @ Mbar_inv @ P @ tau
            np.testing.assert_allclose(acceleration, 0.0, rtol=0, atol=1e-9)
        task_rows_of_level, weights = rows[level]
        higher.append(task_rows_of_level[weights == 1.0])
    assert sum(J.shape[0] for J in higher) == 6 + 1 + 3 + 0
    # Not a vacuous check: the TCP projector alone lets the torso's torque move
    # the collision distance.
    P_tcp = level_projectors(tasks, state, J_task, Lambda)[0]
    assert np.abs(collision_rows[:1] @ Mbar_inv @ P_tcp @ tau).max() > 1e-3


@pytest.mark.parametrize("steps", [40, 160])
def test_the_hierarchy_torque_is_continuous_where_a_pair_enters(steps):
    scenario, robot_plants, setup = justin()
    start, end = robot_plants.model.posture, np.array(HAND_AT_CHEST)
    qd = 0.3 * (end - start)
    task = setup.collision
    previous, jumps, largest_elsewhere = None, [], 0.0
    for s in np.linspace(0.0, 1.0, steps + 1):
        state, J_task, Lambda, _ = law_at(scenario, robot_plants, setup, start + s * (end - start), qd)
        tau = hierarchy_torque(setup.nullspace_tasks, state, J_task, Lambda)
        distance = pair_distances(task, state.points)[0]
        if previous is not None:
            jump = np.linalg.norm(tau - previous[0])
            if previous[1] >= task.activation > distance:
                jumps.append(jump)
            else:
                largest_elsewhere = max(largest_elsewhere, jump)
        previous = (tau, distance)
    assert len(jumps) == 1
    # The step into d_0 changes the torque no more than the steps outside it do.
    assert jumps[0] <= 2.0 * largest_elsewhere
    assert jumps[0] < 0.2 * (40 / steps) * 3000.0 * 0.1


def test_the_single_projection_stays_the_default_and_strict_differs_where_tasks_act():
    scenario, robot_plants, single = justin(hierarchy="single")
    assert not single.strict_hierarchy and justin()[2].strict_hierarchy
    q = np.array(HAND_AT_CHEST)
    q[4] += 0.1  # the torso impedance acts too, below the avoidance
    x = np.concatenate([q, np.zeros(q.size)])
    torques = {}
    for name, hierarchy in (("single", "single"), ("strict", "strict")):
        scenario.impedance.nullspace.hierarchy = hierarchy
        controller = WholeBodyImpedanceController(robot_plants, scenario.impedance, compiled=False)
        context = controller.CreateDefaultContext()
        controller.get_state_input_port().FixValue(context, x)
        controller.get_rdd_des_input_port().FixValue(context, np.zeros(3))
        controller.get_m_adm_input_port().FixValue(context, np.array(scenario.admittance.mass))
        torques[name] = controller.get_tau_q_output_port().Eval(context)
    assert np.abs(torques["single"] - torques["strict"]).max() > 1e-3


def test_compiled_hierarchy_equals_the_numpy_path():
    scenario, robot_plants, setup = justin()
    scenario.impedance.nullspace.hierarchy = "strict"
    x = np.concatenate([HAND_AT_CHEST, 0.1 * np.ones(len(HAND_AT_CHEST))])
    outputs = []
    for compiled in (False, True):
        controller = WholeBodyImpedanceController(robot_plants, scenario.impedance, compiled=compiled)
        context = controller.CreateDefaultContext()
        controller.get_state_input_port().FixValue(context, x)
        controller.get_rdd_des_input_port().FixValue(context, np.zeros(3))
        controller.get_m_adm_input_port().FixValue(context, np.array(scenario.admittance.mass))
        outputs.append(controller.get_tau_q_output_port().Eval(context))
    np.testing.assert_allclose(outputs[1], outputs[0], rtol=0, atol=1e-9)


def test_the_fast_path_equals_the_drake_loop_with_the_whole_stack():
    """The operator's hand pushes the TCP toward the torso with the strict hierarchy:
    both simulation paths agree to 1e-12 rad while the avoidance acts."""
    from wbimp_drake.analysis.clearance import clearance_of_run
    from wbimp_drake.loop.simulation import simulate
    from wbimp_drake.scenario.loading import load_scenario, shipped_scenario

    scenario = load_scenario(shipped_scenario("justin_self_collision.yaml"))
    scenario.impedance.nullspace.hierarchy = "strict"
    scenario.simulation.duration = 0.8  # past the closest approach (0.74 s)
    drake, fast = simulate(scenario, fast=False), simulate(scenario)
    assert (drake.path, fast.path) == ("drake", "fast")
    np.testing.assert_allclose(fast.q, drake.q, rtol=0, atol=1e-12)
    clearance = clearance_of_run(RobotPlants(scenario.robot), scenario.impedance, scenario.admittance.mass,
                                 fast.time, fast.q, fast.v)
    assert 0.0 < clearance.minimum < scenario.impedance.nullspace.self_collision.activation_distance
