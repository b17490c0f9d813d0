"""The run summary: settling, the judge window, peaks (the decay verdict: test_run_verdict.py)."""

import types

import numpy as np
import pytest

from wbimp_drake.analysis.run_summary import (
    JUDGE_WINDOW,
    judged_tcp_error,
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
    """A run whose one joint rings down at 2 1/s (the base, nr = 1, stays still)."""
    time = np.arange(0.0, duration + 1e-12, 0.005)
    speed = np.exp(-2.0 * time) * np.abs(np.sin(12.0 * time))
    log = types.SimpleNamespace(
        time=time, q=np.zeros((time.size, 2)), v=np.column_stack([np.zeros(time.size), speed]),
        r_des=np.zeros((time.size, 1)), tau_q=np.zeros((time.size, 1)), diverged=False,
        diverged_at=float("nan"), diverged_because="", push_force=np.zeros((time.size, 3)))
    run = types.SimpleNamespace(time=time, storage=np.zeros(time.size), tcp_error=np.full(time.size, error),
                                external_power=np.zeros(time.size))
    return log, run


@pytest.mark.parametrize("duration, cut, judged", [
    (1.0, {"trajectory": False, "push": True, "judge_window": True}, "undetermined"),
    (1.3 + JUDGE_WINDOW / 2, {"trajectory": False, "push": False, "judge_window": True},
     "undetermined"),
    (1.3 + JUDGE_WINDOW, {"trajectory": False, "push": False, "judge_window": False}, "stable"),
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
        assert because == "the motion decays and the TCP error ends within the band"


def test_a_long_run_that_does_not_settle_is_unstable_and_a_diverged_one_always():
    scenario = e2_like(8.0)
    log, run = fake_run(8.0, error=0.05)
    assert verdict(scenario, log, run, float("nan")) == (
        "unstable", "the motion decays but the TCP error ends outside the 0.01 m band")
    short_log, short_run = fake_run(1.0)
    short_log.diverged, short_log.diverged_at = True, 0.5
    short_log.diverged_because = "kinetic energy 1e5 J exceeded simulation.max_kinetic_energy"
    assert verdict(e2_like(1.0), short_log, short_run, float("nan")) == (
        "unstable", f"stopped at t = 0.500 s: {short_log.diverged_because}")


def test_the_trajectory_counts_as_cut_like_the_push():
    scenario = Scenario()
    scenario.tcp_motion.displacement, scenario.tcp_motion.duration = [0.3, 0, 0], 2.0
    assert cut_parts(scenario, 1.5) == {"trajectory": True, "push": False, "judge_window": True}
    assert cut_parts(scenario, 2.5 + JUDGE_WINDOW) == {
        "trajectory": False, "push": False, "judge_window": False}


def test_peak_push_force():
    log = types.SimpleNamespace(push_force=np.array([[0.0, 0, 0], [3.0, 4.0, 0], [1.0, 0, 0]]))
    assert peak_push_force(log) == pytest.approx(5.0, abs=1e-12)


def short_push_run(overrides):
    from wbimp_drake.analysis.energy import analyze_run
    from wbimp_drake.analysis.run_summary import summarize
    from wbimp_drake.loop.simulation import simulate
    from wbimp_drake.scenario.loading import load_scenario, shipped_scenario
    from wbimp_drake.scenario.overrides import apply_overrides

    scenario = apply_overrides(load_scenario(shipped_scenario("linear3dof_push.yaml")), overrides)
    log = simulate(scenario)
    return log, summarize(scenario, log, analyze_run(scenario, log), predict=False)


def test_the_log_ends_at_the_simulated_time_when_log_period_does_not_divide_it():
    log, summary = short_push_run(["simulation.duration=0.3", "simulation.log_period=0.0123"])
    assert summary["sim_time"] == pytest.approx(0.3, abs=1e-12)
    assert np.all(np.diff(log.time) > 0) and log.time.size == 26  # 24 periods, 0.2952 s, 0.3 s


def test_a_diverging_push_reports_the_force_it_applied():
    log, summary = short_push_run(["push.force=[1e9, 0.0, 0.0]", "push.start=0.05",
                                   "simulation.duration=0.2"])
    assert summary["diverged"] and summary["verdict"] == "unstable"
    assert summary["sim_time"] == pytest.approx(summary["diverged_at"])
    # The ramp's force at the stop (1e9 N times its share of the 0.2 s ramp), not 0.
    assert summary["push_force_peak"] > 1e4


def test_pressed_against_a_surface_the_pressing_offset_is_not_a_tcp_error():
    """A TCP held 10 mm inside a wall (normal x) and 3 mm off along it: the verdict
    reads the 3 mm, so a decaying run at rest in contact settles; in free space the
    same 10 mm offset is an error outside the 1 cm band."""
    duration = 1.3 + JUDGE_WINDOW
    log, run = fake_run(duration)
    run.tcp_position = np.tile([0.5 + 0.0104, 0.003, 1.0], (log.time.size, 1))
    run.tcp_error = np.linalg.norm(run.tcp_position - [0.5, 0.0, 1.0], axis=1)
    log.tcp_des = np.tile([0.5, 0.0, 1.0, 1.0, 0.0, 0.0, 0.0], (log.time.size, 1))
    free, wall = e2_like(duration), e2_like(duration)
    wall.environment.surface.stiffness = 2000.0
    wall.environment.surface.normal = [-1.0, 0.0, 0.0]
    np.testing.assert_allclose(judged_tcp_error(wall, log, run), 0.003, rtol=1e-12)
    np.testing.assert_allclose(judged_tcp_error(free, log, run), run.tcp_error)
    for scenario, judged in ((wall, "stable"), (free, "unstable")):
        error = judged_tcp_error(scenario, log, run)
        assert verdict(scenario, log, run, settle_time(log.time, error, after=1.3))[0] == judged
