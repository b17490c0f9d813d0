"""The full-robot controller features: double-diagonalization damping, eq. (20),
dynamically consistent null-space tasks, coupled passive joints, passivity (24)-(25)
and the critical admittance of E3 (Sect. 5)."""

import copy

import numpy as np
import pytest

import planar_arm
from impedance_at_state import LawAtState
from linear3dof_analytic import J_Q, M_QQ
from wbimp_drake.analysis.energy import analyze_run
from wbimp_drake.analysis.run_summary import cumulative_integral
from wbimp_drake.robot.couplings import active_torque_map, coupling_error, joint_couplings
from wbimp_drake.loop.closed_loop import build_closed_loop
from wbimp_drake.control.impedance import WholeBodyImpedanceController
from wbimp_drake.control.impedance_config import ImpedanceConfig, NullspaceConfig
from wbimp_drake.control.impedance_numerics import TASK_INERTIA_REGULARIZATION
from wbimp_drake.robot.config import RobotConfig
from wbimp_drake.robot.model import RobotPlants
from wbimp_drake.scenario.loading import load_scenario, preset, shipped_scenario
from wbimp_drake.loop.simulation import simulate
from wbimp_drake.analysis.stability import STABLE, UNSTABLE, closed_loop_poles

# Justin's plant coordinates (diagrams/justin.yaml): base x, y, theta | torso1..4 | arm1..7.
TORSO1, TORSO2, TORSO3, TORSO4 = 3, 4, 5, 6
NUM_POSITIONS = 14


# --- fixtures -----------------------------------------------------------------------


@pytest.fixture(scope="module")
def justin_scenario():
    return preset("justin")


@pytest.fixture(scope="module")
def justin_plants(justin_scenario):
    return RobotPlants(justin_scenario.robot)


@pytest.fixture(scope="module")
def justin_loop(justin_scenario):
    loop = build_closed_loop(justin_scenario)
    return loop, loop.create_context()


@pytest.fixture(scope="module")
def e3_loop():
    scenario = load_scenario(shipped_scenario("justin_e3.yaml"))
    loop = build_closed_loop(scenario)
    return scenario, loop, loop.create_context()


def _coupling(scenario):
    (coupling,) = scenario.robot.couplings
    return coupling


# --- 2. double-diagonalization damping on the 3-DOF robot --------------------------


@pytest.mark.parametrize("m_adm", [0.1, 2.0, 7.5])
@pytest.mark.parametrize("stiffness", [1.0, 1000.0])
def test_double_diagonalization_on_the_linear_robot_by_hand(m_adm, stiffness):
    xi, joint_damping = 0.7, np.array([1e-9, 2e-9])
    config = ImpedanceConfig(
        stiffness=[stiffness],
        damping="double_diagonalization",
        damping_ratio=xi,
        joint_damping=list(joint_damping),
    )
    plants = RobotPlants(RobotConfig())
    controller = WholeBodyImpedanceController(plants, config)
    assert controller.uses_admittance_inertia()
    state = [0.1, 0.5, 0.4, 0.2, -0.1, 0.3]
    at_state = LawAtState(plants, config, state, m_adm=[m_adm])

    Mbar = np.zeros((3, 3))
    Mbar[0, 0], Mbar[1:, 1:] = m_adm, M_QQ
    np.testing.assert_allclose(at_state.inertia_bar(), Mbar, rtol=1e-14)
    np.testing.assert_allclose(at_state.task_jacobian(), [[1.0, 1.0, 1.0]], rtol=1e-14)
    # J Mbar^-1 J^T = 1/m_adm + J_q M_qq^-1 J_q^T = 1/m_adm + 1 (M_qq^-1 = [[1, -1], [-1, 2]]),
    # far above TASK_INERTIA_REGULARIZATION: no damping of the inverse here.
    inner = 1.0 / m_adm + J_Q @ np.linalg.solve(M_QQ, J_Q)
    assert inner == pytest.approx(1.0 / m_adm + 1.0, rel=1e-14)
    assert inner > 1e3 * TASK_INERTIA_REGULARIZATION
    Lambda = 1.0 / inner
    D_x = 2 * xi * np.sqrt(stiffness * Lambda)
    expected = D_x * np.outer(J_Q, J_Q) + np.diag(joint_damping)
    np.testing.assert_allclose(at_state.damping_matrix(), expected, rtol=1e-12)
    # The textbook value, to the relative size of the tiny joint damping.
    textbook = 2 * xi * np.sqrt(stiffness * m_adm / (1.0 + m_adm))
    np.testing.assert_allclose(at_state.damping_matrix()[0, 0], textbook, rtol=1e-8)
    # The controller damps with it: tau_q at rdd = 0 less the same state at rest.
    context = controller.CreateDefaultContext()
    controller.get_m_adm_input_port().FixValue(context, [m_adm])
    controller.get_rdd_des_input_port().FixValue(context, [0.0])
    controller.get_state_input_port().FixValue(context, state)
    moving = controller.get_tau_q_output_port().Eval(context).copy()
    controller.get_state_input_port().FixValue(context, state[:3] + [0.0, 0.0, 0.0])
    resting = controller.get_tau_q_output_port().Eval(context)
    np.testing.assert_allclose(moving - resting, -expected @ state[4:], rtol=1e-12)


def test_constant_damping_ignores_the_admittance_inertia():
    config = ImpedanceConfig(joint_damping=[1.5, 2.5])
    plants = RobotPlants(RobotConfig())
    controller = WholeBodyImpedanceController(plants, config)
    assert not controller.uses_admittance_inertia()
    at_state = LawAtState(plants, config, [0.1, 0.5, 0.4, 0.2, -0.1, 0.3], m_adm=[3.0])
    np.testing.assert_allclose(at_state.damping_matrix(), np.diag([1.5, 2.5]), rtol=1e-15)


# --- 3. eq. (20): the compensation decouples the upper body from rdd ---------------


def _arm_acceleration(controller, context, q, v, rdd):
    """qdd from M_qr rdd + M_qq qdd + c_q + g_q = tau_q (symbolic model), rdd = rdd_des."""
    controller.get_rdd_des_input_port().FixValue(context, rdd)
    tau_q = controller.get_tau_q_output_port().Eval(context)
    M = planar_arm.mass_matrix(q, v)
    c, g = planar_arm.coriolis(q, v), planar_arm.gravity(q)
    return np.linalg.solve(M[3:, 3:], tau_q - M[3:, :3] @ rdd - c[3:] - g[3:])


@pytest.mark.parametrize("damping", ["constant", "double_diagonalization"])
@pytest.mark.parametrize("compensation", [True, False])
def test_compensation_makes_the_upper_body_independent_of_rdd(arm_robot, damping, compensation):
    config = ImpedanceConfig(
        translation_axes="xyz",
        rotation=False,
        stiffness=[300.0, 200.0, 100.0],
        damping=damping,
        joint_damping=[2.0, 3.0],
        compensation=compensation,
    )
    controller = WholeBodyImpedanceController(arm_robot, config)
    context = controller.CreateDefaultContext()
    q = np.array([0.3, -0.2, 0.7, 0.4, -0.5])
    v = np.array([0.5, 1.0, -1.5, 1.0, 1.4])
    controller.get_state_input_port().FixValue(context, np.concatenate([q, v]))
    controller.get_m_adm_input_port().FixValue(context, [7.5, 7.5, 2.5])
    qdd_a = _arm_acceleration(controller, context, q, v, np.array([0.4, -0.6, 0.9]))
    qdd_b = _arm_acceleration(controller, context, q, v, np.array([-1.0, 2.0, -3.0]))
    if compensation:
        np.testing.assert_allclose(qdd_a, qdd_b, rtol=0, atol=1e-10)
        # Block-diagonal closed-loop inertia: M_qq qdd + C_qq qd = tau_imp,q + tau_damp,q,
        # with C_qq qd the arm's Coriolis force when the base is still.
        coriolis_qq = planar_arm.coriolis(q, np.concatenate([np.zeros(3), v[3:]]))[3:]
        at_state = LawAtState(arm_robot, config, np.concatenate([q, v]), m_adm=[7.5, 7.5, 2.5])
        force = at_state.impedance_torque()[3:] - at_state.damping_matrix() @ v[3:] - coriolis_qq
        M_qq = planar_arm.mass_matrix(q, v)[3:, 3:]
        np.testing.assert_allclose(qdd_a, np.linalg.solve(M_qq, force), rtol=0, atol=1e-10)
    else:
        assert np.abs(qdd_a - qdd_b).max() > 0.1


# --- 4. the null-space projection is dynamically consistent -------------------------


@pytest.fixture(scope="module")
def justin_torso_perturbed(justin_scenario, justin_plants):
    """Justin's controller at the nominal posture with the torso moved and moving."""
    model = justin_plants.model
    q, v = model.posture.copy(), np.zeros(model.num_velocities)
    q[[TORSO1, TORSO2, TORSO3]] += [0.1, -0.08, 0.05]
    q[TORSO4] += 0.08 - 0.05  # q4 = -(q2 + q3) + the sag, as the mechanism holds it
    v[[TORSO1, TORSO2, TORSO3]] = [0.2, -0.1, 0.3]
    v[TORSO4] = -(v[TORSO2] + v[TORSO3])
    at_state = LawAtState(justin_plants, justin_scenario.impedance, np.concatenate([q, v]),
                          m_adm=justin_scenario.admittance.mass)
    # The torso impedance of NullspaceConfig, over y, by hand (the arm is far from
    # singular, so the manipulability task is idle).
    nullspace = justin_scenario.impedance.nullspace
    assert at_state.manipulability() > nullspace.manipulability_threshold
    y_index = [model.joint_names.index(name) for name in nullspace.torso_joints]
    plant_index = model.independent[y_index]
    tau0 = np.zeros(model.independent.size)
    tau0[y_index] = -np.asarray(nullspace.torso_stiffness) * (
        q[plant_index] - model.posture[plant_index]
    ) - np.asarray(nullspace.torso_damping) * v[plant_index]
    return at_state, tau0


def test_nullspace_torque_only_removes_a_task_force(justin_torso_perturbed):
    """tau_n = N^T tau0 = tau0 - J^T (Lambda J Mbar^-1 tau0): tau0 - tau_n lies in range(J^T)."""
    at_state, tau0 = justin_torso_perturbed
    tau_n = at_state.nullspace_torque()
    J = at_state.task_jacobian()
    assert J.shape == (6, 13)
    assert np.linalg.norm(tau_n) > 1.0
    task_force, *_ = np.linalg.lstsq(J.T, tau0 - tau_n, rcond=None)
    np.testing.assert_allclose(J.T @ task_force, tau0 - tau_n, rtol=0, atol=1e-10 * np.linalg.norm(tau0))


def test_nullspace_torque_does_not_accelerate_the_tcp(justin_torso_perturbed):
    """J Mbar^-1 tau_n = 0 (Sect. 4.2.2 (iii)), relative to what tau0 alone would do."""
    at_state, tau0 = justin_torso_perturbed
    tau_n = at_state.nullspace_torque()
    J = at_state.task_jacobian()
    Mbar = at_state.inertia_bar()
    assert np.linalg.norm(tau_n) > 1.0
    unprojected = J @ np.linalg.solve(Mbar, tau0)
    assert np.linalg.norm(unprojected) > 0.1  # the projection has work to do
    leak = J @ np.linalg.solve(Mbar, tau_n)
    np.testing.assert_allclose(
        leak, 0.0, rtol=0, atol=1e-8 * np.linalg.norm(unprojected),
        err_msg="the null-space torque accelerates the TCP",
    )


# --- 5. the coupled passive torso joint ----------------------------------------------


def test_coupling_ports_and_torque_map(justin_plants):
    model = justin_plants.model
    couplings = joint_couplings(model)
    assert couplings.get_input_port().size() == 28
    assert couplings.get_output_port().size() == 11
    E = active_torque_map(model)
    assert E.shape == (11, 10)
    np.testing.assert_array_equal(E[TORSO4 - 3], 0.0)  # the passive joint gets no motor torque
    np.testing.assert_array_equal(np.delete(E, TORSO4 - 3, axis=0), np.eye(10))


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_coupling_force_vanishes_on_the_mechanism(justin_plants, seed):
    model = justin_plants.model
    couplings = joint_couplings(model)
    context = couplings.CreateDefaultContext()
    rng = np.random.default_rng(seed)
    q, v = rng.uniform(-1, 1, NUM_POSITIONS), rng.uniform(-1, 1, NUM_POSITIONS)
    q[TORSO4], v[TORSO4] = -(q[TORSO2] + q[TORSO3]), -(v[TORSO2] + v[TORSO3])
    couplings.get_input_port().FixValue(context, np.concatenate([q, v]))
    # Rounding of k (dphi/dq)^T (dphi/dq) q with k = 2e4: a few 1e-12.
    np.testing.assert_allclose(couplings.get_output_port().Eval(context), 0.0, atol=1e-10)
    np.testing.assert_allclose(coupling_error(model, np.concatenate([q, v])), [0.0], atol=1e-15)


@pytest.mark.parametrize("phi, phi_dot", [(0.01, 0.0), (0.0, -0.2), (-0.003, 0.5)])
def test_coupling_force_on_the_passive_joint_and_its_leaders(justin_scenario, justin_plants, phi, phi_dot):
    model = justin_plants.model
    coupling = _coupling(justin_scenario)
    assert (coupling.joint, coupling.ratios) == ("torso4_joint", [-1.0, -1.0])
    couplings = joint_couplings(model)
    context = couplings.CreateDefaultContext()
    q, v = model.posture.copy(), np.zeros(NUM_POSITIONS)
    v[[TORSO1, TORSO2, TORSO3]] = [0.4, -0.3, 0.7]
    q[TORSO4] = -(q[TORSO2] + q[TORSO3]) + phi
    v[TORSO4] = -(v[TORSO2] + v[TORSO3]) + phi_dot
    couplings.get_input_port().FixValue(context, np.concatenate([q, v]))
    force = couplings.get_output_port().Eval(context)  # over the plant's upper coordinates
    expected = -(coupling.stiffness * phi + coupling.damping * phi_dot)
    assert abs(expected) > 1.0
    # dphi/dq = +1 on torso4 and, with ratios -1, +1 on torso2 and torso3.
    np.testing.assert_allclose(force[TORSO4 - 3], expected, rtol=1e-12)
    np.testing.assert_allclose(force[[TORSO2 - 3, TORSO3 - 3]], [expected, expected], rtol=1e-12)
    np.testing.assert_allclose(np.delete(force, [TORSO2 - 3, TORSO3 - 3, TORSO4 - 3]), 0.0, atol=1e-12)


def test_justin_closed_loop_rests_with_the_passive_joint_sagging(justin_scenario, justin_loop):
    loop, context = justin_loop
    derivatives = loop.diagram.EvalTimeDerivatives(context).CopyToVector()
    np.testing.assert_allclose(derivatives, 0.0, rtol=0, atol=1e-8)
    plant_context = loop.plant.GetMyContextFromRoot(context)
    q = loop.plant.GetPositions(plant_context)
    np.testing.assert_allclose(loop.plant.GetVelocities(plant_context), 0.0, atol=1e-15)
    # At rest the mechanism's spring holds the passive joint's gravity load: k phi = tau_g.
    tau_g = loop.plant.CalcGravityGeneralizedForces(plant_context)[TORSO4]
    stiffness = _coupling(justin_scenario).stiffness
    assert abs(tau_g / stiffness) > 1e-4  # the sag is not vacuous
    np.testing.assert_allclose(q[TORSO4], -(q[TORSO2] + q[TORSO3]) + tau_g / stiffness, rtol=0, atol=1e-9)


# --- 6. passivity, eqs. (24)-(25), with the ideal platform ---------------------------


@pytest.fixture(scope="module")
def passive_push_run():
    scenario = preset("justin")
    scenario.impedance.nullspace = NullspaceConfig()  # case (ii): damping only
    scenario.impedance.compensation = True
    scenario.simulation.control_period = 0.0  # the continuous loop of the proof
    scenario.simulation.simulator.accuracy = 1e-8
    scenario.simulation.duration = 1.5
    scenario.push.force, scenario.push.start = [15.0, 0.0, 0.0], 0.1
    scenario.push.duration, scenario.push.ramp = 0.4, 0.1
    log = simulate(scenario)
    return scenario, log, analyze_run(scenario, log)


def test_storage_never_increases_after_the_push(passive_push_run):
    scenario, log, run = passive_push_run
    assert not log.diverged
    assert log.time[-1] == pytest.approx(1.5)
    V = run.storage
    assert V.max() > 0.05  # the push stored energy (J)
    quiet = run.time >= scenario.push.start + scenario.push.duration
    assert quiet.sum() > 100
    np.testing.assert_array_less(np.diff(V[quiet]), 1e-6 * V.max())
    assert V[-1] < 0.01 * V.max()  # and the damping took it out again


def test_storage_change_matches_the_power_balance(passive_push_run):
    """V(t) - V(0) = int (yd^T tau_ext - yd^T Dbar yd) dt, eq. (25).

    The residual (0.25 % of max V when written) is the passive torso joint's
    compliance and damping, which y = (r, q) does not see.
    """
    _, _, run = passive_push_run
    balance = run.storage - run.storage[0] - cumulative_integral(run.power_balance, run.time)
    assert np.abs(cumulative_integral(run.external_power, run.time)).max() > 0.1
    np.testing.assert_allclose(balance, 0.0, rtol=0, atol=5e-3 * run.storage.max())


# --- 7. stability at Table 3 and at the critical admittance of E3 -------------------


def _verdict(loop, context, compensation):
    context = context.Clone()
    controller = loop.controller
    controller.set_compensation(controller.GetMyMutableContextFromRoot(context), compensation)
    return closed_loop_poles(loop, context)


def test_e3_is_stable_only_with_compensation(e3_loop):
    scenario, loop, context = e3_loop
    np.testing.assert_allclose(scenario.admittance.mass, [3.0, 3.0, 1.0])
    np.testing.assert_allclose(scenario.admittance.damping, [21.0, 21.0, 7.0])
    with_compensation = _verdict(loop, context, True)
    assert with_compensation.verdict == STABLE
    assert with_compensation.max_real < -0.5
    without = _verdict(loop, context, False)
    assert without.verdict == UNSTABLE
    assert without.max_real > 0.05


@pytest.mark.parametrize("compensation", [True, False])
def test_table_3_gains_are_stable_either_way(justin_loop, compensation):
    """The paper's E1 remained stable without compensation at the Table 3 admittance."""
    loop, context = justin_loop
    report = _verdict(loop, context, compensation)
    assert report.verdict == STABLE
    assert report.max_real < -0.5


def test_singularity_avoidance_raises_the_manipulability_without_moving_the_tcp(justin_scenario):
    """Below its threshold, the manipulability task pushes the arm toward larger m in
    the TCP task's null space (Sect. 5: singularity avoidance for the arm)."""
    scenario = copy.deepcopy(justin_scenario)
    scenario.impedance.nullspace.torso_joints = []
    scenario.impedance.nullspace.torso_stiffness = []
    scenario.impedance.nullspace.torso_damping = []
    scenario.impedance.nullspace.manipulability_threshold = 1.0  # above the nominal 0.11
    plants = RobotPlants(scenario.robot)
    posture = plants.model.posture
    state = np.concatenate([posture, np.zeros(posture.size)])
    at_state = LawAtState(plants, scenario.impedance, state, m_adm=scenario.admittance.mass)
    m0 = at_state.manipulability()
    tau_n = at_state.nullspace_torque()
    assert np.linalg.norm(tau_n) > 1e-3
    # The motion it starts: ydd = Mbar^-1 tau_n; a small step along it.
    step = np.linalg.solve(at_state.inertia_bar(), tau_n)
    step *= 1e-4 / np.abs(step).max()
    J = at_state.task_jacobian()
    np.testing.assert_allclose(J @ step, 0.0, atol=1e-9)
    moved = state.copy()
    moved[: posture.size] += plants.model.coupling_matrix @ step  # coupled joints follow
    assert LawAtState(plants, scenario.impedance, moved).manipulability() > m0
    # The controller applies it: its tau_virt at rest is the projected torque's base part.
    controller = WholeBodyImpedanceController(plants, scenario.impedance)
    context = controller.CreateDefaultContext()
    controller.get_m_adm_input_port().FixValue(context, scenario.admittance.mass)
    controller.get_state_input_port().FixValue(context, state)
    np.testing.assert_allclose(controller.get_tau_virt_output_port().Eval(context), tau_n[:3],
                               rtol=1e-12, atol=1e-12)
