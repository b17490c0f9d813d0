"""The reproduction's claims as functions: what makes each hold, and that none holds on
an undetermined run."""

import numpy as np
import pytest

from claim_records import record_problems
from wbimp_drake.analysis.polemap import PoleMap
from wbimp_drake.analysis.stability import MARGINAL, STABLE, UNSTABLE, PoleReport
from wbimp_drake.control.tcp_commands import PushConfig
from wbimp_drake.scenario.schema import Scenario
from wbimp_drake.studies.reproduce import claims, experiment_claims
from wbimp_drake.studies.reproduce.page import Entry

TOLERANCE = 1e-8


def _polemap(uncompensated, compensated):
    uncompensated, compensated = np.asarray(uncompensated, float), np.asarray(compensated, float)
    return PoleMap(
        m_adm=np.arange(1.0, uncompensated.shape[0] + 1),
        d_adm=np.arange(1.0, uncompensated.shape[1] + 1),
        max_real_uncompensated=uncompensated,
        max_real_compensated=compensated,
        stiffness=np.array([1.0]),
        tolerance=TOLERANCE,
    )


def _report(max_real, verdict):
    empty = np.zeros(0)
    return PoleReport(A=np.zeros((1, 1)), poles=empty, tracking=empty, structural=empty,
                      remaining=empty, max_real=max_real, verdict=verdict)


def test_fig4_claims_hold_on_the_papers_picture():
    polemap = _polemap([[0.3, -0.1], [-0.2, -0.4]], [[-0.5, -0.1], [-0.2, -0.4]])
    stable, unstable = (claims.fig4_compensated_grid_stable(polemap),
                        claims.fig4_small_admittance_unstable(polemap))
    assert stable.holds and unstable.holds
    np.testing.assert_allclose(stable.ours, -0.1, rtol=0, atol=1e-15)
    np.testing.assert_allclose(unstable.ours, 0.3, rtol=0, atol=1e-15)
    assert (stable.bound, stable.sense) == (-TOLERANCE, "below")
    assert (unstable.bound, unstable.sense) == (TOLERANCE, "above")


def test_a_marginal_point_is_not_stable_and_an_unstable_corner_must_be_the_small_one():
    # Within the marginal tolerance of zero: neither stable nor unstable.
    polemap = _polemap([[0.5 * TOLERANCE, 0.3], [-0.2, -0.4]], [[-0.5, -0.5 * TOLERANCE], [-0.2, -0.4]])
    assert not claims.fig4_compensated_grid_stable(polemap).holds
    assert not claims.fig4_small_admittance_unstable(polemap).holds
    assert claims.justin_unstable_region_exists(claims.JustinMap(polemap, {})).holds


def test_justin_verdict_claims_read_the_named_admittances():
    verdicts = {
        ("Table 3", False): _report(-0.7, STABLE), ("Table 3", True): _report(-1.0, STABLE),
        ("E3", False): _report(0.1, UNSTABLE), ("E3", True): _report(-1.0, STABLE),
    }
    result = claims.JustinMap(_polemap([[0.1]], [[-0.1]]), verdicts)
    checks = [claims.table3_stable_without_compensation, claims.e3_admittance_stable_with_compensation,
              claims.e3_admittance_unstable_without_compensation]
    assert [check(result).holds for check in checks] == [True, True, True]
    np.testing.assert_allclose(checks[2](result).ours, 0.1, rtol=0, atol=1e-15)
    verdicts["E3", False] = _report(0.0, MARGINAL)
    verdicts["Table 3", False] = _report(0.2, UNSTABLE)
    assert [check(result).holds for check in checks] == [False, True, False]


METRICS = {
    "grip": 0.3, "release": 1.3, "tcp_error_max": 0.025, "left_band_at": 0.5, "settle_fine": 1.0,
    "after_rms": 0.001, "after_kinetic_peak": 0.01, "pitch_torque_peak": 50.0, "pitch_torque_limit": 230.0,
    "touch": 0.01, "balance_gain": 0.0, "yaw_rate_peak": 2.1,
    "pitch_swing": 0.01, "pitch_torque_oscillation": 2.0, "comp_torque_peak": 5.0, "error_peaks": 1,
    "rd_des_peak": [0.5, 0.1, 0.1], "speed_limit": [0.5, 0.5, 0.5], "growth_rate": 0.1,
    "window_error_max": 0.002, "window_reversals": 0, "window_base_back": 0.05,
    "window_base_offset": 0.4,
}


def _run(stable, verdict=None, settle=None, reversals=0, diverged=None, **metrics):
    verdict = verdict or ("stable" if stable else "unstable")
    summary = {"stable": stable, "verdict": verdict, "settle_time": settle,
               "growth_rate": -1.0 if stable else 0.5,
               "diverged_at": None if diverged is None else diverged[0],
               "diverged_because": None if diverged is None else diverged[1]}
    return claims.Run(summary, reversals, {**METRICS, **metrics})


def _experiment(on, off, limited=None, **extra):
    scenario = Scenario(push=PushConfig(force=[20.0, 0.0, 0.0], start=0.3, duration=0.5, ramp=0.15))
    runs = {True: on, False: off, **extra}
    if limited is not None:
        runs["limited"] = limited
    return claims.ExperimentRuns(scenario, runs)


LIMIT = (2.5, "torso2_joint reached its torque limit")
# Each experiment claim, runs it holds on (with, without compensation), and which it reads.
HOLDING = [
    (experiment_claims.e1_reaches_target, _run(True, settle=3.0), _run(True, settle=4.0), (True,)),
    (experiment_claims.e1_stable_without_compensation, _run(True, settle=3.0), _run(True, settle=4.0), (False,)),
    (experiment_claims.e1_torso_pitch_swing, _run(True, settle=3.0), _run(True, settle=3.0, pitch_swing=0.1),
     (True, False)),
    (experiment_claims.e1_torso_pitch_torque_oscillation, _run(True, settle=3.0),
     _run(True, settle=3.0, pitch_torque_oscillation=11.0), (True, False)),
    (experiment_claims.e1_tcp_oscillation, _run(True, settle=3.0), _run(True, settle=3.0, after_rms=0.003),
     (True, False)),
    (experiment_claims.e1_kinetic_energy_oscillation, _run(True, settle=3.0),
     _run(True, settle=3.0, after_kinetic_peak=2.0), (True, False)),
    (experiment_claims.e2_converges_after_release, _run(True, settle=2.0), _run(True, settle=3.0), (True,)),
    (experiment_claims.e2_base_moves_back_while_error_small, _run(True, settle=2.0), _run(True, settle=3.0), (True,)),
    (experiment_claims.e2_more_base_reversals_without_compensation,
     _run(True, settle=2.0, reversals=1), _run(True, settle=3.0, reversals=4), (True, False)),
    (experiment_claims.e2_error_oscillates_without_compensation, _run(True, settle=2.0),
     _run(True, settle=3.0, error_peaks=3), (True, False)),
    (experiment_claims.e3_transient_duration, _run(True, settle=2.0, settle_fine=1.2), _run(False), (True,)),
    (experiment_claims.e3_back_fast_after_release, _run(True, settle=1.6), _run(False), (True,)),
    (experiment_claims.e3_unstable_without_compensation, _run(True, settle=2.0), _run(False, diverged=LIMIT), (False,)),
    (experiment_claims.turn_storage_balance, _run(True, settle=2.0), _run(True), (True,)),
    (experiment_claims.e2_base_offset, _run(True, settle=2.0, window_base_offset=0.35), _run(True), (True,)),
    (experiment_claims.e2_stable_without_compensation, _run(True), _run(True, settle=3.0), (False,)),
]


@pytest.mark.parametrize("gain, holds", [(0.0, True), (-0.01, True), (0.001, True), (0.0012, False)])
def test_the_turn_allows_no_gain_beyond_the_balance(gain, holds):
    claim = experiment_claims.turn_storage_balance(_experiment(_run(True, balance_gain=gain), _run(True)))
    assert claim.holds is holds and (claim.bound, claim.sense) == (0.001, "at most")
    assert "peak yaw rate 2.1 rad/s" in claim.text


@pytest.mark.parametrize("offset, holds", [(0.39, True), (0.21, True), (0.48, False), (0.19, False)])
def test_e2s_base_offset_is_the_papers_0_3_m_within_0_1_m(offset, holds):
    claim = experiment_claims.e2_base_offset(_experiment(_run(True, window_base_offset=offset), _run(True)))
    assert claim.holds is holds and (claim.paper, claim.tolerance, claim.unit) == (0.3, 0.1, "m")
    no_window = _run(True, window_base_offset=0.0, window_error_max=float("inf"))
    assert experiment_claims.e2_base_offset(_experiment(no_window, _run(True))).ours is None


TOUCH_LIMIT = (0.3 + 1.6, "torso2_joint reached its torque limit")
# The claims on E3's touch runs: (claim, touch at E3's admittance, touch at Table 3's, which they read).
TOUCHING = [
    (experiment_claims.e3_touch_limit_time, _run(False, diverged=TOUCH_LIMIT), _run(True), ("touch",)),
    (experiment_claims.e3_touch_below_limit_at_table3, _run(False, diverged=TOUCH_LIMIT), _run(True),
     ("touch_table3",)),
]


def _touched(touch, table3):
    return _experiment(_run(True), _run(False), touch=touch, touch_table3=table3)


@pytest.mark.parametrize("claim, touch, table3, reads", TOUCHING, ids=[c[0].__name__ for c in TOUCHING])
def test_the_touch_claims_hold_on_their_runs_and_their_records_are_complete(claim, touch, table3, reads):
    found = claim(_touched(touch, table3))
    assert found.holds and record_problems(found.record()) == []


def test_the_touch_reaches_the_torso_pitch_limit_within_half_a_second_of_1_5_s():
    claim = experiment_claims.e3_touch_limit_time(_touched(_run(False, diverged=TOUCH_LIMIT), _run(True)))
    np.testing.assert_allclose(claim.ours, 1.6, rtol=0, atol=1e-12)
    assert (claim.paper, claim.tolerance, claim.unit) == (1.5, 0.5, "s")
    assert "a touch of 1 cm" in claim.text and "torso2_joint at 1.60 s" in claim.text
    for at, joint in ((0.3 + 2.1, "torso2_joint"), (0.3 + 0.9, "torso2_joint"), (0.3 + 1.5, "torso1_joint")):
        late = _run(False, diverged=(at, f"{joint} reached its torque limit"))
        assert not experiment_claims.e3_touch_limit_time(_touched(late, _run(True))).holds, (at, joint)
    other = experiment_claims.e3_touch_limit_time(_touched(_run(False, diverged=(1.8, "diverged")), _run(True)))
    assert not other.holds and other.ours is None and "ours: diverged" in other.text
    never = experiment_claims.e3_touch_limit_time(_touched(_run(False), _run(True)))
    assert not never.holds and "no limit within the run" in never.text


def test_the_touch_at_table_3_stays_below_the_limit():
    touch = _run(False, diverged=TOUCH_LIMIT)
    below = experiment_claims.e3_touch_below_limit_at_table3(_touched(touch, _run(True, pitch_torque_peak=229.0)))
    assert below.holds and (below.ours, below.bound, below.sense) == (229.0, 230.0, "below")
    at_limit = _run(True, pitch_torque_peak=230.0)
    assert not experiment_claims.e3_touch_below_limit_at_table3(_touched(touch, at_limit)).holds
    unsettled = _run(False, pitch_torque_peak=100.0)  # g_q dropped: the TCP sags out of the band
    assert not experiment_claims.e3_touch_below_limit_at_table3(_touched(touch, unsettled)).holds
    undetermined = _run(False, verdict="undetermined", pitch_torque_peak=10.0)
    assert not experiment_claims.e3_touch_below_limit_at_table3(_touched(touch, undetermined)).holds


@pytest.mark.parametrize("claim, on, off, reads", HOLDING, ids=[c[0].__name__ for c in HOLDING])
def test_an_experiment_claim_never_holds_on_an_undetermined_run(claim, on, off, reads):
    assert claim(_experiment(on, off)).holds
    # An undetermined run's summary says "not stable" and has no settle time; its
    # base reversals would favour the claim.
    for compensation in reads:
        runs = {True: on, False: off}
        runs[compensation] = _run(False, verdict="undetermined", reversals=9 if not compensation else 0)
        assert not claim(_experiment(runs[True], runs[False])).holds, compensation


@pytest.mark.parametrize("claim, on, off, reads", HOLDING, ids=[c[0].__name__ for c in HOLDING])
def test_an_experiment_claims_record_is_complete_and_consistent(claim, on, off, reads):
    assert record_problems(claim(_experiment(on, off)).record()) == []


@pytest.mark.parametrize("after, holds", [(2.2, True), (2.3, False), (0.7, False), (float("inf"), False)])
def test_e3_transient_is_the_papers_1_5_s_within_0_75_s_from_the_release(after, holds):
    claim = experiment_claims.e3_transient_duration(_experiment(_run(True, settle_fine=after), _run(False)))
    assert claim.holds is holds
    assert claim.ours == (after if np.isfinite(after) else None)
    assert (claim.paper, claim.tolerance, claim.unit) == (1.5, 0.75, "s")


def test_e3_transient_needs_the_tcp_well_out_of_the_band():
    weak = _run(True, settle=2.0, tcp_error_max=0.015)
    assert not experiment_claims.e3_transient_duration(_experiment(weak, _run(False))).holds


def test_e3_without_compensation_needs_growth():
    stable_rate = _run(False, diverged=LIMIT, growth_rate=-0.1)
    assert not experiment_claims.e3_unstable_without_compensation(_experiment(_run(True), stable_rate)).holds
    no_limit = _run(False, growth_rate=0.1)  # unstable, but no torque limit reached
    assert experiment_claims.e3_unstable_without_compensation(_experiment(_run(True), no_limit)).holds


def test_e2_window_and_velocity_limit():
    reversing = _run(True, settle=2.0, window_reversals=1)
    assert not experiment_claims.e2_base_moves_back_while_error_small(_experiment(reversing, _run(True))).holds
    large = _run(True, settle=2.0, window_error_max=0.012)
    assert not experiment_claims.e2_base_moves_back_while_error_small(_experiment(large, _run(True))).holds
    assert experiment_claims.e2_velocity_limit(_experiment(_run(True), _run(True), _run(True, settle=2.0))).holds
    over = _run(True, settle=2.0, rd_des_peak=[0.51, 0.1, 0.1])
    assert not experiment_claims.e2_velocity_limit(_experiment(_run(True), _run(True), over)).holds
    unused = _run(True, settle=2.0, rd_des_peak=[0.44, 0.1, 0.1])
    assert not experiment_claims.e2_velocity_limit(_experiment(_run(True), _run(True), unused)).holds


def test_fewer_base_reversals_without_compensation_do_not_count():
    result = _experiment(_run(True, settle=2.0, reversals=3), _run(True, settle=3.0, reversals=3))
    assert not experiment_claims.e2_more_base_reversals_without_compensation(result).holds
    once = _experiment(_run(True, settle=2.0, reversals=0), _run(True, settle=3.0, reversals=1))
    assert not experiment_claims.e2_more_base_reversals_without_compensation(once).holds


@pytest.mark.parametrize("suffices", [True, False])
def test_the_lag_verdict_is_a_regression_check_of_what_we_found(suffices):
    reference = _polemap([[0.1, -0.1], [-0.1, -0.1]], [[-0.1, -0.1], [-0.1, -0.1]])
    stable = _polemap([[0.1, 0.1], [-0.1, -0.1]], [[-0.1, -0.1], [-0.1, -0.1]])
    unstable = _polemap([[0.1, 0.1], [0.1, -0.1]], [[0.1, -0.1], [-0.1, -0.1]])
    on_stable = claims.lag_compensation_verdict(claims.LagMap(stable, reference, suffices))
    on_unstable = claims.lag_compensation_verdict(claims.LagMap(unstable, reference, suffices))
    assert on_stable.kind == on_unstable.kind == "regression"
    assert (on_stable.holds, on_unstable.holds) == ((True, False) if suffices else (False, True))
    assert on_stable.text == ("regression check: with compensation the whole grid is stable" if suffices
                              else "regression check: compensation no longer keeps the whole grid stable")
    np.testing.assert_allclose(on_unstable.ours, 0.25, rtol=0, atol=1e-15)
    grows = claims.lag_unstable_region_grows(claims.LagMap(stable, reference, suffices))
    assert grows.holds and grows.kind == "regression"
    assert not claims.lag_unstable_region_grows(claims.LagMap(reference, reference, suffices)).holds


def test_claim_groups_are_claims_json():
    held = claims.Claim(name="a", text="it holds", holds=True, kind="regression")
    failed = claims.Claim(name="b", text="it fails", holds=False, quote="Sect. 5, E3", paper=1.5,
                          ours=2.0, tolerance=0.75, unit="s")
    entries = [
        Entry(section="S", caption="one run", figures=["a.png"], claims=[]),
        Entry(section="S", caption="both runs", figures=["b.png"], claims=[held, failed]),
        Entry(section="S", caption="a table", figures=[], claims=[held], table=[{"ours": 1.0}]),
    ]
    assert claims.claim_groups(entries) == [{"section": "S", "result": "both runs", "claims": [
        {"name": "a", "text": "it holds", "holds": True, "kind": "regression", "quote": None,
         "paper": None, "ours": None, "tolerance": None, "bound": None, "sense": None, "unit": ""},
        {"name": "b", "text": "it fails", "holds": False, "kind": "paper", "quote": "Sect. 5, E3",
         "paper": 1.5, "ours": 2.0, "tolerance": 0.75, "bound": None, "sense": None, "unit": "s"},
    ]}, {"section": "S", "result": "a table", "claims": [claims.claim_groups([entries[1]])[0]["claims"][0]],
         "table": [{"ours": 1.0}]}]


@pytest.mark.parametrize("fields, margin", [
    ({"paper": 1.5, "tolerance": 0.5, "ours": 2.25}, 0.5),  # 0.75 off, 0.25 past the tolerance
    ({"paper": 1.5, "tolerance": 0.5, "ours": 1.4}, -0.8),  # inside: negative
    ({"bound": 0.25, "sense": "at most", "ours": 0.54}, 1.16),
    ({"bound": 2.0, "sense": "at least", "ours": 1.0}, 0.5),
    ({"bound": -0.1, "sense": "below", "ours": 0.0}, 1.0),
    ({"bound": 0.0, "sense": "above", "ours": -1.0}, None),  # no tolerance to count in
    ({"bound": 0.25, "sense": "at most", "ours": None}, None),
    ({}, None),
])
def test_the_failure_margin_counts_in_the_tolerance(fields, margin):
    claim = claims.Claim(name="c", text="t", holds=False, quote="Sect. 5", **fields)
    found = claims.failure_margin(claim)
    assert found == margin if margin is None else found == pytest.approx(margin, rel=1e-12)
