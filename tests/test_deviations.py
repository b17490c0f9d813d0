"""wbimp_drake.studies.reproduce.deviations: the deviations' computed numbers."""

import types

import numpy as np

from wbimp_drake.studies.reproduce import deviations
from wbimp_drake.analysis.modes import Mode
from wbimp_drake.studies.reproduce.claims import Claim


def _report(*poles):
    return types.SimpleNamespace(remaining=np.array(poles, dtype=complex),
                                 max_real=float(np.max(np.real(poles))))


def _entries():
    section = types.SimpleNamespace(
        section="Experiments on the Ideal platform",
        claims=[Claim(name="e1_tcp_error", text="", holds=True, quote="Sect. 5", ours=0.9),
                Claim(name="e3_unstable_without_compensation", text="", holds=True, quote="Sect. 5", ours=0.11),
                Claim(name="e3_limit_time_as_on_robot", text="", holds=False, quote="Sect. 5", ours=None)])
    return [section]


def test_the_texts_carry_the_claims_numbers():
    assert "(ideal platform: 0.90)" in deviations._e1_tcp_text(_entries())
    e3 = deviations._e3_text(_entries())
    assert "grows at (ideal platform: +0.11 1/s)" in e3
    assert "(never within the runs)" in e3
    assert "grows at" not in deviations._e3_text([])


# Table 3's modes as analysis/modes.py identifies them: a TCP pair, the torso's
# null-space pair and a real pole with compensation; without, a pair that the TCP
# stiffness sets though the base carries most of its energy.
MODES = {True: [Mode(-1.0 + 1.7j, 0.0, 0.0), Mode(-2.0 + 0j, 0.0, 0.0), Mode(-4.3 + 16.9j, 0.95, 0.47)],
         False: [Mode(-0.7 + 12.5j, 0.14, 0.49), Mode(-1.1 + 1.8j, 0.0, 0.0)]}


def test_deviations_computes_the_poles_it_cites(monkeypatch):
    verdicts = {("Table 3", True): _report(-0.5 + 2j, -0.5 - 2j, -4.0),
                ("Table 3", False): _report(-0.2), ("E3", True): _report(-1.0),
                ("E3", False): _report(0.123)}
    monkeypatch.setattr(deviations, "admittance_verdicts", lambda scenario, admittances: verdicts)
    monkeypatch.setattr(deviations, "table3_modes", lambda study: (MODES, 0.7))
    listed = dict(deviations.deviations(_entries()))
    assert "unstable here at +0.12 1/s" in listed["Justin's torso is centred over the base"]
    damping = listed["The TCP's modes are damped less than Table 3's 0.7"]
    assert "at the TCP are -4.30 +/- 16.90j (zeta 0.25); each moves" in damping
    assert "(|s| as K^e, e 0.47-0.47)" in damping
    assert "The least damped pair, -1.00 +/- 1.70j (zeta 0.51), is the torso's" in damping
    assert "TCP stiffness moves is -0.70 +/- 12.50j, zeta 0.056 (TCP share 0.14" in damping
    assert listed["E1's TCP"] == deviations._e1_tcp_text(_entries())


def test_a_verdict_claim_that_fails_is_listed_with_its_runs_reason():
    entries = _entries()
    entries[0].claims.append(Claim(
        name="e1_reaches_target", holds=False, quote="Sect. 5, E1, Fig. 6",
        text="with compensation the TCP reaches its target (1 cm band) (verdict: undetermined, "
        "the base speed (+0.032 1/s over 4.00-6.00 s) neither decays nor grows measurably)"))
    text = deviations._unjudged_text(entries)
    assert ("ideal platform: e1_reaches_target undetermined, the base speed (+0.032 1/s over "
            "4.00-6.00 s) neither decays nor grows measurably.") in text
    assert "Every run whose claim rests on its verdict holds." in deviations._unjudged_text(_entries())
