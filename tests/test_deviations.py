"""wbimp_drake.studies.reproduce.deviations: the deviations' computed numbers."""

import dataclasses
import types

import numpy as np

from claim_records import cited_number_problems
from wbimp_drake.studies.reproduce import deviations
from wbimp_drake.analysis.modes import Mode
from wbimp_drake.studies.reproduce.claims import Claim, claim_groups
from wbimp_drake.studies.reproduce.page import Entry


def _report(*poles):
    return types.SimpleNamespace(remaining=np.array(poles, dtype=complex),
                                 max_real=float(np.max(np.real(poles))))


def _claim(name, ours, holds=True, text=""):
    return Claim(name=name, text=text, holds=holds, quote="Sect. 5", ours=ours)


def _entries():
    section = types.SimpleNamespace(
        section="Experiments on the Ideal platform",
        claims=[_claim("e1_tcp_oscillation", 0.334),
                _claim("e3_unstable_without_compensation", 0.11),
                _claim("e3_touch_limit_time", None, holds=False)])
    return [section]


def test_the_texts_carry_the_claims_numbers():
    assert "RMS to (ideal platform: 0.33) of its value without" in deviations._e1_text(_entries())
    assert "kinetic energy's peak to (no run)" in deviations._e1_text(_entries())
    e3 = deviations._e3_text(_entries())
    assert "grows at (ideal platform: +0.11 1/s)" in e3
    assert "(never within the runs)" in e3
    assert "grows at (no run)" in deviations._e3_text([])


def _platform_entries():
    """Two platforms' experiment entries with every claim the texts cite."""
    numbers = {"ideal": (0.334, 0.0062, 0.48, 0.114, None, 33.9), "hardware_like": (0.21, 0.004, 0.479, 0.52, 3.064, 33.3)}
    names = ("e1_tcp_oscillation", "e1_kinetic_energy_oscillation", "e2_base_offset",
             "e3_unstable_without_compensation", "e3_touch_limit_time", "e3_touch_below_limit_at_table3")
    return [Entry(section=f"Experiments on the {platform} platform", caption="both runs", figures=[],
                  claims=[_claim(name, ours) for name, ours in zip(names, values)])
            for platform, values in numbers.items()]


def test_the_page_texts_cite_the_numbers_of_claims_json(monkeypatch):
    monkeypatch.setattr(deviations, "admittance_verdicts", lambda scenario, admittances: VERDICTS)
    monkeypatch.setattr(deviations, "table3_modes", lambda study: (MODES, 0.7))
    entries = _platform_entries()
    texts = dict(deviations.deviations(entries))
    groups = claim_groups(entries)
    assert cited_number_problems(texts, groups) == []
    assert "(ideal platform: 0.33; hardware_like platform: 0.21)" in texts["E1's trajectory duration"]
    assert "a torque limit (hardware_like platform: 3.06 s) after" in texts["E3's touch and time scale"]
    # A text whose number is not claims.json's, or that leaves a platform out, is caught.
    groups[1]["claims"][2]["ours"] = 0.30
    assert cited_number_problems(texts, groups) == [
        "E2's base offset: e2_base_offset on hardware_like cited as 0.48, claims.json says 0.3"]
    groups[1]["claims"][2]["ours"] = 0.479
    texts["E1's trajectory duration"] = texts["E1's trajectory duration"].replace(
        "; hardware_like platform: 0.21", "")
    assert cited_number_problems(texts, groups) == [
        "E1's trajectory duration: e1_tcp_oscillation cites ['ideal'], claims.json has "
        "['hardware_like', 'ideal']"]


VERDICTS = {("Table 3", True): _report(-0.5 + 2j, -0.5 - 2j, -4.0),
            ("Table 3", False): _report(-0.2), ("E3", True): _report(-1.0),
            ("E3", False): _report(0.123)}


# Table 3's modes as analysis/modes.py identifies them: a TCP pair, the torso's
# null-space pair and a real pole with compensation; without, a pair that the TCP
# stiffness sets though the base carries most of its energy.
MODES = {True: [Mode(-1.0 + 1.7j, 0.0, 0.0), Mode(-2.0 + 0j, 0.0, 0.0), Mode(-4.3 + 16.9j, 0.95, 0.47)],
         False: [Mode(-0.7 + 12.5j, 0.14, 0.49), Mode(-1.1 + 1.8j, 0.0, 0.0)]}


def test_deviations_computes_the_poles_it_cites(monkeypatch):
    monkeypatch.setattr(deviations, "admittance_verdicts", lambda scenario, admittances: VERDICTS)
    monkeypatch.setattr(deviations, "table3_modes", lambda study: (MODES, 0.7))
    listed = dict(deviations.deviations(_entries()))
    assert "unstable here at +0.12 1/s" in listed["Justin's torso is centred over the base"]
    damping = listed["The TCP's modes are damped less than Table 3's 0.7"]
    assert "at the TCP are -4.30 +/- 16.90j (zeta 0.25); each moves" in damping
    assert "(|s| as K^e, e 0.47-0.47)" in damping
    assert "The least damped pair, -1.00 +/- 1.70j (zeta 0.51), is the torso's" in damping
    assert "TCP stiffness moves is -0.70 +/- 12.50j, zeta 0.056 (TCP share 0.14" in damping
    assert listed["E1's trajectory duration"] == deviations._e1_text(_entries())
    assert "E2 without compensation on the type (1,2) platform" not in listed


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


def test_type12_e2_without_compensation_is_a_deviation_with_the_lag_rates(monkeypatch):
    monkeypatch.setattr(deviations, "_lag_rates", lambda: {20.0: 0.495, 100.0: -0.327})
    failed = _claim("e2_stable_without_compensation", None, holds=False,
                    text="without compensation E2 still settles at Table 3's gains (verdict: unstable, "
                    "the base speed (+0.344 1/s over 5.00-8.00 s) grows)")
    entries = [types.SimpleNamespace(section="Experiments on the type12 platform", claims=[failed])]
    text = deviations._type12_e2_text(entries)
    assert "does not settle without it (unstable, the base speed (+0.344 1/s over 5.00-8.00 s) grows)" in text
    assert "(20 rad/s: +0.49 1/s; 100 rad/s: -0.33 1/s)" in text
    held = dataclasses.replace(failed, holds=True)
    assert deviations._type12_e2_text([types.SimpleNamespace(section=entries[0].section, claims=[held])]) == ""
