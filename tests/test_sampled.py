"""Sampled-data verdicts (wbimp_drake.analysis.sampled): the exact zero-order hold,
the broken loop, the fast grid, and the 1 kHz simulation they predict."""

import dataclasses

import numpy as np
import pytest
import scipy.linalg

from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ZeroOrderHold

from wbimp_drake.analysis.admittance_sweep import AdmittanceSweep
from wbimp_drake.analysis.broken_loop import close_loop, destinations
from wbimp_drake.analysis.sampled import (
    SampledSweep,
    batched_expm,
    sampled_matrix,
    zero_order_hold,
)
from wbimp_drake.analysis.stability import analyze
from wbimp_drake.loop.closed_loop import add_closed_loop
from wbimp_drake.scenario.loading import preset


def test_batched_expm_matches_scipy_over_many_scales():
    rng = np.random.default_rng(3)
    M = rng.normal(size=(300, 9, 9)) * np.geomspace(1e-4, 20.0, 300)[:, None, None]
    expected = np.stack([scipy.linalg.expm(m) for m in M])
    scale = np.maximum(1.0, np.abs(expected).max(axis=(1, 2)))[:, None, None]
    np.testing.assert_allclose(batched_expm(M) / scale, expected / scale, rtol=0, atol=1e-11)


def test_zero_order_hold_of_a_scalar_by_hand():
    a, b, T = -3.0, 2.0, 0.2
    Phi, Gamma = zero_order_hold(np.array([[a]]), np.array([[b]]), T)
    np.testing.assert_allclose(Phi, [[np.exp(a * T)]], rtol=1e-13)
    np.testing.assert_allclose(Gamma, [[(np.exp(a * T) - 1.0) / a * b]], rtol=1e-13)


def test_computation_delay_gives_the_hand_characteristic_polynomial():
    # x' = a x + b u, u = k x computed one period before it is applied:
    # x_{k+1} = Phi x_k + Gamma k x_{k-1}, so z^2 - Phi z - Gamma k = 0.
    a, b, k, T = 0.5, 1.0, -2.0, 0.1
    Phi, Gamma = zero_order_hold(np.array([[a]]), np.array([[b]]), T)
    F = sampled_matrix(Phi, Gamma, np.array([[k]]), np.zeros((1, 1)), delay=True, held=[])
    expected = np.roots([1.0, -Phi[0, 0], -Gamma[0, 0] * k])
    np.testing.assert_allclose(np.sort_complex(np.linalg.eigvals(F)), np.sort_complex(expected),
                               atol=1e-12)


@pytest.fixture(scope="module")
def linear_sweep():
    return AdmittanceSweep(preset("linear3dof"))


def _lag_scenario(delay):
    scenario = preset("linear3dof")
    scenario.platform.kind = "lag"
    scenario.platform.lag.bandwidth = 5.0
    scenario.platform.lag.delay = delay
    return scenario


@pytest.mark.parametrize("platform", ["ideal", "lag", "lag_delay"])
def test_broken_loop_closes_to_the_continuous_linearization(linear_sweep, platform):
    sweep = linear_sweep if platform == "ideal" else AdmittanceSweep(
        _lag_scenario(0.1 if platform == "lag_delay" else 0.0))
    sampled = SampledSweep(sweep, 0.001)
    for m_adm, d_adm, compensation in [(0.2, 3.0, False), (4.0, 0.05, True)]:
        A, B, C, D = sampled.broken.linearize_at(m_adm, d_adm, compensation)
        np.testing.assert_allclose(close_loop(A, B, C, D),
                                   sweep.linearize_at(m_adm, d_adm, compensation), atol=1e-9)


@pytest.mark.parametrize("delay", [False, True])
@pytest.mark.parametrize("platform", ["ideal", "lag_delay"])
def test_fast_grid_matches_per_point_discretization(linear_sweep, platform, delay):
    sweep = linear_sweep if platform == "ideal" else AdmittanceSweep(_lag_scenario(0.1))
    sampled = SampledSweep(sweep, 0.02, delay=delay)
    m_values, d_values = np.geomspace(0.01, 10.0, 7), np.geomspace(0.01, 10.0, 6)
    for compensation in (False, True):
        fast = sampled.rates(m_values, d_values, compensation)
        exact = sampled.rates_exact(m_values, d_values, compensation)
        np.testing.assert_allclose(fast, exact, rtol=1e-7, atol=1e-7)


def test_justin_fast_grid_matches_per_point_on_a_subgrid():
    sweep = AdmittanceSweep(preset("justin"))
    sampled = SampledSweep(sweep, 0.001)
    m_values, d_values = np.geomspace(0.5, 30.0, 3), np.geomspace(1.0, 100.0, 2)
    fast = sampled.rates(m_values, d_values, False)
    exact = sampled.rates_exact(m_values, d_values, False)
    np.testing.assert_allclose(fast, exact, rtol=1e-7, atol=1e-7)


def test_fast_sampling_approaches_the_continuous_poles(linear_sweep):
    sampled = SampledSweep(linear_sweep, 1e-6)
    for m_adm, d_adm, compensation in [(0.1, 0.1, False), (1.0, 1.0, True), (0.05, 2.0, True)]:
        continuous = analyze(linear_sweep.linearize_at(m_adm, d_adm, compensation),
                             linear_sweep.pole_filter).max_real
        np.testing.assert_allclose(sampled.rate_at(m_adm, d_adm, compensation), continuous,
                                   rtol=1e-3, atol=1e-4)


def _held_loop(sweep, period, delay):
    """The closed loop with the controller's outputs held: by the loop's own holds
    (``control_period``), or with ``delay`` by two holds in series on each output."""
    builder = DiagramBuilder()
    if not delay:
        systems = add_closed_loop(builder, scenario=sweep.scenario, control_period=period)
        return builder.Build(), systems, list(zip(systems.holds, ("tau_virt", "tau_q", "tau_comp")))
    systems = add_closed_loop(builder, scenario=sweep.scenario)
    holds = []
    for port in (systems.controller.get_tau_virt_output_port(),
                 systems.controller.get_tau_q_output_port()):
        first = builder.AddSystem(ZeroOrderHold(period, port.size()))
        second = builder.AddSystem(ZeroOrderHold(period, port.size()))
        for destination in destinations(builder, port):
            builder.Disconnect(port, destination)
            builder.Connect(second.get_output_port(), destination)
        builder.Connect(port, first.get_input_port())
        builder.Connect(first.get_output_port(), second.get_input_port())
        holds += [(first, port.get_name()), (second, port.get_name())]
    return builder.Build(), systems, holds


def _simulated_growth(sweep, period, m_adm, d_adm, compensation, duration, delay=False):
    """|deviation(end)| / |deviation(0)| of the held simulation from a small push off
    the rest state, measured on the deciding coordinates."""
    diagram, systems, holds = _held_loop(sweep, period, delay)
    context = diagram.CreateDefaultContext()
    rest = sweep.context.get_continuous_state_vector().CopyToVector()
    keep = sweep.pole_filter.keep
    push = keep @ np.random.default_rng(1).normal(size=keep.shape[1])
    push *= 1e-4 / np.abs(push).max()
    context.SetContinuousState(rest + push)
    sweep.set_point(m_adm, d_adm, compensation)
    admittance = systems.admittance.GetMyMutableContextFromRoot(context)
    systems.admittance.set_mass(admittance, m_adm * sweep.mass_ratio)
    systems.admittance.set_damping(admittance, d_adm * sweep.damping_ratio)
    systems.controller.set_compensation(
        systems.controller.GetMyMutableContextFromRoot(context), compensation)
    for hold, port in holds:
        value = sweep.loop.controller.GetOutputPort(port).Eval(
            sweep.loop.controller.GetMyContextFromRoot(sweep.context))
        hold.GetMyMutableContextFromRoot(context).SetDiscreteState(value)
    simulator = Simulator(diagram, context)
    integrator = simulator.get_mutable_integrator()
    integrator.set_maximum_step_size(period)
    integrator.set_target_accuracy(1e-6)
    simulator.AdvanceTo(duration)
    end = context.get_continuous_state_vector().CopyToVector() - rest
    return np.linalg.norm(keep.T @ end) / np.linalg.norm(keep.T @ push)


def _linear(stiffness=100.0, joint_damping=(1.0, 1.0)):
    scenario = preset("linear3dof")
    scenario.impedance.stiffness = [stiffness]
    scenario.impedance.joint_damping = list(joint_damping)
    return AdmittanceSweep(scenario)


def _justin():
    return AdmittanceSweep(preset("justin"))


# (loop, control period, m_adm, d_adm, compensation, simulated seconds)
SIMULATED_CASES = {
    # a light joint with high damping (a pole near -1e4 1/s): the continuous verdict is
    # stable, the 1 kHz one unstable, as with TIAGo's wrist in issue 13
    "3dof_stiff_joints_1khz": (lambda: _linear(1.0, (5000.0, 5000.0)), 0.001, 1.0, 1.0, True, 0.01),
    "3dof_compensated_1khz": (_linear, 0.001, 1.0, 20.0, True, 1.5),
    "3dof_uncompensated_1khz": (_linear, 0.001, 0.01, 0.01, False, 0.75),
    # a long control period: continuous stable, sampled unstable
    "3dof_compensated_33hz": (_linear, 0.03, 0.1, 2.0, True, 1.0),
    "justin_compensated_1khz": (_justin, 0.001, 7.5, 24.0, True, 1.5),
    "justin_uncompensated_1khz": (_justin, 0.001, 0.5, 1.0, False, 0.3),
}
DISAGREEING = ("3dof_stiff_joints_1khz", "3dof_compensated_33hz")


@pytest.mark.parametrize("case", sorted(SIMULATED_CASES))
def test_sampled_verdict_predicts_the_simulation(case):
    make, period, m_adm, d_adm, compensation, duration = SIMULATED_CASES[case]
    sweep = make()
    rate = SampledSweep(sweep, period).rate_at(m_adm, d_adm, compensation)
    assert abs(rate) * duration > 1.4  # a verdict the simulation can tell apart
    growth = _simulated_growth(sweep, period, m_adm, d_adm, compensation, duration)
    assert (growth > 1.0) == (rate > 0.0), (rate, growth)


@pytest.mark.parametrize("case", DISAGREEING)
def test_the_cases_include_continuous_and_sampled_verdicts_that_differ(case):
    make, period, m_adm, d_adm, compensation, _ = SIMULATED_CASES[case]
    sweep = make()
    continuous = analyze(sweep.linearize_at(m_adm, d_adm, compensation), sweep.pole_filter)
    assert continuous.max_real < -0.1
    assert SampledSweep(sweep, period).rate_at(m_adm, d_adm, compensation) > 1.0


def test_computation_delay_predicts_two_holds_in_series():
    """At 100 Hz, (m_adm, d_adm) = (0.0316, 1.73), K = 100 N/m: stable when the output
    is applied at once, unstable one period late; the simulation agrees on both."""
    sweep = _linear()
    m_adm, d_adm = 0.0316, 1.73
    for delay in (False, True):
        rate = SampledSweep(sweep, 0.01, delay=delay).rate_at(m_adm, d_adm, True)
        assert (rate > 1.0) if delay else (rate < -1.0), (delay, rate)
        growth = _simulated_growth(sweep, 0.01, m_adm, d_adm, True, 1.5, delay=delay)
        assert (growth > 1.0) == delay, (delay, rate, growth)
