"""The lag platform (docs/architecture.md, section 3.2) on its own and in the 3-DOF and Justin loops."""

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from pydrake.autodiffutils import AutoDiffXd

import linear3dof_analytic as analytic
import planar_arm
from wbimp_drake.loop.closed_loop import build_closed_loop
from wbimp_drake.common.errors import ConfigError
from wbimp_drake.platforms.lag import LagPlatform, LagPlatform_, LagPlatformConfig
from wbimp_drake.analysis.admittance_sweep import AdmittanceSweep
from wbimp_drake.analysis.polemap import max_real_exact, max_real_fast
from wbimp_drake.robot.config import RobotConfig
from wbimp_drake.robot.model import RobotPlants
from wbimp_drake.scenario.loading import load_scenario, shipped_scenario
from wbimp_drake.scenario.schema import Scenario
from wbimp_drake.analysis.stability import STABLE, UNSTABLE, analyze, closed_loop_poles, linearize


def test_ports_and_sizes(arm_robot):
    platform = LagPlatform(arm_robot, LagPlatformConfig())
    sizes = {platform.get_input_port(i).get_name(): platform.get_input_port(i).size()
             for i in range(platform.num_input_ports())}
    assert sizes == {"state": 10, "tau_q": 2, "rd_des": 3, "external_forces": 0}
    assert platform.get_f_r_output_port().size() == 3
    assert isinstance(platform.ToAutoDiffXd(), LagPlatform_[AutoDiffXd])


@pytest.mark.parametrize("push", [np.zeros(3), np.array([20.0, -10.0, 5.0])])
def test_base_force_gives_the_base_a_first_order_lag(arm_robot, push):
    """With f_r applied, Lagrange's equations of the symbolic model give
    rdd = w (rd_des - rd), also when a force pushes at the TCP."""
    bandwidth = 6.5
    platform = LagPlatform(arm_robot, LagPlatformConfig(bandwidth=bandwidth))
    context = platform.CreateDefaultContext()
    q = np.array([0.3, -0.2, 0.7, 0.4, -0.5])
    v = np.array([0.5, 1.0, -1.5, 1.0, 1.4])
    tau_q = np.array([2.0, -3.0])
    rd_des = np.array([0.4, 0.8, -1.0])
    platform.get_state_input_port().FixValue(context, np.concatenate([q, v]))
    platform.get_tau_q_input_port().FixValue(context, tau_q)
    platform.get_rd_des_input_port().FixValue(context, rd_des)
    platform.get_external_forces_input_port().FixValue(context, planar_arm.tcp_push(arm_robot, push))
    f_r = platform.get_f_r_output_port().Eval(context)

    vdot = planar_arm.accelerations(q, v, np.concatenate([f_r, tau_q]), push)
    np.testing.assert_allclose(vdot[:3], bandwidth * (rd_des - v[:3]), rtol=1e-7, atol=1e-7)


def test_linearize_matches_the_analytic_jacobian():
    """3-DOF robot: f_r = m1 w (rd_des - rd) + M_rq M_qq^-1 tau_q (m1: the Schur complement)."""
    from pydrake.systems.primitives import Linearize

    from linear3dof_analytic import M_QQ, M_QR

    bandwidth = 3.0
    platform = LagPlatform(RobotPlants(RobotConfig()), LagPlatformConfig(bandwidth=bandwidth))
    context = platform.CreateDefaultContext()
    for name in ("state", "tau_q", "rd_des"):
        port = platform.GetInputPort(name)
        port.FixValue(context, np.zeros(port.size()))
    schur = 3.0 - M_QR @ np.linalg.solve(M_QQ, M_QR)
    expected = {
        "state": schur * np.array([[0, 0, 0, -bandwidth, 0, 0]]),
        "tau_q": np.linalg.solve(M_QQ, M_QR)[None, :],
        "rd_des": [[schur * bandwidth]],
    }
    for name, jacobian in expected.items():
        port = platform.GetInputPort(name)
        linear = Linearize(platform, context, input_port_index=port.get_index(),
                           output_port_index=platform.get_f_r_output_port().get_index())
        np.testing.assert_allclose(linear.D(), jacobian, atol=1e-12, err_msg=name)


@pytest.mark.parametrize("bandwidth", [0.0, -1.0, float("nan")])
def test_bad_bandwidth_is_named(arm_robot, bandwidth):
    with pytest.raises(ConfigError, match="platform.lag.bandwidth"):
        LagPlatformConfig(bandwidth=bandwidth).validate()
    platform = LagPlatform(arm_robot, LagPlatformConfig())
    with pytest.raises(ConfigError, match="platform.lag.bandwidth"):
        platform.set_bandwidth(platform.CreateDefaultContext(), bandwidth)


@pytest.mark.parametrize("delay", [-0.1, float("nan"), float("inf")])
def test_bad_delay_is_named(delay):
    with pytest.raises(ConfigError, match=r"platform.lag.delay must be >= 0, got"):
        LagPlatformConfig(delay=delay).validate()


def test_the_delay_is_a_first_order_pade_approximant():
    """3-DOF robot, rd_des -> f_r: w' = (2/T)(rd_des - w), f_r = m1 w_v (2 w - rd_des)
    at rest, i.e. m1 w_v (1 - s T/2) / (1 + s T/2) rd_des: unit gain, a delay's phase."""
    from pydrake.systems.primitives import Linearize

    bandwidth, delay = 3.0, 0.1
    platform = LagPlatform(
        RobotPlants(RobotConfig()), LagPlatformConfig(bandwidth=bandwidth, delay=delay)
    )
    context = platform.CreateDefaultContext()
    for name in ("state", "tau_q", "rd_des"):
        port = platform.GetInputPort(name)
        port.FixValue(context, np.zeros(port.size()))
    linear = Linearize(platform, context, input_port_index=platform.get_rd_des_input_port().get_index(),
                       output_port_index=platform.get_f_r_output_port().get_index())
    np.testing.assert_allclose(
        [linear.A()[0, 0], linear.B()[0, 0], linear.C()[0, 0], linear.D()[0, 0]],
        [-2 / delay, 2 / delay, 2 * bandwidth, -bandwidth], rtol=1e-12)
    for frequency in (0.1, 1.0, 10.0):  # |P(j w)| = 1 and the phase of e^(-j w T), nearly
        s = 1j * frequency
        response = linear.C()[0, 0] / (s - linear.A()[0, 0]) * linear.B()[0, 0] + linear.D()[0, 0]
        pade = response / bandwidth
        assert abs(abs(pade) - 1.0) < 1e-12
        assert np.angle(pade) == pytest.approx(-2 * np.arctan(frequency * delay / 2), abs=1e-12)


def test_scenario_names_a_bad_bandwidth():
    scenario = Scenario()
    scenario.platform.kind = "lag"
    scenario.platform.lag.bandwidth = -2.0
    with pytest.raises(ConfigError, match=r"platform.lag.bandwidth must be a finite number > 0, got -2.0"):
        scenario.validate()


# --- the 3-DOF loop with the lag platform against the hand model ---------------------


def lag_scenario(bandwidth):
    scenario = Scenario()
    scenario.platform.kind = "lag"
    scenario.platform.lag.bandwidth = bandwidth
    return scenario


@pytest.fixture(scope="module")
def lag_sweep():
    return AdmittanceSweep(lag_scenario(5.0))


@pytest.mark.parametrize("compensation", [True, False])
@pytest.mark.parametrize("m_adm, d_adm", [(0.1, 0.1), (0.3, 0.4), (2.0, 0.7)])
def test_diagram_matrix_and_poles_equal_the_analytic_model(lag_sweep, m_adm, d_adm, compensation):
    A = lag_sweep.linearize_at(m_adm, d_adm, compensation)
    layout = lag_sweep.loop.state_layout(lag_sweep.context)
    order = np.concatenate([layout.q, layout.v, layout.r_des, layout.rd_des])
    expected = analytic.lag_diagram_matrix(m_adm, d_adm, 1.0, compensation, 5.0)
    np.testing.assert_allclose(A[np.ix_(order, order)], expected, rtol=1e-12, atol=1e-9)

    report = analyze(A, lag_sweep.pole_filter)
    # r_des, which nothing reads, and the two null-space displacements of (r, q1, q2).
    assert report.structural.size == 3 and report.tracking.size == 0
    deciding = np.linalg.eigvals(analytic.lag_task_space_matrix(m_adm, d_adm, 1.0, compensation, 5.0))
    np.testing.assert_allclose(np.sort_complex(report.remaining), np.sort_complex(deciding), atol=1e-9)


@pytest.mark.parametrize("compensation", [True, False])
def test_with_a_delay_the_diagram_is_the_hand_model(compensation):
    scenario = lag_scenario(5.0)
    scenario.platform.lag.delay = 0.2
    sweep = AdmittanceSweep(scenario)
    A = sweep.linearize_at(0.3, 0.4, compensation)
    layout = sweep.loop.state_layout(sweep.context)
    known = np.concatenate([layout.q, layout.v, layout.r_des, layout.rd_des])
    pade = [i for i in range(layout.size) if i not in set(known)]  # the delay's state
    order = np.concatenate([known, pade])
    expected = analytic.lag_diagram_matrix(0.3, 0.4, 1.0, compensation, 5.0, 0.2)
    np.testing.assert_allclose(A[np.ix_(order, order)], expected, rtol=1e-12, atol=1e-9)
    report = analyze(A, sweep.pole_filter)
    deciding = np.linalg.eigvals(analytic.lag_task_space_matrix(0.3, 0.4, 1.0, compensation, 5.0, 0.2))
    np.testing.assert_allclose(np.sort_complex(report.remaining), np.sort_complex(deciding), atol=1e-9)


def test_a_fast_platform_converges_to_the_ideal_one():
    """rd -> rd_des as the bandwidth grows: the deciding poles approach the paper's."""
    gaps = []
    for bandwidth in (1e2, 1e3, 1e4):
        sweep = AdmittanceSweep(lag_scenario(bandwidth))
        report = analyze(sweep.linearize_at(0.1, 0.1, False), sweep.pole_filter)
        gaps.append(abs(report.max_real - analytic.max_real(0.1, 0.1, 1.0, False)))
    assert gaps[0] > gaps[1] > gaps[2]
    assert gaps[2] < 1e-4


def test_fast_and_exact_lag_maps_agree():
    rng = np.random.default_rng(3)
    m_values = np.sort(rng.uniform(0.02, 8.0, 5))
    d_values = np.sort(rng.uniform(0.02, 8.0, 4))
    sweep = AdmittanceSweep(lag_scenario(2.0))
    for compensation in (False, True):
        fast, _ = max_real_fast(sweep, m_values, d_values, compensation)
        exact, _ = max_real_exact(sweep, m_values, d_values, compensation)
        np.testing.assert_allclose(fast, exact, atol=1e-9)


def test_platform_lag_destabilizes_justin_without_compensation():
    """Beyond the paper: a 5 rad/s platform makes Table 3's admittance unstable
    without compensation (stable on the ideal platform); compensation keeps it stable."""
    verdicts = {}
    for compensation in (True, False):
        scenario = load_scenario(shipped_scenario("justin.yaml"))
        scenario.platform.kind = "lag"
        scenario.platform.lag.bandwidth = 5.0
        scenario.impedance.compensation = compensation
        loop = build_closed_loop(scenario)
        verdicts[compensation] = closed_loop_poles(loop, loop.create_context()).verdict
    assert verdicts == {True: STABLE, False: UNSTABLE}


def test_a_long_platform_delay_defeats_the_compensation_on_justin():
    """Beyond the paper: at 20 rad/s, a 0.1 s delay leaves Table 3's admittance stable
    with compensation; a 0.4 s delay does not."""
    verdicts = {}
    for delay in (0.1, 0.4):
        scenario = load_scenario(shipped_scenario("justin.yaml"))
        scenario.platform.kind = "lag"
        scenario.platform.lag.bandwidth = 20.0
        scenario.platform.lag.delay = delay
        loop = build_closed_loop(scenario)
        verdicts[delay] = closed_loop_poles(loop, loop.create_context()).verdict
    assert verdicts == {0.1: STABLE, 0.4: UNSTABLE}


def test_the_lag_loop_linearizes_at_rest_with_r_des_free():
    loop = build_closed_loop(lag_scenario(5.0))
    context = loop.create_context()
    A = linearize(loop, context)
    layout = loop.state_layout(context)
    np.testing.assert_array_equal(A[:, layout.r_des], 0.0)  # nothing reads r_des


def test_a_pushed_justin_on_the_lag_platform_simulates():
    from wbimp_drake.loop.simulation import simulate

    scenario = load_scenario(shipped_scenario("justin_e2.yaml"))
    scenario.platform.kind = "lag"
    scenario.platform.lag.bandwidth = 5.0
    scenario.platform.lag.delay = 0.05
    scenario.simulation.duration = 1.5
    log = simulate(scenario)
    assert not log.diverged and np.all(np.isfinite(log.q))
    assert np.abs(log.push_force).max() > 1.0  # the push reached the plant
    # The base moves, lagging its command: slower than rd_des while the pull builds up.
    pulling = (log.time > 0.6) & (log.time < 0.9)
    assert np.all(np.abs(log.v[pulling, 0]) < np.abs(log.rd_des[pulling, 0]))


_positive = st.floats(min_value=1e-2, max_value=1e2, allow_nan=False, allow_infinity=False)


@pytest.fixture(scope="module")
def tunable_lag_sweep():
    """A loop of its own: its stiffness and bandwidth change from test to test."""
    return AdmittanceSweep(lag_scenario(5.0))


def _lag_report(sweep, m_adm, d_adm, stiffness, bandwidth, compensation=True):
    sweep.set_point(m_adm, d_adm, compensation)
    loop, context = sweep.loop, sweep.context
    loop.controller.set_stiffness(loop.controller.GetMyMutableContextFromRoot(context), [stiffness])
    platform = loop.systems.platform.system
    platform.set_bandwidth(platform.GetMyMutableContextFromRoot(context), bandwidth)
    report = analyze(linearize(loop, context), sweep.pole_filter)
    expected = analytic.lag_max_real(m_adm, d_adm, stiffness, compensation, bandwidth)
    assert abs(report.max_real - expected) <= 1e-7 * max(1.0, abs(expected))
    return report


@given(m_adm=_positive, d_adm=_positive, stiffness=_positive,
       bandwidth=st.floats(min_value=1.0, max_value=1e3, allow_nan=False))
def test_with_compensation_the_3dof_loop_is_stable_on_any_real_platform(
        tunable_lag_sweep, m_adm, d_adm, stiffness, bandwidth):
    """Beyond the paper, on the 3-DOF robot: for bandwidths of 1 rad/s and more,
    compensation keeps every admittance stable (the verdicts are the hand model's)."""
    report = _lag_report(tunable_lag_sweep, m_adm, d_adm, stiffness, bandwidth)
    assert report.verdict == STABLE, (m_adm, d_adm, stiffness, bandwidth, report.remaining)


def test_compensation_is_not_enough_on_a_platform_slower_than_the_loop(tunable_lag_sweep):
    """Where compensation stops being enough (docs/architecture.md, section 9): a 0.125 rad/s platform under
    a soft (K = 1/32 N/m), lightly damped admittance, found by the property above
    when its bandwidth range reached below 1 rad/s."""
    report = _lag_report(tunable_lag_sweep, 1.0, 1 / 64, 1 / 32, 0.125)
    assert report.verdict == UNSTABLE
    assert 0 < report.max_real < 1e-4  # a slowly growing oscillation
    assert _lag_report(tunable_lag_sweep, 1.0, 1 / 64, 1 / 32, 1.0).verdict == STABLE


@pytest.mark.parametrize("delay, diverges", [(0.1, False), (0.4, True)])
def test_simulation_confirms_the_delay_verdicts(delay, diverges):
    """The nonlinear, 1 kHz-sampled E2 pull (the operator's hand) agrees with the linear
    verdicts at Table 3: behind 0.4 s the compensated loop runs into a torque limit
    (torso2 at 3.3 s), behind 0.1 s it settles."""
    from wbimp_drake.analysis.energy import analyze_run
    from wbimp_drake.loop.simulation import simulate

    scenario = load_scenario(shipped_scenario("justin_e2.yaml"))
    scenario.platform.kind = "lag"
    scenario.platform.lag.bandwidth = 20.0
    scenario.platform.lag.delay = delay
    scenario.simulation.duration = 4.0
    log = simulate(scenario)
    assert log.diverged == diverges
    if diverges:
        assert "torque limit" in log.diverged_because
    else:
        assert analyze_run(scenario, log).tcp_error[-1] < 0.005
