"""Mutation tests of the experiment claims: simulated with a broken controller, each
claim fails where the unmutated controller holds it.

A mutation scales a term of the compensation (M_qr rdd, C_qr rd) or g_q in the law
the Drake loop runs (control/impedance_law.py's UPPER_BODY_TORQUE, patched as
tests/test_mutations.py does; the fast path compiles its own copy, so mutated runs
take the Drake loop). Runs are cut to what each claim reads.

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

import pytest

from wbimp_drake.analysis.energy import analyze_run
from wbimp_drake.analysis.run_summary import summarize
from wbimp_drake.control import impedance_law
from wbimp_drake.loop.simulation import simulate
from wbimp_drake.scenario.overrides import apply_overrides
from wbimp_drake.studies.reproduce import experiment_claims as claims
from wbimp_drake.studies.reproduce.claims import ExperimentRuns, Run
from wbimp_drake.studies.reproduce.experiments import base_reversals, run_metrics
from wbimp_drake.studies.reproduce.manifest import MANIFEST
from wbimp_drake.studies.reproduce.shipped import scenario_file

ORIGINAL = impedance_law.UPPER_BODY_TORQUE


class Mutated:
    """UPPER_BODY_TORQUE with M_qr rdd, C_qr rd and g_q scaled (the Python path)."""

    def __init__(self, inertial=1.0, coriolis=1.0, gravity=1.0):
        self.scales = inertial, coriolis, gravity

    def __call__(self, compiled):
        inertial, coriolis, gravity_scale = self.scales

        def upper_body_torque(tau, M, rdd, coupling, weight, gravity, nr, *rest):
            return ORIGINAL.python(tau, M, inertial * rdd, coriolis * coupling, weight,
                                   gravity_scale * gravity, nr, *rest)

        return upper_body_torque


def _run(monkeypatch, scenario, mutation=None):
    """The Run the claims read of one simulation, with the law mutated if asked."""
    monkeypatch.setattr(impedance_law, "UPPER_BODY_TORQUE", mutation or ORIGINAL)
    log = simulate(scenario, fast=mutation is None)
    analysis = analyze_run(scenario, log)
    summary = summarize(scenario, log, analysis, predict=False)
    return Run(summary, base_reversals(log, 0.0), run_metrics(scenario, log, analysis))


def _scenario(name, *overrides):
    return apply_overrides(scenario_file(name), list(overrides))


def test_dropping_c_qr_breaks_the_storage_balance_while_the_base_turns(monkeypatch):
    scenario = _scenario("justin_base_turn.yaml")
    held = claims.turn_storage_balance(ExperimentRuns(scenario, {True: _run(monkeypatch, scenario)}))
    assert held.holds, held.ours
    mutated = claims.turn_storage_balance(
        ExperimentRuns(scenario, {True: _run(monkeypatch, scenario, Mutated(coriolis=0.0))}))
    assert not mutated.holds
    assert mutated.ours >= 1.2 * claims.BALANCE_GAIN, (held.ours, mutated.ours)


def test_dropping_m_qr_fails_e1s_oscillation_claims(monkeypatch):
    # E1 cut 2.5 s after its trajectory: both ratios are far from their bound either way.
    scenario = _scenario("justin_e1.yaml", "simulation.duration=4.0")
    without = _run(monkeypatch, apply_overrides(copy.deepcopy(scenario), ["impedance.compensation=false"]))
    found = {}
    for name, mutation in (("none", None), ("no_M_qr", Mutated(inertial=0.0))):
        runs = {True: _run(monkeypatch, scenario, mutation), False: without}
        found[name] = [check(ExperimentRuns(scenario, runs)) for check in
                       (claims.e1_tcp_oscillation, claims.e1_kinetic_energy_oscillation,
                        claims.e1_torso_pitch_torque_oscillation)]
    assert all(claim.holds for claim in found["none"]), [c.ours for c in found["none"]]
    for claim in found["no_M_qr"]:
        assert not claim.holds and claim.ours >= 1.2 * claim.bound, (claim.name, claim.ours)


def test_dropping_m_qr_leaves_e3_ringing_after_the_release(monkeypatch):
    scenario = _scenario("justin_e3.yaml", "simulation.duration=4.5")
    held = claims.e3_transient_duration(ExperimentRuns(scenario, {True: _run(monkeypatch, scenario)}))
    mutated = claims.e3_transient_duration(
        ExperimentRuns(scenario, {True: _run(monkeypatch, scenario, Mutated(inertial=0.0))}))
    assert held.holds, held.ours
    assert not mutated.holds, mutated.ours


def test_dropping_g_q_fails_the_touch_at_table_3(monkeypatch):
    scenario = _scenario("justin_e3_touch.yaml", "impedance.compensation=false", "simulation.duration=3.0")
    scenario.admittance = copy.deepcopy(dict(MANIFEST.admittance_configs())["Table 3"])
    for mutation, holds in ((None, True), (Mutated(gravity=0.0), False)):
        claim = claims.e3_touch_below_limit_at_table3(
            ExperimentRuns(scenario, {"touch_table3": _run(monkeypatch, scenario, mutation)}))
        assert claim.holds is holds, (mutation, claim.ours)


@pytest.mark.parametrize("scales", [(0.0, 1.0, 1.0), (1.0, 0.0, 1.0), (1.0, 1.0, 0.0)])
def test_a_mutation_changes_only_its_term(scales):
    import numpy as np

    M = np.arange(25.0).reshape(5, 5)
    rdd, coupling, gravity = np.array([1.0, 2.0]), np.array([0.5, -0.5, 1.0]), np.array([3.0, 2.0, 1.0])
    args = (np.ones(5), M, rdd, coupling, 1.0, gravity, 2, np.full(3, np.inf), False)
    mutated, _ = Mutated(*scales)(None)(*args)
    inertial, coriolis, gravity_scale = scales
    expected = 1.0 + inertial * M[2:, :2] @ rdd + coriolis * coupling + gravity_scale * gravity
    np.testing.assert_allclose(mutated, expected, rtol=0, atol=1e-12)
