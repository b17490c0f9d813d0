"""The run verdict from the decay of the motion (analysis/decay.py, analysis/run_summary.py).

The recorded runs are in tests/fixtures/verdict/, written by
scripts/make_verdict_fixtures.py (their signals every 25 ms; the script names the
scenario and overrides of each).
"""

import types
from pathlib import Path

import numpy as np
import pytest

from wbimp_drake.analysis.decay import fit_decay, min_fit_span
# Only what the settle-band verdict also had, at module level: the tests of the
# recorded runs then also run against it (git stash).
from wbimp_drake.analysis.run_summary import disturbance_ends, settle_time, verdict
from wbimp_drake.scenario.loading import load_scenario
from wbimp_drake.scenario.overrides import apply_overrides
from wbimp_drake.scenario.schema import Scenario

ROOT = Path(__file__).resolve().parents[1]
FIXTURES = ROOT / "tests" / "fixtures" / "verdict"


def fake_run(time, joint_speed, base_speed=None, tcp_error=None, *, stopped="",
             storage=None, external_power=None):
    """A log and its analysis with the given motion signals (nr = 1, one joint)."""
    n = time.size
    base_speed = np.zeros(n) if base_speed is None else base_speed
    log = types.SimpleNamespace(
        time=time, q=np.zeros((n, 2)), v=np.column_stack([base_speed, joint_speed]),
        r_des=np.zeros((n, 1)), tau_q=np.zeros((n, 1)), push_force=np.zeros((n, 3)),
        diverged=bool(stopped), diverged_at=float(time[-1]) if stopped else float("nan"),
        diverged_because=stopped)
    run = types.SimpleNamespace(
        time=time, tcp_error=np.zeros(n) if tcp_error is None else tcp_error,
        storage=np.zeros(n) if storage is None else storage,
        external_power=np.zeros(n) if external_power is None else external_power)
    return log, run


def judge(scenario, log, run):
    """The verdict as summarize() reaches it (this call is the same before and after
    the verdict judged the decay, so each test also ran against the settle-band verdict)."""
    last = max([0.0] + [t for t in disturbance_ends(scenario).values() if t is not None])
    return verdict(scenario, log, run, settle_time(log.time, run.tcp_error, after=last))


TIME = np.arange(0.0, 12.0 + 1e-9, 0.005)


def ringing(rate, omega=12.0, amplitude=1e-3, time=TIME):
    return amplitude * np.exp(rate * time) * np.abs(np.sin(omega * time))


@pytest.mark.parametrize("rate", [0.03, -0.05, 0.4, -0.8])
def test_the_fitted_rate_of_a_ringing_envelope(rate):
    decay = fit_decay(TIME, ringing(rate), start=0.0)
    assert decay.growth_rate == pytest.approx(rate, abs=0.01)
    assert decay.window == (6.0, 12.0)  # the later half
    assert decay.grows(0.01) == (rate > 0) and decay.decays(0.01) == (rate < 0)


def test_a_fit_needs_its_windows_and_a_motion_that_comes_to_rest_decays():
    assert fit_decay(TIME[TIME <= 1.9], ringing(-1.0)[TIME <= 1.9], start=0.0) is None
    assert min_fit_span() == pytest.approx(2.0)
    at_rest = fit_decay(TIME, ringing(-8.0), start=0.0)  # down to 1e-40 by the end
    assert at_rest.at_rest and at_rest.decays(0.01)
    still = fit_decay(TIME, np.zeros(TIME.size), start=0.0)
    assert not still.moved and not still.decays(0.01)


def test_a_slow_growth_is_unstable_though_the_tcp_stays_in_its_band():
    log, run = fake_run(TIME, ringing(0.03), tcp_error=ringing(0.03))
    judged, because = judge(Scenario(), log, run)
    assert judged == "unstable" and because.endswith("(+0.030 1/s over 6.00-12.00 s) grows")


def test_a_slow_decay_is_stable():
    log, run = fake_run(TIME, ringing(-0.05), base_speed=ringing(-0.05, omega=7.0))
    assert judge(Scenario(), log, run)[0] == "stable"


def test_a_ringing_that_does_not_decay_is_never_stable():
    log, run = fake_run(TIME, ringing(0.0))
    judged, because = judge(Scenario(), log, run)
    assert judged == "unstable" and "does not decay" in because


def test_a_fast_transient_does_not_hide_a_slow_growth():
    log, run = fake_run(TIME, ringing(-3.0, amplitude=1.0) + ringing(0.05, amplitude=1e-4))
    assert judge(Scenario(), log, run)[0] == "unstable"


def test_a_speed_that_wanders_without_a_measurable_trend_is_undetermined():
    """A base creeping on after the motion (the type (1,2) platform after E1): its
    envelope neither decays nor grows by more than the fit's scatter."""
    creep = 1e-4 * (1.0 + 0.9 * np.sin(2.1 * TIME) * np.cos(5.3 * TIME)) * np.abs(np.sin(12.0 * TIME))
    log, run = fake_run(TIME, ringing(-1.0), base_speed=creep)
    judged, because = judge(Scenario(), log, run)
    assert judged == "undetermined" and because.endswith("a longer run will tell")


def test_a_run_in_which_nothing_moves_is_undetermined():
    log, run = fake_run(TIME, np.zeros(TIME.size))
    judged, because = judge(Scenario(), log, run)
    assert judged == "undetermined" and "nothing moves" in because


def static_overload(energy_leak):
    """A push that rises and then holds: the storage follows the injected energy."""
    injected_power = np.where(TIME < 1.0, 2.0, 0.0)
    storage = np.concatenate([[0.0], np.cumsum(0.5 * (injected_power[1:] + injected_power[:-1])
                                               * np.diff(TIME))])
    return fake_run(TIME, ringing(-2.0), stopped="arm_2_joint reached its torque limit",
                    storage=storage + energy_leak * TIME, external_power=injected_power)


def test_a_torque_limit_under_a_static_overload_is_saturation_naming_the_joint():
    judged, because = judge(Scenario(), *static_overload(0.0))
    assert judged == "saturated" and because.startswith("arm_2_joint reached its torque limit")


def test_a_torque_limit_with_energy_growth_is_unstable():
    judged, because = judge(Scenario(), *static_overload(0.1))
    assert judged == "unstable" and "torque limit" in because


def recorded(name):
    """(scenario, log, run, fixture) of a run recorded by scripts/make_verdict_fixtures.py."""
    data = np.load(FIXTURES / f"{name}.npz")
    scenario = apply_overrides(load_scenario(ROOT / "diagrams" / str(data["scenario"])),
                               [str(o) for o in data["overrides"]])
    time, joint, base = data["time"], data["joint_speed"], data["base_speed"]
    log, run = fake_run(time, joint, base, data["tcp_error"])
    return scenario, log, run, data


@pytest.mark.parametrize("name", ["e1_lag50_off", "tiago_a_small", "tiago_b_small", "tiago_c_small_2ms"])
def test_recorded_runs_that_grow_within_the_band_are_not_stable(name):
    """E1 on the 50 rad/s lag platform without compensation (16 s), and TIAGo at the
    two points of its shipped map where only the 1 kHz sampled verdict is unstable
    (a 1 N pull, 40 s): the TCP error stays within 1 cm, the motion grows."""
    scenario, log, run, _ = recorded(name)
    assert np.all(run.tcp_error[log.time > 3.0] < 0.01)
    judged, because = judge(scenario, log, run)
    assert judged == "unstable" and because.endswith(" grows")


@pytest.mark.parametrize("name", ["tiago_a_e2", "tiago_b_e2"])
def test_tiago_pulled_at_its_sampled_unstable_points_is_not_stable(name):
    """TIAGo's E2 (20 N pull, its own 8 s) at the same two points."""
    scenario, log, run, _ = recorded(name)
    assert judge(scenario, log, run)[0] == "unstable"


def fitted_rate(name):
    from wbimp_drake.analysis.run_summary import fit_motion

    scenario, log, run, data = recorded(name)
    decays = fit_motion(scenario, log, run)
    return (max(d.growth_rate for d in decays.values()),
            float(data["predicted_continuous"]), float(data["predicted_sampled"]))


def test_the_fitted_rate_follows_the_sampled_prediction_where_the_verdicts_disagree():
    """Where the continuous and the sampled loop disagree (on TIAGo's map at its
    nominal posture), the run's envelope grows as the sampled loop at the run's last
    posture says: within 20 % (measured: 1 %) at TIAGo's three points, two of its
    1 kHz map and one of its map at 2 ms. The continuous rate there is 0.04-0.11 1/s
    lower. On E1's lag platform (both unstable) the fit is within 20 % of the sampled
    rate and 84 % above the continuous one."""
    for name in ("tiago_a_small", "tiago_b_small", "tiago_c_small_2ms", "e1_lag50_off"):
        fitted, continuous, sampled = fitted_rate(name)
        assert str(recorded(name)[3]["predicted_posture"]) == "final"
        assert fitted == pytest.approx(sampled, rel=0.2)
        assert fitted != pytest.approx(continuous, rel=0.2)
    for name in ("tiago_a_small", "tiago_b_small", "tiago_c_small_2ms"):
        assert fitted_rate(name)[0] == pytest.approx(fitted_rate(name)[2], rel=0.02)
    fitted, _, sampled = fitted_rate("tiago_fast_short")  # 6 s: +0.466 against +0.471
    assert fitted == pytest.approx(sampled, rel=0.05)


def test_the_prediction_is_made_at_the_runs_posture_not_the_nominal_one():
    """TIAGo's posture is given by joint name: the prediction at the run's last
    positions rewrites it by name. The 1 N pull at point b moves the null space
    (arm_3_joint by 0.025 rad) and with it the growth rate: at the nominal posture
    the sampled loop says +0.025 1/s, 35 % below the run's +0.039; at the last
    posture +0.0386."""
    from wbimp_drake.analysis.predicted_rate import predicted_rates

    scenario, _, _, data = recorded("tiago_b_small")
    fitted = fitted_rate("tiago_b_small")[0]
    at_end = predicted_rates(scenario, data["final_positions"])
    assert at_end["posture"] == "final"
    assert at_end["sampled"] == pytest.approx(float(data["predicted_sampled"]), abs=1e-9)
    assert at_end["sampled"] == pytest.approx(fitted, rel=0.02)
    nominal = predicted_rates(scenario)
    assert nominal["posture"] == "nominal" and nominal["sampled"] != pytest.approx(fitted, rel=0.2)


def test_a_short_run_at_an_unstable_admittance_is_never_stable():
    """6 s at a point of TIAGo's map at +0.43 1/s (continuous)."""
    scenario, log, run, data = recorded("tiago_fast_short")
    assert float(data["predicted_continuous"]) > 0.4
    assert judge(scenario, log, run)[0] in ("unstable", "undetermined")
    cut = log.time <= 3.0  # the same run cut 1.7 s after its push
    short_log, short_run = fake_run(log.time[cut], log.v[cut, 1], log.v[cut, 0], run.tcp_error[cut])
    assert judge(scenario, short_log, short_run)[0] == "undetermined"


def test_end_to_end_a_short_run_at_an_unstable_admittance_is_not_stable():
    """The shortest whole run: 3.5 s of the 3-DOF robot without compensation, where the
    linearized loop grows at +0.36 1/s, pulled by 2 mN: its TCP error stays under 1 mm,
    inside the band the settle-band verdict judged by. The growing pair turns at
    1.3 rad/s, slower than the 0.5 s windows resolve: 2 s after the push cannot tell."""
    from wbimp_drake.analysis.energy import analyze_run
    from wbimp_drake.analysis.run_summary import summarize
    from wbimp_drake.loop.simulation import simulate

    scenario = apply_overrides(load_scenario(ROOT / "diagrams" / "linear3dof_push.yaml"), [
        "impedance.compensation=false", "push.force=[0.002, 0.0, 0.0]", "simulation.duration=3.5"])
    log = simulate(scenario)
    summary = summarize(scenario, log, analyze_run(scenario, log))
    assert summary["tcp_error_max"] < 1e-3
    assert summary["verdict"] in ("unstable", "undetermined") and not summary["stable"]
    assert summary["growth_window"] == pytest.approx([1.5, 3.5])
    predicted = summary["predicted_growth_rate"]
    assert predicted["continuous"] == pytest.approx(0.357, abs=0.005)
    assert predicted["sampled"] == pytest.approx(predicted["continuous"], abs=0.005)
    assert predicted["sampled_period"] == scenario.simulation.control_period


def test_the_prediction_is_the_held_loops_rate_and_none_without_a_linearization():
    from wbimp_drake.analysis.predicted_rate import predicted_rates

    scenario = apply_overrides(load_scenario(ROOT / "diagrams" / "linear3dof_push.yaml"), [
        "impedance.compensation=false", "simulation.control_period=0.1"])
    predicted = predicted_rates(scenario)
    assert predicted["posture"] == "nominal"
    assert predicted["continuous"] == pytest.approx(0.357, abs=1e-3)  # the paper's 0.357 +/- 1.308j
    assert predicted["sampled_period"] == 0.1 and predicted["sampled"] != pytest.approx(
        predicted["continuous"], abs=0.01)  # 10 Hz moves the pair
    type12 = apply_overrides(load_scenario(ROOT / "diagrams" / "justin_e1.yaml"), ["platform.kind=type12"])
    assert predicted_rates(type12) == {
        "continuous": None, "sampled": None, "sampled_period": None, "posture": "nominal",
        "unavailable_because": "the type12 platform does not linearize"}


def test_a_window_without_motion_amid_moving_ones_does_not_break_the_fit():
    speed = ringing(0.2)
    speed[(TIME > 7.0) & (TIME < 7.6)] = 0.0  # a stop, then it moves on and grows
    decay = fit_decay(TIME, speed, start=0.0)
    assert not decay.at_rest and np.isfinite(decay.growth_rate) and decay.grows(0.01)
