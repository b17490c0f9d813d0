"""Friction along the surface (environment/friction.py): its law and its slip by hand,
SurfaceContact's linearization with it, the 3-DOF robot on a table top against the
hand derivation of tests/linear3dof_contact.py, and a sliding run."""

import numpy as np
import pytest

from pydrake.systems.primitives import Linearize

from linear3dof_contact import contact_diagram_matrix
from wbimp_drake import RobotConfig, RobotPlants, Scenario, build_closed_loop
from wbimp_drake.common.errors import ConfigError
from wbimp_drake.environment.config import SurfaceConfig
from wbimp_drake.environment.contact import SurfaceContact, surface_force
from wbimp_drake.environment.friction import slipped_anchor, tangential_force
from wbimp_drake.loop.simulation import simulate

MU, K_T, D_T, K_ENV = 0.5, 30.0, 2.0, 100.0
DOWN = np.array([0.0, 0.0, -1.0])  # a table top pressed downward


def test_tangential_force_by_hand():
    anchor = np.zeros(3)
    p, v = np.array([0.01, 0.02, -0.3]), np.array([0.1, 0.0, 5.0])
    # Stick: -(30 (0.01, 0.02, 0) + 2 (0.1, 0, 0)) = (-0.5, -0.6, 0) N, |F_t| = 0.78 < 0.5 * 10 N.
    np.testing.assert_allclose(tangential_force(p, v, DOWN, 10.0, MU, K_T, D_T, anchor), [-0.5, -0.6, 0.0],
                               atol=1e-15)
    # Slip: the same direction, clipped to mu F_n = 0.5 * 1 N.
    clipped = tangential_force(p, v, DOWN, 1.0, MU, K_T, D_T, anchor)
    np.testing.assert_allclose(clipped, 0.5 * np.array([-0.5, -0.6, 0.0]) / np.hypot(0.5, 0.6), atol=1e-15)


def test_surface_force_adds_friction_only_in_contact():
    point = np.zeros(3)
    p, v = np.array([0.01, 0.0, -0.02]), np.zeros(3)  # 2 cm deep: F_n = 2 N, limit 1 N
    friction = (MU, K_T, D_T, np.zeros(3))
    np.testing.assert_allclose(surface_force(p, v, point, DOWN, K_ENV, 0.0, friction=friction),
                               [-0.3, 0.0, 2.0], atol=1e-15)
    assert not np.any(surface_force(p * [1, 1, -1], v, point, DOWN, K_ENV, 0.0, friction=friction))


def test_slipped_anchor_by_hand():
    anchor = np.array([0.0, 0.0, 0.0])
    p = np.array([0.1, 0.0, -0.02])
    # Stick while k_t |P (p - a)| = 3 N <= mu F_n: the anchor stays.
    np.testing.assert_array_equal(slipped_anchor(p, DOWN, 10.0, MU, K_T, anchor), anchor)
    # Past the limit (mu F_n = 1 N): the anchor follows to 1/30 m behind the TCP.
    moved = slipped_anchor(p, DOWN, 2.0, MU, K_T, anchor)
    np.testing.assert_allclose(moved, [0.1 - 1.0 / 30.0, 0.0, 0.0], atol=1e-15)
    np.testing.assert_allclose(slipped_anchor(p, DOWN, 0.0, MU, K_T, anchor), [0.1, 0.0, 0.0], atol=1e-15)


def table_scenario(compensation=True, friction=True):
    """The 3-DOF robot (TCP at (1, 0, 0), moving along x) 1 cm inside a table top: the
    normal force is constant, friction acts along the robot's axis."""
    scenario = Scenario()
    scenario.impedance.compensation = compensation
    scenario.environment.surface = SurfaceConfig(
        point=[1.0, 0.0, 0.01], normal=list(DOWN), stiffness=K_ENV,
        friction=MU if friction else 0.0, tangential_stiffness=K_T if friction else 0.0,
        tangential_damping=D_T if friction else 0.0)
    return scenario.validate()


@pytest.mark.parametrize("compensation", [True, False])
def test_table_loop_with_friction_matches_hand_derivation(compensation):
    """Along x the stick spring-damper is the wall's of linear3dof_contact with
    (k_e, d_e) = (k_t, d_t): Drake's Linearize of the whole Diagram equals it."""
    scenario = table_scenario(compensation)
    loop = build_closed_loop(scenario)
    context = loop.create_context()
    A = Linearize(loop.diagram, context).A()
    ideal = scenario.platform.ideal
    args = (scenario.admittance.mass[0], scenario.admittance.damping[0], scenario.impedance.stiffness[0],
            compensation, ideal.kp, ideal.kd)
    np.testing.assert_allclose(A, contact_diagram_matrix(*args, k_env=K_T, d_env=D_T, rest_state="reaction"),
                               rtol=0, atol=1e-9)
    bare = build_closed_loop(table_scenario(compensation, friction=False))
    frictionless = Linearize(bare.diagram, bare.create_context()).A()
    assert np.abs(frictionless - A).max() > 1.0  # the test sees friction


def test_contact_jacobian_matches_finite_differences():
    """AutoDiffXd's Jacobian of force_W over the state in stick equals central
    differences of the float law (3-DOF on the table, at a displaced state)."""
    plants = RobotPlants(RobotConfig())
    surface = table_scenario().environment.surface
    state = np.array([0.01, 0.4, 0.6, 0.02, -0.01, 0.03])
    contact = SurfaceContact(plants, surface)

    def force(x):
        context = contact.CreateDefaultContext()
        contact.get_state_input_port().FixValue(context, x)
        return contact.GetOutputPort("force_W").Eval(context)

    h = 1e-7
    numeric = np.column_stack([(force(state + h * e) - force(state - h * e)) / (2 * h) for e in np.eye(6)])
    converted = contact.ToAutoDiffXd()
    context = converted.CreateDefaultContext()
    from pydrake.autodiffutils import InitializeAutoDiff, ExtractGradient
    converted.get_state_input_port().FixValue(context, InitializeAutoDiff(state))
    analytic = ExtractGradient(converted.GetOutputPort("force_W").Eval(context))
    np.testing.assert_allclose(analytic, numeric, rtol=0, atol=1e-6)
    # x = 1.01 m: -(30 * 0.01 + 2 * 0.04) along x, F_n = 1 N upward.
    np.testing.assert_allclose(force(state), [-0.38, 0.0, 1.0], atol=1e-12)
    assert np.abs(analytic[0]).max() > 1.0


def test_a_sliding_run_feels_coulombs_limit_and_the_fast_path_agrees():
    """The desired TCP moves 0.3 m along a table pressed 2 mm deep (F_n = 0.2 N): past
    the stick the tangential force is mu F_n = 0.1 N against the motion, and the
    fast path runs it as the Drake loop."""
    scenario = table_scenario()
    scenario.environment.surface.point = [1.0, 0.0, 0.002]
    scenario.tcp_motion.displacement = [0.3, 0.0, 0.0]
    scenario.tcp_motion.start, scenario.tcp_motion.duration = 0.1, 1.0
    scenario.simulation.duration = 3.0
    drake, fast = simulate(scenario, fast=False), simulate(scenario)
    along, limit = drake.push_force[:, 0], MU * K_ENV * 0.002
    assert along.min() == pytest.approx(-limit, rel=1e-9)  # slides at the limit
    assert np.all(along >= -limit - 1e-12)
    assert np.mean(np.abs(along + limit) < 1e-9) > 0.1  # for a while
    assert drake.q[-1].sum() - drake.q[0].sum() > 0.1  # it slid
    np.testing.assert_allclose(fast.q, drake.q, rtol=0, atol=1e-12)
    np.testing.assert_allclose(fast.push_force, drake.push_force, rtol=0, atol=1e-9)


@pytest.mark.parametrize("change, expected", [
    ({"friction": 0.5}, "friction needs mu > 0 and a tangential spring or damper"),
    ({"tangential_stiffness": 10.0}, "friction needs"),
    ({"friction": -0.1, "tangential_damping": 1.0}, "environment.surface.friction"),
    ({"friction": 0.5, "tangential_stiffness": -1.0}, "environment.surface.tangential_stiffness"),
])
def test_bad_friction_is_refused_in_one_line(change, expected):
    surface = SurfaceConfig(point=[0.99, 0, 0], stiffness=10.0, **change)
    with pytest.raises(ConfigError, match=expected) as error:
        surface.validate()
    assert "\n" not in str(error.value)


def test_drakes_point_contact_refuses_friction():
    scenario = Scenario()
    scenario.environment.contact = "point"
    scenario.environment.surface = SurfaceConfig(point=[0.99, 0, 0], stiffness=10.0, friction=0.5,
                                                 tangential_stiffness=10.0)
    with pytest.raises(ConfigError, match="Drake's pad is frictionless"):
        scenario.validate()


def test_the_float_law_is_surface_force():
    """surface_force_float (the fast path's, in Python scalars) equals surface_force on
    random states: in and out of contact, on and off the pane, in stick and slip."""
    from wbimp_drake.environment.contact import surface_force_float

    rng = np.random.default_rng(24)
    surface = SurfaceConfig(point=[0.5, -0.2, 1.2], normal=[1.0, 0.3, -0.2], stiffness=2000.0, size=[1.6, 1.0])
    point, normal = np.asarray(surface.point), surface.unit_normal()
    axes, half = np.array(surface.axes()), surface.half_size()
    kinds = set()
    for _ in range(400):
        p = point + rng.normal(0.0, [0.02, 0.6, 0.4])
        v, anchor = rng.normal(0.0, 0.3, 3), p + rng.normal(0.0, 0.01, 3)
        gains = [2000.0, 50.0, rng.uniform(0, 3), 0.3, 2000.0, 50.0]
        for bounds, friction in ((None, None), ((axes, half), (*gains[3:], anchor))):
            expected = surface_force(p, v, point, normal, *gains[:2], bounds, gains[2], friction)
            lists = None if bounds is None else (axes.tolist(), half.tolist())
            actual = surface_force_float(p, v, point.tolist(), normal.tolist(), gains, lists,
                                         None if friction is None else anchor)
            np.testing.assert_allclose(actual, expected, rtol=1e-13, atol=1e-12)
            if friction is not None and np.any(expected):
                tangential = expected - normal * (normal @ expected)
                kinds.add(bool(np.linalg.norm(tangential) < 0.3 * abs(normal @ expected) - 1e-9))
        kinds.add("out" if not np.any(expected) else "in")
    assert kinds == {True, False, "in", "out"}  # stick, slip, in and out of contact


def test_the_verdict_reads_the_error_beyond_frictions_load():
    """Stuck, the TCP rests K^-1 F_t off its desired pose along the surface: the
    verdict's error leaves that out (and the normal offset, with or without friction)."""
    import types

    from wbimp_drake.analysis.run_summary import judged_tcp_error, tcp_error_along_surface

    scenario = Scenario()
    scenario.impedance.translation_axes, scenario.impedance.stiffness = "xyz", [100.0, 200.0, 400.0]
    scenario.environment.surface = SurfaceConfig(point=[0.99, 0, 0], normal=[1, 0, 0], stiffness=10.0)
    des = np.array([[1.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0]] * 2)
    log = types.SimpleNamespace(tcp_des=des, push_force=np.array([[-2.0, 1.0, -0.8], [-2.0, 0.0, 0.0]]))
    run = types.SimpleNamespace(tcp_position=np.array([[1.02, 0.005, -0.002], [1.02, 0.001, 0.0]]))
    np.testing.assert_allclose(judged_tcp_error(scenario, log, run), [np.hypot(0.005, 0.002), 0.001], atol=1e-15)
    scenario.environment.surface.friction, scenario.environment.surface.tangential_stiffness = 0.5, 10.0
    # Less K^-1 F = (., 1/200, -0.8/400) along y and z: the first sample's offset is the load's.
    np.testing.assert_allclose(judged_tcp_error(scenario, log, run), [0.0, 0.001], atol=1e-15)
    np.testing.assert_allclose(tcp_error_along_surface(scenario, log, run), [np.hypot(0.005, 0.002), 0.001],
                               atol=1e-15)


@pytest.mark.parametrize("args, expected", [
    (["--set", "environment.surface.friction=0.5"], "environment.surface.friction is 0.5 with tangential_stiffness 0.0"),
    (["--set", "environment.surface.tangential_damping=-2"],
     "environment.surface.tangential_damping must be a finite number >= 0, got -2.0"),
])
def test_wbimp_run_refuses_bad_friction_in_one_line(tmp_path, capsys, monkeypatch, args, expected):
    from test_bad_input import ROOT, check_refused

    monkeypatch.chdir(ROOT)
    out = tmp_path / "out"
    wall = ["--set", "environment.surface.stiffness=100", "--set", "environment.surface.point=[0.99, 0, 0]"]
    check_refused(capsys, ["run", "diagrams/fig4_linear3dof.yaml", *wall, *args, "--no-html", "--out", str(out)],
                  out, expected)
