"""The pure functions of control/impedance_law.py and impedance_numerics.py, each
against a hand derivation or an independent computation, and the controller against
the functions composed by hand."""

import copy
import typing

import numpy as np
import pytest

from pydrake.autodiffutils import ExtractGradient, ExtractValue, InitializeAutoDiff
from pydrake.common.eigen_geometry import AngleAxis, Quaternion
from pydrake.math import RotationMatrix
from pydrake.systems.framework import DiagramBuilder, LeafSystem
from pydrake.systems.primitives import ConstantVectorSource

import planar_arm
from cholesky_damping import cholesky_route_damping
from impedance_at_state import LawAtState
from wbimp_drake.common.scalars import determinant, saturate
from wbimp_drake.control import impedance_law as law
from wbimp_drake.control import impedance_numerics as numerics
from wbimp_drake.control import manipulability as measure
from wbimp_drake.control.impedance import WholeBodyImpedanceController
from wbimp_drake.control.impedance_config import ImpedanceConfig, ImpedanceLawSetup
from wbimp_drake.control.impedance_numerics import CompensationScales
from wbimp_drake.control.nullspace import (
    NullspaceState,
    SingularityAvoidance,
    TorsoTask,
    tasks_torque,
)
from wbimp_drake.robot.model import RobotPlants
from wbimp_drake.scenario.loading import preset


def random_quaternion(rng):
    q = rng.standard_normal(4)
    return q / np.linalg.norm(q)


def random_spd(rng, n):
    B = rng.standard_normal((n, n))
    return B @ B.T / n + 0.5 * np.eye(n)


def turned(quaternion, axis, angle):
    """quaternion * (rotation by angle about axis, in the rotated frame)."""
    R = RotationMatrix(Quaternion(quaternion)).multiply(RotationMatrix(AngleAxis(angle, axis)))
    q = R.ToQuaternion()
    return np.array([q.w(), q.x(), q.y(), q.z()])


@pytest.fixture(scope="module")
def justin():
    scenario = preset("justin")
    return scenario, RobotPlants(scenario.robot)


# --- the TCP task ----------------------------------------------------------------------


@pytest.mark.parametrize("angle", [0.3, 2.0, -2.9, 3.5])
def test_rotation_error_is_half_the_angle_about_the_axis(angle):
    axis = np.array([1.0, -2.0, 0.5]) / np.linalg.norm([1.0, -2.0, 0.5])
    rng = np.random.default_rng(0)
    q_des = random_quaternion(rng)
    q = turned(q_des, axis, angle)  # R = R_des R(axis, angle)
    eta, eps = numerics.rotation_error(q, q_des)
    sign = 1.0 if np.cos(angle / 2) >= 0 else -1.0
    assert eta == pytest.approx(abs(np.cos(angle / 2)), abs=1e-14)
    np.testing.assert_allclose(eps, sign * np.sin(angle / 2) * axis, atol=1e-14)
    # -q is the same rotation, and q_des need not be normalized: the same (eta, eps).
    eta_flipped, eps_flipped = numerics.rotation_error(-q, 2.0 * q_des)
    assert eta_flipped == pytest.approx(eta, abs=1e-14)
    np.testing.assert_allclose(eps_flipped, eps, atol=1e-14)


def test_task_jacobian_rows_by_hand():
    rng = np.random.default_rng(1)
    J = rng.standard_normal((6, 7))
    R = RotationMatrix(Quaternion(random_quaternion(rng))).matrix()
    np.testing.assert_array_equal(numerics.task_jacobian(R, J, np.array([0, 2]), False), J[[3, 5]])
    full = numerics.task_jacobian(R, J, np.array([0, 1, 2]), True)
    np.testing.assert_allclose(full[:3], J[3:], rtol=1e-15)
    np.testing.assert_allclose(full[3:], R.T @ J[:3], rtol=1e-14)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_spring_force_is_the_gradient_of_its_potential(seed):
    """With J_task = I, -tau is dV/dp (translation) and dV/dtheta about the TCP's own
    axes (rotation), by central differences of V_imp."""
    rng = np.random.default_rng(seed)
    axes = np.array([0, 1, 2])
    stiffness = rng.uniform(10.0, 1000.0, 6)
    pose_des = np.concatenate([rng.standard_normal(3), random_quaternion(rng)])
    p, q = rng.standard_normal(3), random_quaternion(rng)
    tau, _ = numerics.spring(p, q, np.eye(6), pose_des, stiffness, axes, True)
    step, gradient = 1e-6, np.zeros(6)
    for i in range(3):
        e = np.eye(3)[i] * step
        gradient[i] = (numerics.spring(p + e, q, np.eye(6), pose_des, stiffness, axes, True)[1]
                       - numerics.spring(p - e, q, np.eye(6), pose_des, stiffness, axes, True)[1]) / (2 * step)
        energy = [numerics.spring(p, turned(q, np.eye(3)[i], s * step), np.eye(6), pose_des,
                             stiffness, axes, True)[1] for s in (1.0, -1.0)]
        gradient[3 + i] = (energy[0] - energy[1]) / (2 * step)
    assert np.abs(tau).max() > 1.0
    np.testing.assert_allclose(-tau, gradient, rtol=1e-6, atol=1e-6)


def test_potential_by_hand_for_translation_only():
    pose_des = np.array([1.0, 2.0, 3.0, 1.0, 0.0, 0.0, 0.0])
    p = np.array([1.5, 1.0, 3.25])
    J_task = np.arange(6.0).reshape(2, 3)
    tau, energy = numerics.spring(p, np.array([1.0, 0, 0, 0]), J_task, pose_des, np.array([2.0, 4.0]),
                             np.array([0, 2]), False)
    assert energy == pytest.approx(0.5 * 2.0 * 0.25 + 0.5 * 4.0 * 0.0625, rel=1e-15)
    np.testing.assert_allclose(tau, -J_task.T @ [2.0 * 0.5, 4.0 * 0.25], rtol=1e-15)


# --- Mbar, the task space, the damping -------------------------------------------------


def test_inertia_bar_and_its_solve():
    rng = np.random.default_rng(2)
    M, m_adm = random_spd(rng, 7), np.array([7.5, 7.5, 2.5])
    Mbar = numerics.inertia_bar(M, m_adm, 3)
    expected = np.zeros((7, 7))
    expected[:3, :3], expected[3:, 3:] = np.diag(m_adm), M[3:, 3:]
    np.testing.assert_array_equal(Mbar, expected)
    M_qq_inv = numerics.upper_inverse(M, 3)
    b, B = rng.standard_normal(7), rng.standard_normal((7, 4))
    np.testing.assert_allclose(numerics.solve_inertia_bar(m_adm, M_qq_inv, b), np.linalg.solve(Mbar, b),
                               rtol=1e-12)
    np.testing.assert_allclose(numerics.solve_inertia_bar_columns(m_adm, M_qq_inv, B),
                               np.linalg.solve(Mbar, B), rtol=1e-12)


def test_task_space_is_exact_away_from_singularities_and_bounded_near_them():
    rng = np.random.default_rng(3)
    M, m_adm = random_spd(rng, 7), np.array([2.0, 3.0, 1.0])
    M_qq_inv = numerics.upper_inverse(M, 3)
    Mbar = numerics.inertia_bar(M, m_adm, 3)
    J = rng.standard_normal((3, 7))
    inner, Lambda = numerics.task_space(J, m_adm, M_qq_inv, numerics.TASK_INERTIA_REGULARIZATION)
    np.testing.assert_allclose(inner, J @ np.linalg.solve(Mbar, J.T), rtol=1e-12)
    np.testing.assert_allclose(Lambda, np.linalg.inv(inner), rtol=1e-10)
    singular = J.copy()
    singular[2] = singular[1]  # rank 2
    inner, Lambda = numerics.task_space(singular, m_adm, M_qq_inv, numerics.TASK_INERTIA_REGULARIZATION)
    assert np.linalg.eigvalsh(inner).min() == pytest.approx(numerics.TASK_INERTIA_REGULARIZATION, rel=1e-6)
    assert np.isfinite(Lambda).all()


def test_double_diagonalization_damping_against_the_cholesky_route():
    rng = np.random.default_rng(4)
    M, m_adm = random_spd(rng, 7), np.array([2.0, 3.0, 1.0])
    J, stiffness, joint = rng.standard_normal((3, 7)), np.array([1000.0, 500.0, 100.0]), np.ones(4)
    inner, Lambda = numerics.task_space(J, m_adm, numerics.upper_inverse(M, 3),
                                  numerics.TASK_INERTIA_REGULARIZATION)
    D = numerics.damping_matrix(joint, J, inner, stiffness, 0.7, 3, True)
    D_x = cholesky_route_damping(Lambda, np.diag(stiffness), 0.7)
    np.testing.assert_allclose(D, J[:, 3:].T @ D_x @ J[:, 3:] + np.eye(4), rtol=1e-10)
    np.testing.assert_array_equal(numerics.damping_matrix(joint, J, None, stiffness, 0.7, 3, False),
                                  np.eye(4))


def test_projected_torque_does_not_accelerate_the_task():
    rng = np.random.default_rng(5)
    M, m_adm = random_spd(rng, 9), np.array([2.0, 3.0, 1.0])
    M_qq_inv = numerics.upper_inverse(M, 3)
    J, tau0 = rng.standard_normal((4, 9)), rng.standard_normal(9)
    _, Lambda = numerics.task_space(J, m_adm, M_qq_inv, numerics.TASK_INERTIA_REGULARIZATION)
    tau_n = numerics.project_nullspace(tau0, J, Lambda, m_adm, M_qq_inv)
    Mbar = numerics.inertia_bar(M, m_adm, 3)
    assert np.linalg.norm(J @ np.linalg.solve(Mbar, tau0)) > 0.1
    np.testing.assert_allclose(J @ np.linalg.solve(Mbar, tau_n), 0.0, atol=1e-12)


def test_torso_and_manipulability_torques_by_hand():
    y, yd, posture = np.array([0, 0.2, -0.1, 0.4]), np.array([0, 1.0, 2.0, 3.0]), np.zeros(4)
    torso = TorsoTask(np.array([1, 2]), np.array([50.0, 40.0]), np.array([5.0, 4.0]), posture)
    avoidance = SingularityAvoidance(np.array([3]), np.array([3]), 1000.0, 0.2)
    state = NullspaceState(y, yd, 0.0, np.zeros(1))
    expected = [0.0, -50 * 0.2 - 5.0, 40 * 0.1 - 8.0, 0.0]
    np.testing.assert_allclose(tasks_torque((torso, avoidance), state), expected, rtol=1e-15)
    tau0 = tasks_torque((torso, avoidance), state._replace(shortfall=0.01, gradient=np.array([0.5])))
    np.testing.assert_allclose(tau0[:3], expected[:3], rtol=1e-15)
    assert tau0[3] == pytest.approx(5.0, rel=1e-15)
    assert not tasks_torque((), state).any()


# --- the plant evaluations -------------------------------------------------------------


def test_coriolis_split_and_gravity_match_lagrange(arm_robot):
    """C_qr rd and g_q against the symbolic model of tests/planar_arm.py, with the
    step's plant context left as it was."""
    setup = ImpedanceLawSetup.from_config(arm_robot.model, ImpedanceConfig())
    plant = arm_robot.float_plant
    q, v = np.array([0.3, -0.2, 0.7, 0.4, -0.5]), np.array([0.5, 1.0, -1.5, 1.0, 1.4])
    x = np.concatenate([q, v])
    context, without_base = plant.CreateDefaultContext(), plant.CreateDefaultContext()
    plant.SetPositionsAndVelocities(context, x)
    plant.SetPositionsAndVelocities(without_base, law.state_without_base_velocity(x, 5, 3))
    coupling, gravity = law.coupling_and_gravity(plant, context, without_base, setup)
    v_arm_only = np.concatenate([np.zeros(3), v[3:]])
    expected = planar_arm.coriolis(q, v)[3:] - planar_arm.coriolis(q, v_arm_only)[3:]
    assert np.abs(expected).max() > 0.05
    np.testing.assert_allclose(coupling, expected, atol=1e-12)
    np.testing.assert_allclose(gravity, planar_arm.gravity(q)[3:], atol=1e-12)
    np.testing.assert_array_equal(plant.GetPositionsAndVelocities(context), x)


def _manipulability_at(robot_plants, setup, q):
    plant = robot_plants.float_plant
    context = plant.CreateDefaultContext()
    plant.SetPositions(context, q)
    J = law.plant_tcp_jacobian(plant, context, plant.GetFrameByName(robot_plants.model.tcp_frame))
    return measure.manipulability(J @ setup.S, setup.avoidance.arm)


def test_manipulability_gradient_against_autodiff_and_a_fine_difference(justin):
    scenario, plants = justin
    setup = ImpedanceLawSetup.from_config(plants.model, scenario.impedance)
    rng = np.random.default_rng(6)
    q = plants.model.posture + 0.05 * rng.standard_normal(plants.model.num_positions)
    plant, scratch = plants.float_plant, plants.float_plant.CreateDefaultContext()
    tcp = plant.GetFrameByName(plants.model.tcp_frame)
    gradient = law.manipulability_gradient(plant, scratch, q, tcp, setup)
    # Exact derivatives: the AutoDiffXd plant, determinant and all.
    ad_plant = plants.autodiff_plant
    ad_context = ad_plant.CreateDefaultContext()
    ad_plant.SetPositions(ad_context, InitializeAutoDiff(q).ravel())
    J = law.plant_tcp_jacobian(ad_plant, ad_context, ad_plant.GetFrameByName(plants.model.tcp_frame))
    m = measure.manipulability(J @ setup.S, setup.avoidance.arm)
    exact = m.derivatives()[setup.avoidance.arm_columns]
    assert np.abs(exact).max() > 0.01
    np.testing.assert_allclose(gradient, exact, rtol=0, atol=1e-8)
    # A fourth-order central difference with a larger step.
    h, fine = 1e-3, []
    for column in setup.avoidance.arm_columns:
        e = np.eye(q.size)[column] * h
        values = [_manipulability_at(plants, setup, q + k * e) for k in (-2, -1, 1, 2)]
        fine.append((values[0] - 8 * values[1] + 8 * values[2] - values[3]) / (12 * h))
    np.testing.assert_allclose(gradient, fine, rtol=0, atol=1e-8)


def test_determinant_of_autodiff_matches_numpy():
    rng = np.random.default_rng(7)
    A = random_spd(rng, 5)
    ad = determinant(InitializeAutoDiff(A.reshape(-1)).reshape(5, 5))
    assert ad.value() == pytest.approx(np.linalg.det(A), rel=1e-13)
    # d det / dA = det A^-T (Jacobi's formula).
    np.testing.assert_allclose(ad.derivatives(), (np.linalg.det(A) * np.linalg.inv(A).T).ravel(),
                               rtol=1e-10)


class _Outputs(typing.NamedTuple):
    """The fields of an ImpedanceLawSetup that upper_body_torque reads."""

    nr: int
    compensation_scales: CompensationScales
    limited: bool
    torque_limits: np.ndarray


def test_torque_saturation_and_compensation_by_hand():
    M = np.arange(16.0).reshape(4, 4)
    ones = CompensationScales(1.0, 1.0, 1.0)
    comp = numerics.compensation_torque(M, np.array([1.0, -1.0]), np.array([0.5, 0.25]), 1.0,
                                        ones, 2)
    np.testing.assert_allclose(comp, [8 - 9 + 0.5, 12 - 13 + 0.25], rtol=1e-15)
    assert not np.any(numerics.compensation_torque(M, np.ones(2), np.ones(2), 0.0, ones, 2))
    # Each scale on its own term: 0.5 (8 - 9) + 2 * 0.5, 0.5 (12 - 13) + 2 * 0.25.
    scaled = numerics.compensation_torque(M, np.array([1.0, -1.0]), np.array([0.5, 0.25]), 1.0,
                                          CompensationScales(0.5, 2.0, 1.0), 2)
    np.testing.assert_allclose(scaled, [-0.5 + 1.0, -0.5 + 0.5], rtol=1e-15)
    terms = numerics.StepTerms(np.array([0.0, 0.0, 200.0, -10.0]), 0.0, M, np.array([0.5, 0.25]),
                               np.array([0.0, -200.0]))
    # tau_q = tau[2:] + comp + g = (200 - 1 + 0.5 + 0, -10 - 1 + 0.25 - 200), clipped to 150.
    tau_q, applied = numerics.upper_body_torque(terms, np.array([1.0, -1.0]), 1.0,
                                                _Outputs(2, ones, True, np.array([150.0, 150.0])))
    np.testing.assert_array_equal(tau_q, [150.0, -150.0])
    np.testing.assert_allclose(applied, comp, rtol=1e-15)
    unclipped, _ = numerics.upper_body_torque(terms, np.array([1.0, -1.0]), 1.0,
                                              _Outputs(2, ones, False, np.full(2, np.inf)))
    np.testing.assert_allclose(unclipped, [199.5, -210.75], rtol=1e-15)
    half_gravity, applied = numerics.upper_body_torque(
        terms, np.array([1.0, -1.0]), 1.0,
        _Outputs(2, CompensationScales(1.0, 1.0, 0.5), False, np.full(2, np.inf)))
    np.testing.assert_allclose(half_gravity, [199.5, -110.75], rtol=1e-15)
    np.testing.assert_allclose(applied, comp, rtol=1e-15)
    np.testing.assert_array_equal(saturate(np.array([3.0, -0.5]), 1.0), [1.0, -0.5])


# --- the controller is the law composed ------------------------------------------------


def _law_by_hand(robot_plants, config, x, rdd, m_adm, plant, pose_des):
    """tau_virt and tau_q from the pure functions, at state x (float or AutoDiffXd)."""
    model = robot_plants.model
    setup = ImpedanceLawSetup.from_config(model, config)
    tcp = plant.GetFrameByName(model.tcp_frame)
    context, without_base, scratch = (plant.CreateDefaultContext() for _ in range(3))
    plant.SetPositionsAndVelocities(context, x)
    plant.SetPositionsAndVelocities(
        without_base, law.state_without_base_velocity(x, model.num_positions, model.num_base))
    robot = law.evaluate_robot(plant, context, tcp, setup)
    npos = model.num_positions
    y, yd = x[:npos][model.independent], x[npos:][model.independent]
    avoidance = setup.avoidance
    shortfall = measure.manipulability_shortfall(robot.J, avoidance.arm, avoidance.threshold)
    gradient = law.manipulability_gradient(plant, scratch, x[:npos], tcp, setup)
    if not shortfall > 0:
        shortfall, gradient = 0.0, np.zeros(avoidance.arm.size)
    stiffness = np.asarray(config.stiffness, float)
    gains = numerics.Gains(stiffness, stiffness, np.asarray(config.joint_damping, float), m_adm)
    tau, energy = numerics.torque_kernel(robot, y, yd, pose_des, gains, setup, shortfall, gradient)
    coupling, gravity = law.coupling_and_gravity(plant, context, without_base, setup)
    terms = numerics.StepTerms(tau, energy, robot.M, coupling, gravity)
    tau_q, _ = numerics.upper_body_torque(terms, rdd, 1.0, setup)
    return tau[: setup.nr], tau_q


def _justin_with_active_singularity_avoidance(justin):
    scenario, plants = justin
    config = copy.deepcopy(scenario.impedance)
    config.nullspace.manipulability_threshold = 0.2  # above the nominal 0.11: the task acts
    return scenario, plants, config


def _random_states(plants, seed, count):
    rng = np.random.default_rng(seed)
    x0 = np.concatenate([plants.model.posture, np.zeros(plants.model.num_velocities)])
    return [(x0 + 0.1 * rng.standard_normal(x0.size), rng.standard_normal(3)) for _ in range(count)]


def test_controller_outputs_are_the_law_composed_by_hand(justin):
    scenario, plants, config = _justin_with_active_singularity_avoidance(justin)
    controller = WholeBodyImpedanceController(plants, config)
    context = controller.CreateDefaultContext()
    m_adm = np.asarray(scenario.admittance.mass, dtype=float)
    controller.get_m_adm_input_port().FixValue(context, m_adm)
    for x, rdd in _random_states(plants, 8, 4):
        controller.get_state_input_port().FixValue(context, x)
        controller.get_rdd_des_input_port().FixValue(context, rdd)
        tau_virt, tau_q = _law_by_hand(plants, config, x, rdd, m_adm, plants.float_plant,
                                       controller.default_tcp_des())
        np.testing.assert_allclose(controller.get_tau_virt_output_port().Eval(context), tau_virt,
                                   rtol=1e-14, atol=1e-12)
        np.testing.assert_allclose(controller.get_tau_q_output_port().Eval(context), tau_q,
                                   rtol=1e-14, atol=1e-12)


def test_autodiff_controller_outputs_are_the_law_composed_by_hand(justin):
    scenario, plants, config = _justin_with_active_singularity_avoidance(justin)
    controller = WholeBodyImpedanceController(plants, config).ToAutoDiffXd()
    context = controller.CreateDefaultContext()
    m_adm = np.asarray(scenario.admittance.mass, dtype=float)
    controller.get_m_adm_input_port().FixValue(context, m_adm)
    for x, rdd in _random_states(plants, 9, 2):
        x_ad = InitializeAutoDiff(x).ravel()
        controller.get_state_input_port().FixValue(context, x_ad)
        controller.get_rdd_des_input_port().FixValue(context, rdd)
        expected = _law_by_hand(plants, config, x_ad, rdd, m_adm, plants.autodiff_plant,
                                controller.default_tcp_des())
        outputs = (controller.get_tau_virt_output_port(), controller.get_tau_q_output_port())
        for port, value in zip(outputs, expected):
            actual = port.Eval(context)
            assert np.abs(ExtractGradient(actual)).max() > 1.0
            np.testing.assert_allclose(ExtractValue(actual), ExtractValue(value), rtol=1e-14,
                                       atol=1e-12)
            np.testing.assert_allclose(ExtractGradient(actual), ExtractGradient(value),
                                       rtol=1e-12, atol=1e-10)


def test_law_at_state_helper_agrees_with_the_controller(justin):
    """The tests' composition (impedance_at_state.py) is the controller's: tau_virt at
    rest is the projected null-space torque plus the spring's base part."""
    scenario, plants, config = _justin_with_active_singularity_avoidance(justin)
    controller = WholeBodyImpedanceController(plants, config)
    context = controller.CreateDefaultContext()
    controller.get_m_adm_input_port().FixValue(context, scenario.admittance.mass)
    x = _random_states(plants, 10, 1)[0][0]
    x[plants.model.num_positions :] = 0.0
    controller.get_state_input_port().FixValue(context, x)
    at_state = LawAtState(plants, config, x, m_adm=scenario.admittance.mass)
    expected = at_state.impedance_torque() + at_state.nullspace_torque()
    np.testing.assert_allclose(controller.get_tau_virt_output_port().Eval(context), expected[:3],
                               rtol=1e-12, atol=1e-12)


# --- two contexts, interleaved ---------------------------------------------------------


def _controller_outputs(controller, context):
    return np.concatenate([controller.get_tau_virt_output_port().Eval(context),
                           controller.get_tau_q_output_port().Eval(context)])


def test_two_controller_contexts_evaluated_interleaved(justin):
    """Each context has its own plant contexts: evaluating one never disturbs the other."""
    scenario, plants, config = _justin_with_active_singularity_avoidance(justin)
    controller = WholeBodyImpedanceController(plants, config)
    states = _random_states(plants, 11, 2)

    def fresh(x, rdd):
        context = controller.CreateDefaultContext()
        controller.get_m_adm_input_port().FixValue(context, scenario.admittance.mass)
        controller.get_state_input_port().FixValue(context, x)
        controller.get_rdd_des_input_port().FixValue(context, rdd)
        return context

    alone = [_controller_outputs(controller, fresh(*state)) for state in states]
    a, b = (fresh(*state) for state in states)
    # Interleaved at every step: a's terms, b's terms, then each output again after a
    # state change of the other (so every cache entry is recomputed in turn).
    for _ in range(2):
        np.testing.assert_array_equal(_controller_outputs(controller, a), alone[0])
        np.testing.assert_array_equal(_controller_outputs(controller, b), alone[1])
        controller.get_state_input_port().FixValue(b, states[1][0] + 0.0)
        controller.get_state_input_port().FixValue(a, states[0][0] + 0.0)
    np.testing.assert_array_equal(_controller_outputs(controller, a.Clone()), alone[0])


def test_two_closed_loop_contexts_evaluated_interleaved():
    from wbimp_drake.loop.closed_loop import build_closed_loop

    loop = build_closed_loop(preset("justin"))
    rest = loop.create_context()
    rng = np.random.default_rng(12)
    contexts = []
    for _ in range(2):
        context = rest.Clone()
        plant_context = loop.plant.GetMyMutableContextFromRoot(context)
        x = loop.plant.GetPositionsAndVelocities(plant_context)
        loop.plant.SetPositionsAndVelocities(plant_context, x + 0.05 * rng.standard_normal(x.size))
        contexts.append(context)

    def derivatives(context):
        return loop.diagram.EvalTimeDerivatives(context).CopyToVector()

    alone = [derivatives(context.Clone()) for context in contexts]
    assert np.abs(alone[0] - alone[1]).max() > 1e-3  # the two states do differ
    a, b = contexts
    for _ in range(2):
        np.testing.assert_array_equal(derivatives(a), alone[0])
        np.testing.assert_array_equal(derivatives(b), alone[1])
        for context in (a, b):  # a new time invalidates every cache entry
            context.SetTime(context.get_time() + 1e-3)


class TargetAfterReading(LeafSystem):
    """Outputs a fixed TCP target, after evaluating its input (so that a controller
    whose tcp_des comes from here evaluates, inside its own Calc, whatever feeds it)."""

    def __init__(self, pose, input_size):
        super().__init__()
        self._pose = np.asarray(pose, dtype=float)
        self._input = self.DeclareVectorInputPort("u", input_size)
        self.DeclareVectorOutputPort("tcp_des", 7, self._calc)

    def _calc(self, context, output):
        self._input.Eval(context)
        output.SetFromVector(self._pose)


def test_a_controller_evaluated_inside_another_on_the_same_robot_plants(justin):
    """Controller A's Calc evaluates controller B's output (B feeds A's target), both on
    one RobotPlants: A's torques are those of A alone. (With one plant context shared
    through the RobotPlants, B's Calc overwrote A's state in the middle of A's.)"""
    scenario, plants = justin
    (x_a, _), (x_b, _) = _random_states(plants, 13, 2)
    builder = DiagramBuilder()
    a, b = (builder.AddSystem(WholeBodyImpedanceController(plants, scenario.impedance))
            for _ in range(2))
    for controller, x in ((a, x_a), (b, x_b)):
        for port, value in ((controller.get_state_input_port(), x),
                            (controller.get_m_adm_input_port(), scenario.admittance.mass),
                            (controller.get_rdd_des_input_port(), np.zeros(3))):
            builder.Connect(builder.AddSystem(ConstantVectorSource(value)).get_output_port(), port)
    target = builder.AddSystem(TargetAfterReading(a.default_tcp_des(), 3))
    builder.Connect(b.get_tau_virt_output_port(), target.get_input_port())
    builder.Connect(target.get_output_port(), a.get_tcp_des_input_port())
    builder.ExportOutput(a.get_tau_q_output_port())
    diagram = builder.Build()
    nested = diagram.get_output_port(0).Eval(diagram.CreateDefaultContext())

    alone = a.CreateDefaultContext()
    a.get_state_input_port().FixValue(alone, x_a)
    a.get_m_adm_input_port().FixValue(alone, scenario.admittance.mass)
    a.get_rdd_des_input_port().FixValue(alone, np.zeros(3))
    np.testing.assert_array_equal(nested, a.get_tau_q_output_port().Eval(alone))
