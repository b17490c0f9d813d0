"""wbimp_drake.studies.reproduce.experiment_claims: E1-E3's claims on hand-made runs."""

import types

import pytest

from wbimp_drake.studies.reproduce import experiment_claims as claims


def _run(verdict="stable", stable=True, **metrics):
    summary = {"verdict": verdict, "stable": stable, "settle_time": None,
               "diverged_at": None, "diverged_because": ""}
    summary.update(metrics.pop("summary", {}))
    return types.SimpleNamespace(summary=summary, metrics=metrics,
                                 base_reversals=metrics.pop("base_reversals", 0))


def test_e1_swing_ratio_against_the_bound():
    result = types.SimpleNamespace(
        runs={True: _run(pitch_swing=0.1), False: _run(pitch_swing=0.25)})
    claim = claims.e1_torso_pitch_swing(result)
    assert claim.holds and claim.ours == pytest.approx(0.4, abs=1e-15)
    assert (claim.bound, claim.sense, claim.tolerance) == (claims.E1_SWING_RATIO, "at most", None)
    result.runs[True].metrics["pitch_swing"] = 0.2  # 0.8 > 0.5
    assert not claims.e1_torso_pitch_swing(result).holds
    result.runs[False].metrics["pitch_swing"] = 0.0
    assert claims.e1_torso_pitch_swing(result).ours == float("inf")


def test_no_claim_holds_on_an_undetermined_run():
    result = types.SimpleNamespace(runs={True: _run(verdict="undetermined", pitch_swing=0.0),
                                         False: _run(pitch_swing=1.0)})
    assert not claims.e1_torso_pitch_swing(result).holds
    assert not claims.e1_reaches_target(result).holds
    assert claims.e1_stable_without_compensation(result).holds


def test_e3_touch_limit_time_counts_from_the_touch():
    touch = _run(stable=False, grip=1.0, touch=0.005, summary={
        "diverged_at": 2.2, "diverged_because": "torso2_joint reached its torque limit"})
    claim = claims.e3_touch_limit_time(types.SimpleNamespace(runs={"touch": touch}))
    assert claim.holds and claim.ours == pytest.approx(1.2, abs=1e-12)
    assert "a touch of 0.5 cm" in claim.text
    # Within the paper's 1.5 s +/- 0.5 s, either side.
    for late in (1.5 - 0.55, 1.5 + 0.55):
        touch.summary["diverged_at"] = 1.0 + late
        assert not claims.e3_touch_limit_time(types.SimpleNamespace(runs={"touch": touch})).holds


def test_e1_after_the_trajectory_compares_the_oscillation_not_the_lag():
    on, off = _run(after_rms=0.0006, after_kinetic_peak=0.014), _run(after_rms=0.0018, after_kinetic_peak=2.3)
    result = types.SimpleNamespace(runs={True: on, False: off})
    rms, kinetic = claims.e1_tcp_oscillation(result), claims.e1_kinetic_energy_oscillation(result)
    assert rms.holds and rms.ours == pytest.approx(1 / 3, abs=1e-15)
    assert kinetic.holds and kinetic.ours == pytest.approx(0.014 / 2.3, abs=1e-15)
    on.metrics["after_rms"] = 0.001  # 0.56 of the uncompensated RMS
    assert not claims.e1_tcp_oscillation(result).holds


def test_e3_transient_counts_from_the_release():
    on = _run(tcp_error_max=0.05, settle_fine=1.2, release=2.0, summary={"settle_time": 2.4})
    result = types.SimpleNamespace(runs={True: on})
    transient = claims.e3_transient_duration(result)
    assert transient.holds and transient.ours == pytest.approx(1.2, abs=1e-12)
    back = claims.e3_back_fast_after_release(result)
    assert back.holds and back.ours == pytest.approx(0.4, abs=1e-12)
    on.metrics["tcp_error_max"] = 0.01  # stays within twice the band
    assert not claims.e3_transient_duration(result).holds


def test_e3_unstable_needs_a_growing_linearization():
    off = _run(stable=False, growth_rate=0.11)
    claim = claims.e3_unstable_without_compensation(types.SimpleNamespace(runs={False: off}))
    assert claim.holds and "e-folding 9.1 s" in claim.text
    off.metrics["growth_rate"] = -0.1
    assert not claims.e3_unstable_without_compensation(types.SimpleNamespace(runs={False: off})).holds


def test_e2_velocity_limit_reached_and_never_exceeded():
    limited = _run(rd_des_peak=[0.95, 0.5], speed_limit=[1.0, 1.0])
    result = types.SimpleNamespace(runs={"limited": limited})
    claim = claims.e2_velocity_limit(result)
    assert claim.holds and claim.ours == pytest.approx(0.95, abs=1e-15)
    limited.metrics["rd_des_peak"] = [1.01, 0.5]
    assert not claims.e2_velocity_limit(result).holds
    limited.metrics["rd_des_peak"] = [0.5, 0.5]
    assert not claims.e2_velocity_limit(result).holds
