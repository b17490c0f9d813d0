"""The numerical validity guard: no verdict where double precision cannot resolve one."""

import numpy as np
import pytest

from wbimp_drake.analysis.polemap import compute_polemap
from wbimp_drake.analysis.resolution import guarded, max_real_and_uncertainty, unresolved
from wbimp_drake.scenario.loading import preset
from wbimp_drake.scenario.schema import GridConfig


def test_a_well_scaled_matrix_is_resolved_to_near_roundoff():
    A = np.array([[-1.0, 2.0], [0.0, -3.0]])
    value, uncertainty = max_real_and_uncertainty(A[None])
    assert value[0] == pytest.approx(-1.0, abs=1e-14)
    assert 0 < uncertainty[0] < 1e-10
    assert not unresolved(value, uncertainty, 1e-8)[0]


def test_a_non_finite_matrix_is_unresolved_without_a_warning():
    A = np.array([[np.inf, 0.0], [0.0, -1.0]])
    value, mask = guarded(*max_real_and_uncertainty(A[None]), 1e-8)
    assert mask[0] and np.isnan(value[0])


def test_a_value_inside_the_band_is_marginal_not_unresolved():
    value, uncertainty = np.array([1e-12, 5e-9, 0.5]), np.array([1e-14, 1e-8, 1e-3])
    assert unresolved(value, uncertainty, 1e-8).tolist() == [False, True, False]


def _linear(m_lo, m_hi, n_m, d_lo, d_hi, n_d, stiffness=None):
    scenario = preset("linear3dof")
    scenario.polemap.m_adm = GridConfig(lo=m_lo, hi=m_hi, n=n_m)
    scenario.polemap.d_adm = GridConfig(lo=d_lo, hi=d_hi, n=n_d)
    if stiffness is not None:
        scenario.impedance.stiffness = [stiffness]
    return scenario.validate()


@pytest.mark.parametrize("exact", [False, True])
def test_an_admittance_far_faster_than_the_plant_gets_no_verdict(exact):
    """m_adm = 1e-12: fast and exact gave [7.6, -0.004, 3.09, 21.46] and
    [32.4, -0.002, 15.1, -0.003] without compensation; at 1e-8 both agree."""
    light = compute_polemap(_linear(1e-12, 1e-12, 1, 0.1, 1.0, 4), exact=exact,
                            show_progress=False)
    assert light.unresolved[False].all()
    assert np.isnan(light.max_real_uncompensated).all()
    assert light.unstable_share(False) == 0.0
    resolved = compute_polemap(_linear(1e-8, 1e-8, 1, 0.1, 1.0, 4), exact=exact,
                               show_progress=False)
    assert not resolved.unresolved[False].any() and not resolved.unresolved[True].any()
    np.testing.assert_allclose(resolved.max_real_uncompensated[0], [0.217, -0.074, -0.136, -0.164],
                               atol=2e-3)


def test_a_huge_stiffness_gives_no_confident_unstable_map():
    """K = 1e12 reported 100 % unstable with compensation, fast and exact 1e4 apart."""
    polemap = compute_polemap(_linear(0.05, 5.0, 3, 0.05, 5.0, 3, stiffness=1e12),
                              show_progress=False)
    assert polemap.unresolved[True].mean() > 0.5
    assert polemap.unstable_share(True) < 0.5


@pytest.mark.parametrize("stiffness, m_lo", [(1e12, 0.05), (1.0, 1e-12)])
def test_where_both_paths_give_a_verdict_they_give_the_same(stiffness, m_lo):
    scenario = _linear(m_lo, 5.0, 5, 0.05, 5.0, 5, stiffness=stiffness)
    fast = compute_polemap(scenario, show_progress=False)
    exact = compute_polemap(scenario, exact=True, show_progress=False)
    for compensated in (False, True):
        both = ~(fast.unresolved[compensated] | exact.unresolved[compensated])
        verdicts = [np.sign(np.where(np.abs(p.max_real(compensated)) <= p.tolerance, 0.0,
                                     p.max_real(compensated)))[both] for p in (fast, exact)]
        np.testing.assert_array_equal(*verdicts)


def test_a_point_whose_paths_differ_in_sign_is_unresolved():
    """K = 1e12 at one point of the 81 x 81 map: fast 8.27, exact -0.50 (its own
    uncertainty 84); a tenfold safety factor let the fast value through."""
    m_adm, d_adm = 1.631172909227838, 4.216965034285822
    polemap = compute_polemap(_linear(m_adm, m_adm, 1, d_adm, d_adm, 1, stiffness=1e12),
                              show_progress=False)
    assert polemap.unresolved[True].all()


def test_a_vanishing_stiffness_is_marginal_everywhere():
    polemap = compute_polemap(_linear(0.1, 1.0, 2, 0.1, 1.0, 2, stiffness=1e-12),
                              show_progress=False)
    assert polemap.marginal_share(False) == 1.0 and polemap.marginal_share(True) == 1.0
    assert not polemap.unresolved[False].any()


def test_delay_margins_are_nan_where_the_delay_free_verdict_is_unresolved():
    from wbimp_drake.analysis.margins import MarginSweep

    margins = MarginSweep(_linear(1.0, 1.0, 1, 0.1, 1.0, 2))
    delay = margins.delay_margins(np.array([1e-12, 1.0]), np.array([0.1, 1.0]), False)
    assert np.isnan(delay[0]).all()
    assert np.isfinite(delay[1]).any() and not np.isnan(delay[1]).any()


# Single-point verdicts (analysis.stability.analyze): the cases, each beside a
# resolved point (m_adm, K) of the same kind.
UNRESOLVED_POINTS = [
    pytest.param(1e-12, 0.1, 1.0, False, (1e-8, 1.0), id="m_adm=1e-12"),
    pytest.param(1.631172909227838, 4.216965034285822, 1e12, True, (1.631172909227838, 50.0),
                 id="K=1e12"),
]


@pytest.mark.parametrize("m_adm, d_adm, stiffness, compensation, resolved_at", UNRESOLVED_POINTS)
def test_a_single_point_beyond_double_precision_has_no_verdict(m_adm, d_adm, stiffness,
                                                               compensation, resolved_at):
    from wbimp_drake.analysis.admittance_sweep import AdmittanceSweep
    from wbimp_drake.analysis.stability import UNRESOLVED, analyze

    reports = []
    for mass, gain in ((m_adm, stiffness), resolved_at):
        sweep = AdmittanceSweep(_linear(1.0, 1.0, 1, 1.0, 1.0, 1, stiffness=gain))
        reports.append(analyze(sweep.linearize_at(mass, d_adm, compensation), sweep.pole_filter))
    unresolved_report, resolved = reports
    assert unresolved_report.verdict == UNRESOLVED
    assert np.isnan(unresolved_report.max_real)
    assert "beyond what double precision resolves" in unresolved_report.unresolved_because
    assert "\n" not in unresolved_report.unresolved_because
    assert resolved.verdict != UNRESOLVED and np.isfinite(resolved.max_real)
    assert resolved.unresolved_because is None


def test_a_non_finite_state_matrix_has_no_verdict():
    from wbimp_drake.analysis.stability import UNRESOLVED, PoleFilter, analyze

    pole_filter = PoleFilter(tracking_rows=np.zeros((0, 2)), keep=np.eye(2),
                             structural_basis=np.zeros((2, 0)))
    report = analyze(np.array([[np.inf, 0.0], [0.0, -1.0]]), pole_filter)
    assert report.verdict == UNRESOLVED and np.isnan(report.max_real)
    assert report.unresolved_because == "the closed loop's state matrix is not finite"


def test_the_predicted_rate_of_an_unresolved_loop_is_no_number():
    """A run's summary line says the linearized loop is unresolved, with no rate."""
    from wbimp_drake.analysis.predicted_rate import predicted_rates
    from wbimp_drake.analysis.run_summary import verdict_line

    scenario = _linear(1.0, 1.0, 1, 1.0, 1.0, 1)
    scenario.admittance.mass = [1e-12]
    scenario.admittance.damping = [0.1]
    scenario.impedance.compensation = False
    predicted = predicted_rates(scenario)
    assert predicted["continuous"] is None and predicted["sampled"] is None
    assert predicted["unavailable_because"].startswith("unresolved: max real part")
    line = verdict_line({"verdict": "stable", "verdict_because": "decays", "growth_rate": None,
                         "predicted_growth_rate": predicted})
    assert "linearized: n/a (unresolved: max real part" in line and "\n" not in line
    scenario.admittance.mass = [1e-8]
    assert predicted_rates(scenario)["continuous"] == pytest.approx(0.217, abs=2e-3)


def test_delay_margins_of_a_huge_stiffness_are_no_confident_numbers():
    from wbimp_drake.analysis.margins import MarginSweep

    margins = MarginSweep(_linear(0.05, 5.0, 3, 0.05, 5.0, 3, stiffness=1e12))
    delay = margins.delay_margins(np.geomspace(0.05, 5.0, 3), np.geomspace(0.05, 5.0, 3), True)
    assert np.isnan(delay).mean() > 0.5, delay


def test_the_first_order_bound_gives_the_perturbations_verdicts():
    """The shortcut of the guard (points the first-order bound decides skip the
    perturbations) gives the same masks as perturbing every point, on a grid that
    spans resolved and unresolved points."""
    from wbimp_drake.analysis.admittance_sweep import AdmittanceSweep
    from wbimp_drake.analysis.resolution import deciding

    sweep = AdmittanceSweep(_linear(1.0, 1.0, 1, 1.0, 1.0, 1, stiffness=1e6))
    stack = np.stack([sweep.pole_filter.reduce(sweep.linearize_at(m, d, c))
                      for m in np.geomspace(1e-12, 10.0, 7) for d in (0.05, 5.0)
                      for c in (False, True)])
    both = [max_real_and_uncertainty(stack, decides) for decides in (None, deciding(1e-8))]
    masks = [unresolved(*pair, 1e-8) for pair in both]
    assert masks[0].any() and not masks[0].all()
    np.testing.assert_array_equal(masks[0], masks[1])
    np.testing.assert_array_equal(both[0][0], both[1][0])
