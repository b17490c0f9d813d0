"""wbimp_drake.control.self_collision: capsule distances, the avoidance torque, its
continuity at the activation distance and its derivatives."""

import numba
import numpy as np
import pytest

from pydrake.autodiffutils import AutoDiffXd, ExtractGradient, ExtractValue, InitializeAutoDiff

from wbimp_drake.analysis.stability import closed_loop_poles, linearize
from wbimp_drake.common.errors import ConfigError
from wbimp_drake.control import impedance_law as law
from wbimp_drake.control.impedance import WholeBodyImpedanceController
from wbimp_drake.control.impedance_config import ImpedanceLawSetup
from wbimp_drake.control.nullspace import NullspaceState
from wbimp_drake.control.self_collision import (
    BODY_NAME_WIDTH,
    NO_COLLISION,
    CapsuleConfig,
    SelfCollisionAvoidance,
    SelfCollisionConfig,
    add_collision_torque,
    body_names,
    collision_potential,
    distance_gradient,
    jacobians_over_independent,
    normal_inertia,
    pair_distances,
    pair_geometry,
)
from wbimp_drake.loop.closed_loop import build_closed_loop
from wbimp_drake.robot.model import RobotPlants
from wbimp_drake.scenario.loading import preset

# Justin with the right hand 5 cm from the chest (arm joints moved from the nominal).
HAND_AT_CHEST = [0.0, 0.0, 0.0, 0.0, -0.3, 0.8, -0.4978, -0.2525, -1.7551, 2.2052, -1.9928,
                 -1.4031, -0.5098, 1.6322]


def two_capsules(radii=(0.0, 0.0)):
    return SelfCollisionAvoidance(body_names(["a", "b"]), np.zeros((4, 3)), np.array(radii, dtype=float),
                                  np.array([0]), np.array([1]), 1.0, 0.1, 0.7)


def segments(rng, kind):
    p1, q1, p2, q2 = rng.uniform(-1, 1, (4, 3))
    if kind == "parallel":
        q2 = p2 + 0.7 * (q1 - p1)
    elif kind == "sphere":
        q2 = p2
    elif kind == "spheres":
        q1, q2 = p1, p2
    elif kind == "crossing":  # the second segment through the first's midpoint
        q2 = 2 * (p1 + q1) / 2 - p2
    return np.array([p1, q1, p2, q2])


@pytest.mark.parametrize("kind", ["general", "parallel", "sphere", "spheres", "crossing"])
@pytest.mark.parametrize("seed", range(4))
def test_segment_distance_is_the_minimum_over_densely_sampled_segments(kind, seed):
    points = segments(np.random.default_rng(seed), kind)
    task = two_capsules()
    distance = pair_distances(task, points)[0]
    n = 1201
    grid = np.linspace(0.0, 1.0, n)[:, None]
    on_first = points[0] + grid * (points[1] - points[0])
    on_second = points[2] + grid * (points[3] - points[2])
    sampled = np.linalg.norm(on_first[:, None] - on_second[None], axis=2).min()
    resolution = (np.linalg.norm(points[1] - points[0]) + np.linalg.norm(points[3] - points[2])) / (n - 1)
    assert distance <= sampled + 1e-12
    assert sampled - distance <= resolution
    # The closest points are on their segments and at that distance.
    d, s, t, between = pair_geometry(task, points, 0)
    assert 0.0 <= s <= 1.0 and 0.0 <= t <= 1.0
    np.testing.assert_allclose(np.linalg.norm(between), distance, rtol=0, atol=1e-12)


def test_radii_are_subtracted_and_overlap_is_negative():
    points = np.array([[0, 0, 0], [1, 0, 0], [0.5, 0.3, -1], [0.5, 0.3, 1]], dtype=float)
    np.testing.assert_allclose(pair_distances(two_capsules((0.1, 0.05)), points), [0.15], atol=1e-15)
    np.testing.assert_allclose(pair_distances(two_capsules((0.2, 0.2)), points), [-0.1], atol=1e-15)


def test_compiled_distance_equals_the_numpy_path():
    compiled = numba.njit(pair_distances)
    for seed, kind in enumerate(["general", "parallel", "sphere", "spheres", "crossing"]):
        points = segments(np.random.default_rng(10 + seed), kind)
        assert compiled(two_capsules((0.1, 0.2)), points)[0] == pytest.approx(
            pair_distances(two_capsules((0.1, 0.2)), points)[0], abs=1e-15)


@pytest.fixture(scope="module")
def justin():
    scenario = preset("justin")
    scenario.impedance.nullspace.self_collision.gain = 3000.0
    robot_plants = RobotPlants(scenario.robot)
    setup = ImpedanceLawSetup.from_config(robot_plants.model, scenario.impedance)
    return scenario, robot_plants, setup


def state_at(justin, q, qd):
    """The NullspaceState of the law at plant positions q, velocities qd."""
    scenario, robot_plants, setup = justin
    plant = robot_plants.float_plant
    context = plant.CreateDefaultContext()
    plant.SetPositionsAndVelocities(context, np.concatenate([q, qd]))
    robot = law.evaluate_robot(plant, context, plant.GetFrameByName(robot_plants.model.tcp_frame), setup)
    independent, nr = setup.independent, setup.nr
    M_qq_inv = np.linalg.inv(robot.M[nr:, nr:])
    return NullspaceState(q[independent], qd[independent], 0.0, np.zeros(0), robot.points,
                          robot.point_jacobians, np.array(scenario.admittance.mass), M_qq_inv)


def test_the_distance_gradient_is_the_finite_difference_of_the_distance(justin):
    _, robot_plants, setup = justin
    q = np.array(HAND_AT_CHEST)
    state = state_at(justin, q, np.zeros(q.size))
    task, S = setup.collision, setup.S
    for pair in range(task.first.size):
        d, s, t, between = pair_geometry(task, state.points, pair)
        g = distance_gradient(task, state.point_jacobians, pair, s, t, between / np.linalg.norm(between))
        step = 1e-6
        numeric = np.zeros(S.shape[1])
        for k in range(S.shape[1]):
            shifted = [state_at(justin, q + sign * step * S[:, k], np.zeros(q.size)).points
                       for sign in (1.0, -1.0)]
            numeric[k] = (pair_distances(task, shifted[0])[pair]
                          - pair_distances(task, shifted[1])[pair]) / (2 * step)
        np.testing.assert_allclose(g, numeric, rtol=0, atol=1e-7)


@pytest.mark.parametrize("steps", [40, 160])
def test_the_torque_is_continuous_where_a_pair_enters_the_activation_distance(justin, steps):
    """Along a path from the nominal posture (hand 0.33 m from the chest) to
    HAND_AT_CHEST (0.05 m), with joint velocities: the step that crosses d_0 changes
    the torque by no more than |g| (sqrt(2 k dV) + d_n |d'| (d_0 - d) / d_0), dV the
    step's change in the potential, which vanishes with the step."""
    _, robot_plants, setup = justin
    task = setup.collision
    start, end = robot_plants.model.posture, np.array(HAND_AT_CHEST)
    qd = 0.3 * (end - start)
    previous = None
    crossings = 0
    for s in np.linspace(0.0, 1.0, steps + 1):
        state = state_at(justin, start + s * (end - start), qd)
        tau = add_collision_torque(task, state, np.zeros(state.y.size))
        distance = pair_distances(task, state.points)[0]
        potential = collision_potential(task._replace(first=task.first[:1], second=task.second[:1]),
                                        state.points)
        if previous is not None and previous[1] >= task.activation > distance:
            crossings += 1
            d, s_, t_, between = pair_geometry(task, state.points, 0)
            g = distance_gradient(task, state.point_jacobians, 0, s_, t_, between / np.linalg.norm(between))
            damping = 2 * task.damping_ratio * np.sqrt(
                task.gain * normal_inertia(g, state.m_adm, state.M_qq_inv))
            bound = np.linalg.norm(g) * (np.sqrt(2 * task.gain * (potential - previous[2]))
                                         + damping * abs(g @ state.yd) * (task.activation - d)
                                         / task.activation)
            jump = np.linalg.norm(tau - previous[0])
            assert 0 < jump <= bound * (1 + 1e-9)
            assert jump < 0.1 * np.linalg.norm(g) * task.gain * task.activation * 40 / steps
        previous = (tau, distance, potential)
    assert crossings == 1


def test_inactive_pairs_add_nothing_and_the_task_is_off_at_gain_zero(justin):
    _, robot_plants, setup = justin
    q = robot_plants.model.posture
    state = state_at(justin, q, np.ones(q.size))
    assert (pair_distances(setup.collision, state.points) > setup.collision.activation).all()
    np.testing.assert_array_equal(add_collision_torque(setup.collision, state, np.zeros(13)), 0.0)
    near = state_at(justin, np.array(HAND_AT_CHEST), np.zeros(q.size))
    assert np.abs(add_collision_torque(setup.collision, near, np.zeros(13))).max() > 1.0
    off = setup.collision._replace(gain=0.0)
    np.testing.assert_array_equal(add_collision_torque(off, near, np.zeros(13)), 0.0)


def test_autodiff_derivatives_of_the_controller_equal_finite_differences(justin):
    """Scalar conversion with the avoidance acting: d tau_q / d x by AutoDiffXd
    equals central differences of the float path at zero velocity (where Linearize
    evaluates it: the damping coefficients are taken at their values, so their own
    derivatives, which multiply the velocities, are not carried)."""
    scenario, robot_plants, _ = justin
    controller = WholeBodyImpedanceController(robot_plants, scenario.impedance, compiled=False)
    x = np.concatenate([HAND_AT_CHEST, np.zeros(len(HAND_AT_CHEST))])

    def tau_q(system, state, scalar=float):
        context = system.CreateDefaultContext()
        system.get_state_input_port().FixValue(context, state)
        system.get_rdd_des_input_port().FixValue(context, np.zeros(3, dtype=scalar))
        system.get_m_adm_input_port().FixValue(
            context, np.array(scenario.admittance.mass, dtype=float).astype(scalar))
        return system.get_tau_q_output_port().Eval(context)

    assert np.abs(add_collision_torque(justin[2].collision, state_at(
        justin, x[:14], x[14:]), np.zeros(13))).max() > 1.0  # the avoidance acts here
    autodiff = tau_q(controller.ToAutoDiffXd(), InitializeAutoDiff(x).ravel(), AutoDiffXd)
    np.testing.assert_allclose(ExtractValue(autodiff).ravel(), tau_q(controller, x), rtol=0, atol=1e-9)
    gradient = ExtractGradient(autodiff)
    step = 1e-6
    for k in (4, 8, 11, 16, 22):  # torso pitch, arm positions, velocities
        e = np.zeros(x.size)
        e[k] = step
        numeric = (tau_q(controller, x + e) - tau_q(controller, x - e)) / (2 * step)
        np.testing.assert_allclose(gradient[:, k], numeric, rtol=1e-5, atol=1e-4)


def test_the_loop_linearizes_at_rest_with_the_avoidance_inactive():
    scenario = preset("justin")
    scenario.impedance.nullspace.self_collision.gain = 3000.0
    loop = build_closed_loop(scenario)
    context = loop.create_context()
    setup = ImpedanceLawSetup.from_config(RobotPlants(scenario.robot).model, scenario.impedance)
    points, _ = law.collision_points(loop.plant, loop.plant.GetMyContextFromRoot(context),
                                     setup.collision)
    assert pair_distances(setup.collision, points).min() > setup.collision.activation
    assert closed_loop_poles(loop, context).verdict == "stable"


def test_the_loop_linearizes_where_the_avoidance_acts():
    """With the hand 5 cm from the chest (not a rest state: the base and the torso
    back away in the null space until every pair is beyond d_0), Linearize's A
    equals central differences of the loop's time derivatives in the positions."""
    scenario = preset("justin")
    scenario.impedance.nullspace.self_collision.gain = 3000.0
    scenario.robot.posture = list(HAND_AT_CHEST)
    loop = build_closed_loop(scenario)
    context = loop.diagram.CreateDefaultContext()
    loop.plant.SetPositions(loop.plant.GetMyMutableContextFromRoot(context), HAND_AT_CHEST)
    setup = ImpedanceLawSetup.from_config(RobotPlants(scenario.robot).model, scenario.impedance)
    points, _ = law.collision_points(loop.plant, loop.plant.GetMyContextFromRoot(context),
                                     setup.collision)
    assert pair_distances(setup.collision, points).min() < setup.collision.activation
    A = linearize(loop, context, tolerance=np.inf)
    x0 = context.get_continuous_state_vector().CopyToVector()
    positions = loop.state_layout(context).q
    step = 1e-6
    for k in (4, 5, 8, 10, 12):  # torso pitch and arm positions of the plant
        column = positions[k]
        shifted = []
        for sign in (1.0, -1.0):
            x = x0.copy()
            x[column] += sign * step
            context.SetContinuousState(x)
            shifted.append(loop.diagram.EvalTimeDerivatives(context).CopyToVector())
        np.testing.assert_allclose(A[:, column], (shifted[0] - shifted[1]) / (2 * step),
                                   rtol=1e-5, atol=1e-3)


def test_jacobians_over_independent_are_the_plant_ones_times_s():
    S = np.array([[1.0, 0.0], [0.0, 1.0], [0.0, -1.0]])
    J = np.arange(6.0 * 3).reshape(6, 3)
    np.testing.assert_array_equal(jacobians_over_independent(J, S), J @ S)
    assert jacobians_over_independent(np.zeros((0, 0)), S).shape == (0, 2)


@pytest.mark.parametrize("change, message", [
    (lambda c: setattr(c.capsules[0], "radius", -1.0), r"capsules\[0\]\.radius"),
    (lambda c: setattr(c, "pairs", [["hand", "hand"]]), r"pairs\[0\]"),
    (lambda c: setattr(c, "pairs", [["hand", "elbow"]]), r"pairs\[0\]"),
    (lambda c: setattr(c.capsules[1], "name", "hand"), r"capsules\[1\]\.name"),
    (lambda c: setattr(c, "activation_distance", 0.0), "activation_distance"),
    (lambda c: setattr(c, "gain", -1.0), "self_collision.gain"),
])
def test_bad_settings_name_the_field(change, message):
    config = SelfCollisionConfig(
        capsules=[CapsuleConfig("hand", "palm", [0, 0, 0], [0, 0, 0.1], 0.05),
                  CapsuleConfig("chest", "torso", [0, 0, 0], [0, 0, 0], 0.1)],
        pairs=[["hand", "chest"]], gain=100.0)
    config.validate()
    change(config)
    with pytest.raises(ConfigError, match=message):
        config.validate()


def test_a_capsule_on_a_welded_or_unknown_body_is_named():
    scenario = preset("justin")
    robot_plants = RobotPlants(scenario.robot)
    for c, body in ((0, "right_palm"), (2, "no_such_body")):
        scenario = preset("justin")
        scenario.impedance.nullspace.self_collision.capsules[c].body = body
        with pytest.raises(ConfigError, match=rf"capsules\[{c}\]\.body: '{body}'"):
            WholeBodyImpedanceController(robot_plants, scenario.impedance)


def test_the_task_has_one_numba_type_for_any_count_of_capsules():
    """numba types the law kernels by their arguments: a task whose type held the
    count of capsules compiled the kernels once more for each robot."""
    justin, linear = preset("justin"), preset("linear3dof")
    tasks = [SelfCollisionAvoidance.from_config(RobotPlants(s.robot).model, s.impedance.nullspace)
             for s in (justin, linear)]
    assert list(tasks[0].bodies) == [c.body for c in justin.impedance.nullspace.self_collision.capsules]
    assert tasks[0].bodies.size >= 3 and tasks[1].bodies.size == 0
    assert numba.typeof(tasks[0]) == numba.typeof(tasks[1]) == numba.typeof(NO_COLLISION)


def test_a_body_name_longer_than_the_array_holds_is_named():
    assert list(body_names(["b" * BODY_NAME_WIDTH])) == ["b" * BODY_NAME_WIDTH]
    with pytest.raises(ConfigError, match=rf"capsules\[1\]\.body must be at most {BODY_NAME_WIDTH} "):
        body_names(["a", "b" * (BODY_NAME_WIDTH + 1)])
