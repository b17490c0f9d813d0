"""wbimp_drake.studies.reproduce.experiment_choices: the studies of E1's trajectory
duration and E3's touch, on hand-made numbers and on one short run."""

import math

import numpy as np
import pytest

from claim_records import record_problems
from wbimp_drake.studies.reproduce import experiment_choices as choices
from wbimp_drake.studies.reproduce.shipped import scenario_file


def _found(ratio_rms=(0.17, 0.33, 0.21), ratio_kinetic=(0.01, 0.006, 0.02)):
    found = {}
    for duration, rms, kinetic in zip((0.5, 1.0, 2.0), ratio_rms, ratio_kinetic):
        found[duration, False] = {"after_rms": 0.002, "after_kinetic_peak": 2.0}
        found[duration, True] = {"after_rms": 0.002 * rms, "after_kinetic_peak": 2.0 * kinetic}
    return found


def test_the_duration_claim_reads_the_largest_ratio_of_every_duration():
    claim = choices.e1_every_duration(_found())
    assert claim.holds and claim.ours == pytest.approx(0.33, abs=1e-12)
    assert (claim.bound, claim.sense) == (0.5, "at most") and record_problems(claim.record()) == []
    assert "(0.5, 1, 2 s)" in claim.text
    assert not choices.e1_every_duration(_found(ratio_rms=(0.17, 0.51, 0.21))).holds
    # A run cut before the end of its trajectory has nothing after it: no number, no claim.
    cut = _found()
    cut[1.0, True]["after_rms"] = cut[1.0, False]["after_rms"] = float("nan")
    assert not choices.e1_every_duration(cut).holds and math.isnan(choices.e1_every_duration(cut).ours)


def test_the_duration_table_lists_both_numbers_and_their_ratio():
    lines = choices.table(_found())
    assert lines[1] == ("1 s: TCP error RMS after the trajectory (mm) 0.66 with, 2 without (ratio 0.33); "
                        "kinetic energy peak after the trajectory (J) 0.012 with, 2 without (ratio 0.006)")
    assert choices.ratios(_found(), "after_rms") == pytest.approx({0.5: 0.17, 1.0: 0.33, 2.0: 0.21}, abs=1e-12)


def test_a_duration_run_keeps_the_time_after_its_trajectory():
    scenario = scenario_file("justin_e1.yaml")
    scenario.simulation.duration = scenario.tcp_motion.start + scenario.tcp_motion.duration + 0.5
    found = choices.duration_runs(scenario, (0.5,))
    assert set(found) == {(0.5, True), (0.5, False)}
    for metrics in found.values():
        assert metrics["release"] == pytest.approx(scenario.tcp_motion.start + 0.5, abs=1e-12)
        assert np.isfinite(metrics["after_rms"]) and metrics["after_kinetic_peak"] > 0
    # Half a second after a 0.5 s trajectory the uncompensated loop still rings.
    assert found[0.5, True]["after_rms"] < 0.5 * found[0.5, False]["after_rms"]


def test_a_touch_line_says_when_and_where_the_limit_came_and_the_peak_at_table_3():
    metrics = {"grip": 0.3, "pitch_torque_peak": 33.4}
    found = {(0.01, "E3"): (None, None, metrics, {"diverged_at": 3.36,
                                                  "diverged_because": "torso1_joint reached its torque limit"}),
             (0.01, "Table 3"): (None, None, metrics, {"diverged_at": float("nan"), "diverged_because": ""})}
    assert choices._touch_line(0.01, found) == (
        "10 mm: at E3's admittance torso1_joint reached its torque limit 3.06 s after the touch; "
        "at Table 3's, torso pitch peak 33 Nm")
    found[0.01, "E3"] = found[0.01, "Table 3"]
    assert choices._touch_line(0.01, found).startswith("10 mm: at E3's admittance no limit in the run;")


def test_the_touch_is_at_most_a_centimetre_and_among_the_touches_studied():
    from wbimp_drake.studies.reproduce.manifest import MANIFEST

    touch = np.linalg.norm(scenario_file(choices.TOUCH_SCENARIO).operator_hand.displacement)
    assert touch <= 0.01 and touch in MANIFEST.experiments.e3_touches
    assert scenario_file("justin_e1.yaml").tcp_motion.duration in MANIFEST.experiments.e1_durations
