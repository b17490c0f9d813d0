"""The surface contact: its law by hand, its system's ports and outputs, and the closed
loop pressing on a wall against a hand derivation (tests/linear3dof_contact.py)."""

import numpy as np
import pytest

from pydrake.autodiffutils import AutoDiffXd
from pydrake.systems.primitives import Linearize

from linear3dof_contact import contact_diagram_matrix
from wbimp_drake import RobotConfig, RobotPlants, Scenario, build_closed_loop
from wbimp_drake.common.errors import ConfigError
from wbimp_drake.environment.builder import base_pressing_direction
from wbimp_drake.environment.config import SurfaceConfig
from wbimp_drake.environment.contact import SurfaceContact, surface_force

WALL_X, K_ENV, D_ENV, K_BASE = 0.99, 10.0, 1.0, 2.0


def wall_scenario(rest_state, compensation=True):
    """The default 3-DOF robot (TCP at x = 1 m, K = 1 N/m) with a wall 1 cm before its TCP."""
    scenario = Scenario()
    scenario.impedance.compensation = compensation
    environment = scenario.environment
    environment.surface = SurfaceConfig(point=[WALL_X, 0.0, 0.0], normal=[2.0, 0.0, 0.0],
                                        stiffness=K_ENV, damping=D_ENV)
    environment.rest_state = rest_state
    environment.base_stiffness = [K_BASE]
    return scenario.validate()


def test_surface_force_by_hand():
    point, normal = np.zeros(3), np.array([0.0, 0.0, -1.0])  # a table top, pressed downward
    p, v = np.array([0.3, 0.1, -0.02]), np.array([0.5, 0.0, -0.1])
    # delta = 0.02 m, delta' = 0.1 m/s: F = -n (100 * 0.02 + 5 * 0.1) = (0, 0, 2.5) N
    np.testing.assert_allclose(surface_force(p, v, point, normal, 100.0, 5.0), [0.0, 0.0, 2.5], atol=1e-15)
    assert not np.any(surface_force(-p, v, point, normal, 100.0, 5.0))  # out of contact
    # Leaving fast: k delta + d delta' < 0 would pull; the surface never pulls.
    assert not np.any(surface_force(p, -10.0 * v, point, normal, 100.0, 5.0))


def test_surface_contact_outputs_and_scalar_conversion():
    plants = RobotPlants(RobotConfig())
    surface = SurfaceConfig(point=[WALL_X, 0.0, 0.0], normal=[1.0, 0.0, 0.0], stiffness=K_ENV, damping=D_ENV)
    contact = SurfaceContact(plants, surface)
    assert [contact.get_output_port(i).get_name() for i in range(4)] == [
        "spatial_forces", "force_W", "tau_ext_r", "penetration"]
    context = contact.CreateDefaultContext()
    state = np.array([0.1, 0.5, 0.42, 0.2, -0.1, 0.0])  # x = 1.02 m, xd = 0.1 m/s
    contact.get_state_input_port().FixValue(context, state)
    expected = -(K_ENV * (1.02 - WALL_X) + D_ENV * 0.1)
    np.testing.assert_allclose(contact.GetOutputPort("force_W").Eval(context), [expected, 0, 0], atol=1e-12)
    np.testing.assert_allclose(contact.GetOutputPort("tau_ext_r").Eval(context), [expected], atol=1e-12)
    np.testing.assert_allclose(contact.GetOutputPort("penetration").Eval(context), [1.02 - WALL_X], atol=1e-12)
    (applied,) = contact.GetOutputPort("spatial_forces").Eval(context)
    np.testing.assert_allclose(applied.F_Bq_W.translational(), [expected, 0, 0], atol=1e-12)
    contact.set_stiffness(context, 2 * K_ENV, 0.0)
    np.testing.assert_allclose(contact.GetOutputPort("force_W").Eval(context)[0], -2 * K_ENV * 0.03, atol=1e-12)
    converted = contact.ToAutoDiffXd()
    ad_context = converted.CreateDefaultContext()
    converted.get_state_input_port().FixValue(ad_context, np.array([AutoDiffXd(x) for x in state]))
    value = converted.GetOutputPort("force_W").Eval(ad_context)
    assert value[0].value() == pytest.approx(expected)


@pytest.mark.parametrize("compensation", [True, False])
@pytest.mark.parametrize("rest_state", ["reaction", "base_spring", "projection"])
def test_wall_loop_matches_hand_derivation(rest_state, compensation):
    scenario = wall_scenario(rest_state, compensation)
    loop = build_closed_loop(scenario)
    context = loop.create_context()
    assert loop.diagram.EvalTimeDerivatives(context).CopyToVector() == pytest.approx(0.0, abs=1e-9)
    A = Linearize(loop.diagram, context).A()
    ideal = scenario.platform.ideal
    expected = contact_diagram_matrix(
        scenario.admittance.mass[0], scenario.admittance.damping[0], scenario.impedance.stiffness[0],
        compensation, ideal.kp, ideal.kd, k_env=K_ENV, d_env=D_ENV, rest_state=rest_state, k_base=K_BASE)
    np.testing.assert_allclose(A, expected, rtol=0, atol=1e-9)
    # The TCP presses: at rest the wall's force balances the impedance's spring.
    contact = loop.systems.environment.contact
    contact_context = contact.GetMyContextFromRoot(context)
    delta = contact.GetOutputPort("penetration").Eval(contact_context)[0]
    force = contact.GetOutputPort("force_W").Eval(contact_context)[0]
    assert delta > 0
    assert force == pytest.approx(-K_ENV * delta, rel=1e-9)
    x = loop.plant.GetPositions(loop.plant.GetMyContextFromRoot(context)).sum()
    assert -force == pytest.approx(scenario.impedance.stiffness[0] * (1.0 - x), rel=1e-6)


def test_hand_derivation_sees_the_wall():
    """The hand model is not blind to the wall: without it the matrices differ."""
    with_wall = contact_diagram_matrix(1.0, 1.0, 1.0, True, 400.0, 50.0, k_env=K_ENV, d_env=D_ENV,
                                       rest_state="reaction")
    without = contact_diagram_matrix(1.0, 1.0, 1.0, True, 400.0, 50.0, k_env=0.0, d_env=0.0,
                                     rest_state="reaction")
    assert np.abs(with_wall - without).max() > 1.0


def test_paper_admittance_has_no_rest_state_against_a_wall():
    loop = build_closed_loop(wall_scenario("none"))
    with pytest.raises(ConfigError, match="no rest state"):
        loop.create_context()


def test_pressing_direction_in_base_coordinates():
    """n_r = J_b^T n: the 3-DOF base moves along x only."""
    plants = RobotPlants(RobotConfig())
    np.testing.assert_allclose(base_pressing_direction(plants, np.array([0.6, 0.8, 0.0])), [0.6], atol=1e-12)
    np.testing.assert_allclose(base_pressing_direction(plants, np.array([0.0, 0.0, -1.0])), [0.0], atol=1e-12)
