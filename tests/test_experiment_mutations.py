"""Mutation tests of the experiment claims: simulated with a broken controller, each
claim fails where the unmutated controller holds it.

A mutation scales a term of the compensation (M_qr rdd, C_qr rd) or g_q through the
scenario's ``impedance.compensation_scales`` (0 drops the term), which both simulation
paths apply. Runs are cut to what each claim reads.

- C_qr rd dropped: the base-turn run's storage function gains energy beyond its
  balance (25), far more than 20 % over its bound (turn_storage_balance), where E1-E3
  barely notice the term.
- M_qr rdd dropped: E1's oscillation after the trajectory is as large as without
  compensation (e1_tcp_oscillation, e1_kinetic_energy_oscillation,
  e1_torso_pitch_torque_oscillation).
- M_qr rdd dropped: E3's TCP does not settle within 2 mm after the release
  (e3_transient_duration; halving it shortens the transient, which the claim's
  tolerance does not notice).
- g_q dropped: the touch at Table 3's admittance no longer settles: the TCP sags
  out of the band, torso pitch at 198 Nm (e3_touch_below_limit_at_table3).
"""

import copy

from wbimp_drake.analysis.energy import analyze_run
from wbimp_drake.analysis.run_summary import summarize
from wbimp_drake.loop.simulation import simulate
from wbimp_drake.scenario.overrides import apply_overrides
from wbimp_drake.studies.reproduce import experiment_claims as claims
from wbimp_drake.studies.reproduce.claims import ExperimentRuns, Run
from wbimp_drake.studies.reproduce.experiments import base_reversals, run_metrics
from wbimp_drake.studies.reproduce.manifest import MANIFEST
from wbimp_drake.studies.reproduce.shipped import scenario_file


def _dropped(term):
    """The override that drops one term of the compensation (inertia, coriolis, gravity)."""
    return f"impedance.compensation_scales.{term}=0.0"


def _run(scenario, *mutations):
    """The Run the claims read of one simulation, with the mutations' overrides applied."""
    scenario = apply_overrides(copy.deepcopy(scenario), list(mutations))
    log = simulate(scenario)
    analysis = analyze_run(scenario, log)
    summary = summarize(scenario, log, analysis, predict=False)
    return Run(summary, base_reversals(log, 0.0), run_metrics(scenario, log, analysis))


def _scenario(name, *overrides):
    return apply_overrides(scenario_file(name), list(overrides))


def test_dropping_c_qr_breaks_the_storage_balance_while_the_base_turns():
    scenario = _scenario("justin_base_turn.yaml")
    held = claims.turn_storage_balance(ExperimentRuns(scenario, {True: _run(scenario)}))
    assert held.holds, held.ours
    mutated = claims.turn_storage_balance(
        ExperimentRuns(scenario, {True: _run(scenario, _dropped("coriolis"))}))
    assert not mutated.holds
    assert mutated.ours >= 1.2 * claims.BALANCE_GAIN, (held.ours, mutated.ours)


def test_dropping_m_qr_fails_e1s_oscillation_claims():
    # E1 cut 2.5 s after its trajectory: both ratios are far from their bound either way.
    scenario = _scenario("justin_e1.yaml", "simulation.duration=4.0")
    without = _run(apply_overrides(copy.deepcopy(scenario), ["impedance.compensation=false"]))
    found = {}
    for name, mutations in (("none", ()), ("no_M_qr", (_dropped("inertia"),))):
        runs = {True: _run(scenario, *mutations), False: without}
        found[name] = [check(ExperimentRuns(scenario, runs)) for check in
                       (claims.e1_tcp_oscillation, claims.e1_kinetic_energy_oscillation,
                        claims.e1_torso_pitch_torque_oscillation)]
    assert all(claim.holds for claim in found["none"]), [c.ours for c in found["none"]]
    for claim in found["no_M_qr"]:
        assert not claim.holds and claim.ours >= 1.2 * claim.bound, (claim.name, claim.ours)


def test_dropping_m_qr_leaves_e3_ringing_after_the_release():
    scenario = _scenario("justin_e3.yaml", "simulation.duration=4.5")
    held = claims.e3_transient_duration(ExperimentRuns(scenario, {True: _run(scenario)}))
    mutated = claims.e3_transient_duration(
        ExperimentRuns(scenario, {True: _run(scenario, _dropped("inertia"))}))
    assert held.holds, held.ours
    assert not mutated.holds, mutated.ours


def test_dropping_g_q_fails_the_touch_at_table_3():
    scenario = _scenario("justin_e3_touch.yaml", "impedance.compensation=false", "simulation.duration=3.0")
    scenario.admittance = copy.deepcopy(dict(MANIFEST.admittance_configs())["Table 3"])
    for mutations, holds in (((), True), ((_dropped("gravity"),), False)):
        claim = claims.e3_touch_below_limit_at_table3(
            ExperimentRuns(scenario, {"touch_table3": _run(scenario, *mutations)}))
        assert claim.holds is holds, (mutations, claim.ours)
