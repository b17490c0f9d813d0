"""Delay, bandwidth and classic margins (wbimp_drake.analysis.margins): against the
3-DOF loop's quasi-polynomial by hand, Pade loops of rising order, brute force on
the delay and the lag-platform verdicts on Justin."""

import numpy as np
import pytest
import sympy

from wbimp_drake.analysis.margins import (
    BandwidthSweep,
    MarginSweep,
    classic_margins,
    crossing_delays,
    loop_gain_margin,
    pade_delay_margin,
)
from wbimp_drake.analysis.stability import analyze
from wbimp_drake.scenario.loading import preset

from linear3dof_analytic import D_QQ, J_Q, M_QQ, M_QR


def _linear_lag(stiffness, bandwidth):
    scenario = preset("linear3dof")
    scenario.platform.kind = "lag"
    scenario.platform.lag.bandwidth = bandwidth
    scenario.impedance.stiffness = [stiffness]
    return scenario


def hand_delay_margin(stiffness, bandwidth, m_adm, d_adm, compensation):
    """The 3-DOF loop on the lag platform with a delay tau, in Laplace variables
    (r, q1, q2, r_des) and E = e^(-s tau):

        m s^2 r_des + d s r_des + K x = 0                          (admittance)
        s^2 r + w s r - w E s r_des = 0                            (lag, delayed rd_des)
        M_qq s^2 q + M_qr s^2 r + K J_q x + D_qq s q - c M_qr s^2 r_des = 0

    with x = r + q1 + q2. Its determinant is P(s) + E Q(s); a root at s = j w needs
    |P(j w)| = |Q(j w)| and e^(-j w tau) = -P(j w) / Q(j w).
    """
    s, E, w = sympy.symbols("s E w")
    K, c, m, d, wv = (sympy.nsimplify(v) for v in (stiffness, float(compensation), m_adm,
                                                   d_adm, bandwidth))
    Mqq, Mqr, Dqq, Jq = (sympy.Matrix(np.asarray(x).tolist()).applyfunc(sympy.nsimplify)
                         for x in (M_QQ, M_QR, D_QQ, J_Q))
    rows = [[K, K, K, m * s**2 + d * s],
            [s**2 + wv * s, 0, 0, -wv * E * s]]
    for i in range(2):
        rows.append([Mqr[i] * s**2 + K * Jq[i]]
                    + [Mqq[i, j] * s**2 + Dqq[i, j] * s + K * Jq[i] for j in range(2)]
                    + [-c * Mqr[i] * s**2])
    determinant = sympy.expand(sympy.Matrix(rows).det(method="berkowitz"))
    P, Q = (sympy.Poly(determinant.coeff(E, k), s) for k in (0, 1))
    poles = [r for r in np.roots([float(x) for x in (P + Q).all_coeffs()]) if abs(r) > 1e-9]
    assert max(p.real for p in poles) < 0, "the delay-free loop must be stable"
    jw = sympy.I * w
    F = sympy.Poly(sympy.expand(P.as_expr().subs(s, jw) * P.as_expr().subs(s, -jw)
                                - Q.as_expr().subs(s, jw) * Q.as_expr().subs(s, -jw)), w)
    crossings = [r.real for r in np.roots([complex(x) for x in F.all_coeffs()])
                 if abs(r.imag) < 1e-9 and r.real > 1e-9]
    delays = []
    for wc in crossings:
        ratio = complex(-P.eval(1j * wc) / Q.eval(1j * wc))
        delays.append(np.mod(-np.angle(ratio), 2 * np.pi) / wc)
    return min(delays, default=np.inf)


# (K, bandwidth, m_adm, d_adm, compensation)
HAND_CASES = [
    (1.0, 5.0, 0.1, 0.01, True),
    (10.0, 5.0, 1.0, 0.05, False),
    (10.0, 20.0, 0.5, 0.02, True),
    (100.0, 5.0, 2.0, 0.05, True),
]


@pytest.mark.parametrize("stiffness, bandwidth, m_adm, d_adm, compensation", HAND_CASES)
def test_delay_margin_matches_the_hand_quasi_polynomial(stiffness, bandwidth, m_adm, d_adm,
                                                        compensation):
    expected = hand_delay_margin(stiffness, bandwidth, m_adm, d_adm, compensation)
    assert np.isfinite(expected)
    margins = MarginSweep(_linear_lag(stiffness, bandwidth))
    np.testing.assert_allclose(margins.delay_margin_at(m_adm, d_adm, compensation), expected,
                               rtol=0, atol=1e-6)


def test_crossing_delay_of_a_first_order_loop_by_hand():
    # y = -2 / (s + 1) u, u = e^(-s tau) y: |G(j w)| = 1 at w = sqrt(3), where
    # arg G = pi - pi / 3, so tau = (2 pi / 3) / sqrt(3).
    A, B, C, D = (np.array([[[x]]]) for x in (-1.0, 1.0, -2.0, 0.0))
    np.testing.assert_allclose(crossing_delays(A, B, C, D), [2 * np.pi / 3 / np.sqrt(3)],
                               rtol=1e-10)


@pytest.fixture(scope="module")
def justin_lag():
    scenario = preset("justin")
    scenario.platform.kind = "lag"
    scenario.platform.lag.bandwidth = 20.0
    return MarginSweep(scenario)


def test_justin_margin_lies_between_the_lag_platform_verdicts(justin_lag):
    """wbimp reproduce: at 20 rad/s and Table 3's admittance, 0.1 s of delay is
    stable and 0.4 s is not."""
    margin = justin_lag.delay_margin_at(7.5, 24.0, True)
    assert 0.1 < margin < 0.4


def test_pade_margins_converge_to_the_crossing_as_the_order_rises(justin_lag):
    exact = justin_lag.delay_margin_at(7.5, 24.0, True)
    matrices = justin_lag.broken.linearize_at(7.5, 24.0, True)
    structural = justin_lag.sweep.pole_filter.structural_basis.shape[1]
    errors = [abs(pade_delay_margin(*matrices, order, structural) - exact)
              for order in (1, 2, 3, 5, 8)]
    assert errors[0] > 1e-2  # first order is visibly off (0.242 s against 0.209 s)
    assert all(later <= earlier * 1.01 + 1e-9 for earlier, later in zip(errors, errors[1:]))
    assert errors[-1] < 1e-6


@pytest.mark.parametrize("compensation", [False, True])
def test_margin_grid_agrees_with_brute_force_on_a_random_subsample(justin_lag, compensation):
    m_values, d_values = np.geomspace(0.5, 30.0, 8), np.geomspace(1.0, 100.0, 8)
    grid = justin_lag.delay_margins(m_values, d_values, compensation)
    structural = justin_lag.sweep.pole_filter.structural_basis.shape[1]
    rng = np.random.default_rng(7 + compensation)
    compared = []
    for i, j in zip(rng.integers(8, size=4), rng.integers(8, size=4)):
        matrices = justin_lag.broken.linearize_at(m_values[i], d_values[j], compensation)
        brute = pade_delay_margin(*matrices, 8, structural, tau_max=10.0)
        np.testing.assert_allclose(min(grid[i, j], 10.0), min(brute, 10.0), rtol=0, atol=1e-3)
        compared.append(grid[i, j])
    if compensation:  # finite margins, not only the 0 of a loop unstable without delay
        assert sum(0 < margin < 10 for margin in compared) >= 3, compared


def test_bandwidth_margin_separates_stable_from_unstable_platforms():
    """Where compensation stops being enough (tests/test_platform_lag.py): at K = 1/32
    N/m, m_adm = 1, d_adm = 1/64, a 0.125 rad/s platform is unstable, 1 rad/s is not."""
    scenario = _linear_lag(1 / 32, 5.0)
    sweep = BandwidthSweep(scenario)
    margin = sweep.margins(np.array([1.0, 2.0]), np.array([1 / 64, 0.5]), True)[0, 0]
    assert 0.125 < margin < 1.0
    for factor, stable in ((1.001, True), (0.999, False)):
        sweep.set_bandwidth(margin * factor)
        report = analyze(sweep.sweep.linearize_at(1.0, 1 / 64, True), sweep.sweep.pole_filter)
        assert (report.max_real < 0) == stable, (factor, report.max_real)


def test_classic_margins_of_the_siso_loop_agree_with_the_crossing_and_the_gain_scan():
    margins = MarginSweep(_linear_lag(10.0, 5.0))
    classic = classic_margins(margins, 1.0, 0.05, False)
    assert classic.method.startswith("SISO")
    assert classic.loci.shape == (classic.frequencies.size, 1)
    # python-control's phase margin at its crossover is the exact delay margin
    np.testing.assert_allclose(np.radians(classic.phase_margin) / classic.crossover,
                               classic.delay_margin, rtol=1e-6)
    A, B, C, D = margins.broken.linearize_at(1.0, 0.05, False)
    expected_gain = loop_gain_margin(margins, A, B, C, D)
    if np.isfinite(classic.gain_margin) and classic.gain_margin > 1:
        np.testing.assert_allclose(classic.gain_margin, expected_gain, rtol=1e-6)
    else:
        assert not np.isfinite(expected_gain)


def test_classic_margins_of_justin_use_eigenvalue_loci(justin_lag):
    classic = classic_margins(justin_lag, 7.5, 24.0, True)
    assert classic.method == "MIMO: eigenvalue loci"
    assert classic.loci.shape == (classic.frequencies.size, 3)
    np.testing.assert_allclose(classic.delay_margin, justin_lag.delay_margin_at(7.5, 24.0, True),
                               rtol=1e-9)
    np.testing.assert_allclose(np.radians(classic.phase_margin) / classic.crossover,
                               classic.delay_margin, rtol=1e-9)
    assert classic.gain_margin > 1.0
