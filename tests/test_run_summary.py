"""The run summary's verdict: stable, unstable, or undetermined for a run too short."""

import types

import numpy as np
import pytest

from wbimp_drake.analysis.run_summary import (
    SETTLE_WINDOW,
    cut_parts,
    peak_push_force,
    settle_time,
    verdict,
)
from wbimp_drake.scenario.schema import Scenario


def test_settle_time_is_never_after_the_run_and_needs_a_sample_after_the_disturbance():
    time = np.linspace(0, 1, 11)
    error = np.array([0.0, 0.5, 0.5, 0.02, 0.005, 0.004, 0.003, 0.002, 0.001, 0.0, 0.0])
    assert settle_time(time, error, band=0.01) == pytest.approx(0.4)
    assert np.isnan(settle_time(time, np.full(11, 1.0), band=0.01))
    # The disturbance ends after the last sample: nothing shows the error settled.
    assert np.isnan(settle_time(time, np.zeros(11), band=0.01, after=1.3))
    assert settle_time(time, np.zeros(11), band=0.01, after=0.95) <= time[-1]


def e2_like(duration):
    scenario = Scenario()
    scenario.push.force, scenario.push.start, scenario.push.duration = [80.0, 0, 0], 0.5, 0.8
    scenario.push.ramp = 0.2
    scenario.simulation.duration = duration
    return scenario


def fake_run(duration, error=0.0):
    time = np.arange(0.0, duration + 1e-12, 0.005)
    log = types.SimpleNamespace(
        time=time, q=np.zeros((time.size, 1)), v=np.zeros((time.size, 1)),
        tau_q=np.zeros((time.size, 1)), diverged=False,
        push_force=np.zeros((time.size, 3)))
    run = types.SimpleNamespace(storage=np.zeros(time.size), tcp_error=np.full(time.size, error))
    return log, run


@pytest.mark.parametrize("duration, cut, judged", [
    (1.0, {"trajectory": False, "push": True, "settle_window": True}, "undetermined"),
    (1.3 + SETTLE_WINDOW / 2, {"trajectory": False, "push": False, "settle_window": True},
     "undetermined"),
    (1.3 + SETTLE_WINDOW, {"trajectory": False, "push": False, "settle_window": False}, "stable"),
])
def test_a_run_cut_before_its_settle_window_is_undetermined(duration, cut, judged):
    scenario = e2_like(duration)
    log, run = fake_run(duration)
    assert cut_parts(scenario, float(log.time[-1])) == cut
    result, because = verdict(scenario, log, run, settle_time(log.time, run.tcp_error, after=1.3))
    assert result == judged
    if judged == "undetermined":
        assert because.startswith(f"the run ends at {log.time[-1]:.3f} s, which cuts the ")
        assert ("push" in because) == cut["push"]
    else:
        assert because is None


def test_a_long_run_that_does_not_settle_is_unstable_and_a_diverged_one_always():
    scenario = e2_like(8.0)
    log, run = fake_run(8.0, error=0.05)
    assert verdict(scenario, log, run, float("nan")) == ("unstable", None)
    short_log, short_run = fake_run(1.0)
    short_log.diverged = True
    assert verdict(e2_like(1.0), short_log, short_run, float("nan")) == ("unstable", None)


def test_the_trajectory_counts_as_cut_like_the_push():
    scenario = Scenario()
    scenario.tcp_motion.displacement, scenario.tcp_motion.duration = [0.3, 0, 0], 2.0
    assert cut_parts(scenario, 1.5) == {"trajectory": True, "push": False, "settle_window": True}
    assert cut_parts(scenario, 2.5 + SETTLE_WINDOW) == {
        "trajectory": False, "push": False, "settle_window": False}


def test_peak_push_force():
    log = types.SimpleNamespace(push_force=np.array([[0.0, 0, 0], [3.0, 4.0, 0], [1.0, 0, 0]]))
    assert peak_push_force(log) == pytest.approx(5.0, abs=1e-12)
