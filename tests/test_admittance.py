import numpy as np
import pytest

from pydrake.autodiffutils import AutoDiffXd
from pydrake.systems.primitives import Linearize

from wbimp_drake.control.admittance import AdmittanceSystem, AdmittanceSystem_
from wbimp_drake.common.errors import ConfigError

MASS = np.array([2.0, 3.0, 0.5])
DAMPING = np.array([1.0, 0.5, 4.0])


def make(max_force=()):
    system = AdmittanceSystem(mass=MASS, damping=DAMPING, max_force=max_force)
    context = system.CreateDefaultContext()
    return system, context


def test_ports_and_sizes():
    system, _ = make()
    assert system.num_input_ports() == 2
    assert system.num_output_ports() == 4
    assert system.get_m_adm_output_port().size() == 3
    assert system.get_tau_virt_input_port().get_name() == "tau_virt"
    assert system.get_tau_ext_input_port().get_name() == "tau_ext"
    for port, name in [
        (system.get_r_des_output_port(), "r_des"),
        (system.get_rd_des_output_port(), "rd_des"),
        (system.get_rdd_des_output_port(), "rdd_des"),
    ]:
        assert port.get_name() == name
        assert port.size() == 3
    assert system.num_continuous_states() == 6


def test_outputs_match_eq_18():
    system, context = make()
    r, rd = np.array([0.1, -0.2, 0.3]), np.array([0.4, 0.5, -0.6])
    tau_virt, tau_ext = np.array([1.0, 2.0, 3.0]), np.array([-0.5, 0.0, 1.0])
    context.SetContinuousState(np.concatenate([r, rd]))
    system.get_tau_virt_input_port().FixValue(context, tau_virt)
    system.get_tau_ext_input_port().FixValue(context, tau_ext)
    np.testing.assert_allclose(system.get_r_des_output_port().Eval(context), r, atol=0)
    np.testing.assert_allclose(system.get_rd_des_output_port().Eval(context), rd, atol=0)
    # By hand: rdd = (tau_virt + tau_ext - D rd) / M.
    expected = np.array([(0.5 - 0.4) / 2.0, (2.0 - 0.25) / 3.0, (4.0 + 2.4) / 0.5])
    np.testing.assert_allclose(system.get_rdd_des_output_port().Eval(context), expected, rtol=1e-15)
    derivatives = system.EvalTimeDerivatives(context).CopyToVector()
    np.testing.assert_allclose(derivatives, np.concatenate([rd, expected]), rtol=1e-15)


def test_unconnected_tau_ext_counts_as_zero():
    system, context = make()
    system.get_tau_virt_input_port().FixValue(context, [2.0, 3.0, 0.5])
    np.testing.assert_allclose(system.get_rdd_des_output_port().Eval(context), [1.0, 1.0, 1.0])


def test_velocity_limit_saturates_the_force():
    system, context = make(max_force=[1.0, 1.0, 1.0])
    system.get_tau_virt_input_port().FixValue(context, [10.0, -10.0, 0.5])
    np.testing.assert_allclose(
        system.get_rdd_des_output_port().Eval(context), [1.0 / 2.0, -1.0 / 3.0, 0.5 / 0.5]
    )
    # K_i = 1/d_i of eq. (8): the steady speed under the maximum force.
    np.testing.assert_allclose(system.max_velocity(), 1.0 / DAMPING)


def test_steady_state_speed_respects_the_limit():
    from pydrake.systems.analysis import Simulator

    system, _ = make(max_force=[2.0, 2.0, 2.0])
    simulator = Simulator(system)
    context = simulator.get_mutable_context()
    system.get_tau_virt_input_port().FixValue(context, [100.0, 100.0, 100.0])
    simulator.AdvanceTo(60.0)
    rd = context.get_continuous_state_vector().CopyToVector()[3:]
    np.testing.assert_allclose(rd, 2.0 / DAMPING, rtol=1e-4)


def test_parameters_live_in_the_context():
    system, context = make()
    system.set_mass(context, [1.0, 1.0, 1.0])
    system.set_damping(context, [0.0, 0.0, 0.0])
    system.get_tau_virt_input_port().FixValue(context, [1.0, 2.0, 3.0])
    context.SetContinuousState([0, 0, 0, 1, 1, 1])
    np.testing.assert_allclose(system.get_rdd_des_output_port().Eval(context), [1.0, 2.0, 3.0])


def test_scalar_conversion():
    system, _ = make(max_force=[5.0, 5.0, 5.0])
    converted = system.ToAutoDiffXd()
    assert isinstance(converted, AdmittanceSystem_[AutoDiffXd])
    assert converted.max_velocity() == pytest.approx(system.max_velocity())


def test_linearize_matches_the_analytic_jacobian():
    system, context = make()
    system.get_tau_virt_input_port().FixValue(context, np.zeros(3))
    system.get_tau_ext_input_port().FixValue(context, np.zeros(3))
    linear = Linearize(
        system,
        context,
        input_port_index=system.get_tau_virt_input_port().get_index(),
        output_port_index=system.get_rdd_des_output_port().get_index(),
    )
    zero, eye = np.zeros((3, 3)), np.eye(3)
    A = np.block([[zero, eye], [zero, -np.diag(DAMPING / MASS)]])
    B = np.vstack([zero, np.diag(1.0 / MASS)])
    np.testing.assert_allclose(linear.A(), A, atol=1e-15)
    np.testing.assert_allclose(linear.B(), B, atol=1e-15)
    np.testing.assert_allclose(linear.C(), np.hstack([zero, -np.diag(DAMPING / MASS)]), atol=1e-15)
    np.testing.assert_allclose(linear.D(), np.diag(1.0 / MASS), atol=1e-15)


@pytest.mark.parametrize(
    "mass, damping, max_force, match",
    [
        ([0.0], [1.0], [], r"admittance.mass\[0\] must be > 0, got 0.0"),
        ([-1.0], [1.0], [], r"admittance.mass\[0\] must be > 0, got -1.0"),
        ([1.0], [-0.1], [], r"admittance.damping\[0\] must be >= 0, got -0.1"),
        ([np.nan], [1.0], [], r"admittance.mass\[0\] must be finite, got nan"),
        ([1.0], [np.inf], [], r"admittance.damping\[0\] must be finite, got inf"),
        ([1.0, 2.0], [1.0], [], r"admittance.damping must have 2 entries"),
        ([1.0], [1.0], [0.0], r"admittance.max_force\[0\] must be > 0, got 0.0"),
    ],
)
def test_bad_parameters_are_named(mass, damping, max_force, match):
    with pytest.raises(ConfigError, match=match):
        AdmittanceSystem(mass=mass, damping=damping, max_force=max_force)


def test_setting_a_bad_mass_in_a_context_is_refused():
    system, context = make()
    with pytest.raises(ConfigError, match=r"admittance.mass\[1\] must be > 0"):
        system.set_mass(context, [1.0, -2.0, 1.0])
