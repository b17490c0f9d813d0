"""impedance.model_error: the controller's plant differs from the simulated one."""

import numpy as np
import pytest

from wbimp_drake.analysis.admittance_sweep import AdmittanceSweep
from wbimp_drake.analysis.polemap import compute_polemap
from wbimp_drake.analysis.stability import analyze
from wbimp_drake.common.errors import ConfigError
from wbimp_drake.loop.closed_loop import build_closed_loop
from wbimp_drake.loop.closed_loop import fast_unsupported
from wbimp_drake.loop.simulation import build_simulation
from wbimp_drake.robot.config import RobotConfig
from wbimp_drake.robot.model import RobotPlants
from wbimp_drake.robot.model_error import ModelErrorConfig, massive_bodies
from wbimp_drake.scenario.schema import GridConfig, Scenario

# The 3-DOF robot by hand (docs/architecture.md, section 5): unit point masses on one
# axis, x = r + q1 + q2, M_qq = [[2, 1], [1, 1]], M_qr = (2, 1), C_qr = 0, D_qq = I.
M_QQ = np.array([[2.0, 1.0], [1.0, 1.0]])
M_QR = np.array([2.0, 1.0])


def mismatched_task_matrix(m_adm, d_adm, stiffness, compensation, eps, kp=400.0, kd=50.0):
    """The ideal-platform loop in (x~, rd, qd1, qd2, rd_des, r_des - r) with the
    compensation built from M_qr (1 + eps).

    The admittance: m rdd_des + d rd_des = -K x~; the platform: a = rdd_des +
    kd (rd_des - rd) + kp (r_des - r); the upper body: M_qr a + M_qq qdd =
    -K J_q^T x~ - D qd + c (1 + eps) M_qr rdd_des (gravity is orthogonal to the axis).
    """
    c = (1.0 + eps) if compensation else 0.0
    A = np.zeros((6, 6))
    x, rd, qd, rdd_state, e = 0, 1, slice(2, 4), 4, 5  # e = r_des - r
    A[x, 1:4] = 1.0
    rdd_des = np.zeros(6)
    rdd_des[x], rdd_des[rdd_state] = -stiffness / m_adm, -d_adm / m_adm
    a = rdd_des.copy()
    a[rd] -= kd
    a[rdd_state] += kd
    a[e] += kp
    A[rd] = a
    A[rdd_state] = rdd_des
    A[e, rdd_state], A[e, rd] = 1.0, -1.0
    force = np.zeros((2, 6))
    force[:, x] = -stiffness
    force[:, qd] = -np.eye(2)
    force += c * np.outer(M_QR, rdd_des) - np.outer(M_QR, a)
    A[qd] = np.linalg.solve(M_QQ, force)
    return A


def linear3dof(eps, grid=None):
    scenario = Scenario()
    scenario.impedance.model_error = ModelErrorConfig(mass_scale=eps, draw="fixed")
    if grid is not None:
        scenario.polemap.m_adm, scenario.polemap.d_adm = grid
    return scenario


@pytest.mark.parametrize("eps", [-0.4, 0.3, 0.6])
def test_poles_of_the_mismatched_3dof_loop_equal_the_hand_derivation(eps):
    sweep = AdmittanceSweep(linear3dof(eps))
    for m_adm, d_adm, compensation in [(0.3, 0.2, True), (2.0, 0.05, True), (0.05, 1.5, False)]:
        poles = analyze(sweep.linearize_at(m_adm, d_adm, compensation), sweep.pole_filter).remaining
        expected = np.linalg.eigvals(mismatched_task_matrix(m_adm, d_adm, 1.0, compensation, eps))
        # The pole filter removes the two null-space positions (free integrators) and
        # the ideal platform's own tracking pair s^2 + kd s + kp = (s + 10)(s + 40).
        platform = [int(np.argmin(np.abs(expected - p))) for p in (-10.0, -40.0)]
        np.testing.assert_allclose(expected[platform], [-10.0, -40.0], atol=1e-9)
        deciding = np.delete(expected, platform)
        np.testing.assert_allclose(np.sort_complex(poles), np.sort_complex(deciding), atol=1e-9)


def test_the_fast_map_reproduces_the_hand_derivation():
    eps = -0.6
    grid = GridConfig(lo=0.01, hi=10.0, n=9, log=True)
    polemap = compute_polemap(linear3dof(eps, (grid, grid)), show_progress=False)
    for compensation in (False, True):
        expected = np.array([[
            np.linalg.eigvals(mismatched_task_matrix(m, d, 1.0, compensation, eps)).real.max()
            for d in polemap.d_adm] for m in polemap.m_adm])
        np.testing.assert_allclose(polemap.max_real(compensation), expected, atol=1e-9)
    # A 60 % lighter model under-compensates: part of the map goes unstable, as
    # without compensation; the exact model keeps all of it stable.
    assert 0 < polemap.unstable_share(True) < polemap.unstable_share(False)
    exact = compute_polemap(linear3dof(0.0, (grid, grid)), show_progress=False)
    assert exact.unstable_share(True) == 0


def test_a_random_draw_changes_every_massive_body_and_only_the_controller():
    config = ModelErrorConfig(mass_scale=0.3, com_shift=0.02, inertia_scale=0.2, seed=4)
    robot = Scenario().robot
    true_plants, wrong = RobotPlants(robot), RobotPlants(robot, config)
    bodies = massive_bodies(wrong.float_plant)
    assert [e.body for e in wrong.link_errors] == [b.name() for b in bodies]
    context = wrong.create_context(float)
    for body, error in zip(bodies, wrong.link_errors):
        assert 0.7 <= error.mass_factor <= 1.3 and abs(error.mass_factor - 1) > 1e-6
        assert body.get_mass(context) == pytest.approx(body.default_mass() * error.mass_factor, rel=1e-12)
        np.testing.assert_allclose(
            body.CalcCenterOfMassInBodyFrame(context), body.default_com() + error.com_shift, atol=1e-15)
    again = RobotPlants(robot, config)
    assert [e.mass_factor for e in again.link_errors] == [e.mass_factor for e in wrong.link_errors]
    # The AutoDiffXd contexts carry the same parameters.
    ad_context = wrong.create_context(type(wrong.autodiff_plant.GetPositions(
        wrong.autodiff_plant.CreateDefaultContext())[0]))
    M_ad = wrong.autodiff_plant.CalcMassMatrix(ad_context)
    M = wrong.float_plant.CalcMassMatrix(context)
    np.testing.assert_allclose(np.vectorize(lambda v: v.value())(M_ad), M, rtol=1e-14)
    assert not np.allclose(M, true_plants.float_plant.CalcMassMatrix(true_plants.create_context(float)))
    loop = build_closed_loop(linear3dof(0.2))
    assert loop.systems.robot_plants.link_errors == []  # the platform's plants are the true ones


@pytest.mark.parametrize("config", [
    ModelErrorConfig(seed=7),
    ModelErrorConfig(draw="fixed", seed=2),
    ModelErrorConfig(mass_scale=-0.0, com_shift=0.0, seed=1),
])
def test_an_inactive_error_is_canonically_none_whatever_its_seed(config):
    assert config.canonical() == ModelErrorConfig()
    assert RobotPlants(Scenario().robot, config).link_errors == []  # it draws nothing


def test_an_active_error_is_its_own_canonical_form():
    config = ModelErrorConfig(mass_scale=0.1, seed=3, draw="fixed")
    canonical = config.canonical()
    assert canonical == config and canonical is not config


def test_the_fast_simulation_falls_back_with_a_model_error():
    scenario = linear3dof(0.2)
    scenario.simulation.control_period = 1e-3
    assert "impedance.model_error" in fast_unsupported(scenario, RobotPlants(scenario.robot))
    assert not build_simulation(scenario)[1].fast
    scenario.impedance.model_error = ModelErrorConfig()
    assert fast_unsupported(scenario, RobotPlants(scenario.robot)) is None


@pytest.mark.parametrize("field, value, message", [
    ("mass_scale", 0.95, r"impedance.model_error.mass_scale must be in \[0, 0.9\]"),
    ("mass_scale", -0.1, r"impedance.model_error.mass_scale must be in \[0, 0.9\]"),
    ("inertia_scale", float("nan"), r"impedance.model_error.inertia_scale"),
    ("com_shift", -1.0, r"impedance.model_error.com_shift must be in \[0, 1\] m, got -1.0"),
    ("seed", -3, r"impedance.model_error.seed must be an integer >= 0, got -3"),
    ("draw", "gauss", r"impedance.model_error.draw must be one of random, fixed, got 'gauss'"),
])
def test_bad_model_errors_name_the_field(field, value, message):
    config = ModelErrorConfig(mass_scale=0.1)
    setattr(config, field, value)
    with pytest.raises(ConfigError, match=message):
        config.validate()


def test_bad_model_error_is_refused_when_the_loop_is_built():
    scenario = linear3dof(0.2)
    scenario.impedance.model_error.mass_scale = 0.95
    with pytest.raises(ConfigError, match="impedance.model_error.mass_scale"):
        build_closed_loop(scenario)
    assert RobotConfig().model.endswith("linear3dof.urdf")
