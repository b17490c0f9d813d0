"""Mutation tests of the experiment claims (studies/reproduce/experiment_mutations.py):
simulated with a broken controller, each claim fails, by at least 20 % of its
tolerance, where the unbroken controller holds it.

A mutation scales a term of the compensation (M_qr rdd, C_qr rd) or g_q through the
scenario's ``impedance.compensation_scales`` (0 drops the term), which both simulation
paths apply. Runs are cut to what each claim reads; the table's runs are simulated
once for the module.

- M_qr rdd dropped and halved: E1's torso-pitch torque oscillates after the trajectory
  as without compensation, or half as much (e1_torso_pitch_torque_oscillation).
- C_qr rd dropped: the base-turn run's storage function gains energy beyond its
  balance (25) (turn_storage_balance), where E1-E3 barely notice the term.
- g_q dropped: E1's TCP sags after the trajectory, with compensation as without
  (e1_tcp_oscillation).
- M_qr rdd dropped: E3's TCP does not settle within 2 mm after the release
  (e3_transient_duration).
"""

import copy

import pytest

from wbimp_drake.analysis.energy import analyze_run
from wbimp_drake.common.errors import ConfigError
from wbimp_drake.analysis.run_summary import summarize
from wbimp_drake.loop.simulation import simulate
from wbimp_drake.scenario.overrides import apply_overrides
from wbimp_drake.studies.reproduce import experiment_claims as claims
from wbimp_drake.studies.reproduce import experiment_mutations as mutations
from wbimp_drake.studies.reproduce.claims import Claim, ExperimentRuns, Run
from wbimp_drake.studies.reproduce.experiments import base_reversals, run_metrics
from wbimp_drake.studies.reproduce.manifest import MANIFEST
from wbimp_drake.studies.reproduce.shipped import scenario_file


@pytest.fixture(scope="module")
def table():
    return {result.mutation.label: result for result in mutations.mutation_results(MANIFEST)}


@pytest.mark.parametrize("label", MANIFEST.experiments.mutations)
def test_each_mutation_fails_its_claim_by_20_percent_of_its_tolerance(table, label):
    result = table[label]
    assert result.unmutated.holds, (result.unmutated.name, result.unmutated.ours)
    assert not result.mutated.holds, (result.mutated.name, result.mutated.ours)
    assert result.margin >= mutations.MIN_MARGIN, (result.mutated.name, result.mutated.ours, result.margin)
    caught = result.caught()
    assert caught.holds and caught.ours == result.margin
    row = result.row()
    assert (row["claim"], row["ours"], row["unmutated"]) == (
        result.mutated.name, result.mutated.ours, result.unmutated.ours)
    assert row["margin_percent"] == pytest.approx(
        100 * (row["ours"] - row["bound"]) / row["tolerance"], rel=1e-12)


def test_the_unbroken_controller_holds_its_claims_with_a_clear_margin(table):
    # Away from the threshold unbroken too, by at least 25 % of the tolerance.
    for result in table.values():
        assert result.unmutated.ours <= 0.75 * result.unmutated.bound, (
            result.unmutated.name, result.unmutated.ours)


def _claim(ours, holds=None, bound=0.25):
    return Claim(name="e1_torso_pitch_torque_oscillation", text="t", quote="Sect. 5, E1, Fig. 8",
                 holds=ours <= bound if holds is None else holds, ours=ours, bound=bound,
                 sense="at most", unit="ratio with/without")


@pytest.mark.parametrize("unmutated, mutated, caught", [
    (0.14, 0.54, True),
    (0.14, 0.29, False),  # fails, but by 16 % of its tolerance: at its threshold
    (0.26, 0.54, False),  # the unbroken controller does not hold it
    (0.14, 0.20, False),  # the mutation holds it
])
def test_a_mutation_is_caught_only_away_from_the_threshold(unmutated, mutated, caught):
    result = mutations.MutationResult(mutations.MUTATIONS[1], _claim(unmutated), _claim(mutated))
    claim = result.caught()
    assert claim.holds is caught and claim.name == "m_qr_halved_caught"
    assert claim.ours == pytest.approx(100 * (mutated - 0.25) / 0.25, rel=1e-12)


def test_a_term_of_the_compensation_is_broken_only_where_there_is_compensation():
    halved, gravity = mutations.MUTATIONS[1], mutations.MUTATIONS[3]
    assert halved.overrides(True) == ("impedance.compensation_scales.inertia=0.5",)
    assert halved.overrides(False) == ()
    assert gravity.overrides(False) == gravity.overrides(True) == (
        "impedance.compensation_scales.gravity=0",)
    assert [m.name for m in mutations.chosen(MANIFEST.experiments.mutations)] == [
        "m_qr_dropped_caught", "m_qr_halved_caught", "c_qr_dropped_caught", "g_q_dropped_caught"]
    with pytest.raises(ConfigError, match=r"^experiments.mutations: \['M_qr dropped'\] \(choose from M_qr rdd"):
        mutations.chosen(("M_qr dropped",))


def _run(scenario, *overrides):
    """The Run the claims read of one simulation, with the overrides applied."""
    scenario = apply_overrides(copy.deepcopy(scenario), list(overrides))
    log = simulate(scenario)
    analysis = analyze_run(scenario, log)
    summary = summarize(scenario, log, analysis, predict=False)
    return Run(summary, base_reversals(log, 0.0), run_metrics(scenario, log, analysis))


def test_dropping_m_qr_leaves_e3_ringing_after_the_release():
    scenario = apply_overrides(scenario_file("justin_e3.yaml"), ["simulation.duration=4.5"])
    held = claims.e3_transient_duration(ExperimentRuns(scenario, {True: _run(scenario)}))
    mutated = claims.e3_transient_duration(ExperimentRuns(scenario, {True: _run(
        scenario, "impedance.compensation_scales.inertia=0.0")}))
    assert held.holds, held.ours
    assert not mutated.holds, mutated.ours
