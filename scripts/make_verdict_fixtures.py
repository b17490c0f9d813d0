"""Writes tests/fixtures/verdict/*.npz: the motion signals of runs too long for the suite.

The run verdict (wbimp_drake/analysis/run_summary.py) is tested on these recorded
signals (tests/test_run_verdict.py): each file holds the time, the TCP error and
the norms of the joint and base speeds of one run, every DECIMATION-th logged
sample, with the scenario file and overrides that made it, its last positions and
the rates the linearized loop predicts at them. About five minutes of CPU:

    python scripts/make_verdict_fixtures.py [name ...]
"""

import copy
import sys
from pathlib import Path

import numpy as np

from wbimp_drake.analysis.energy import analyze_run
from wbimp_drake.analysis.predicted_rate import predicted_rates
from wbimp_drake.analysis.run_summary import motion_signals
from wbimp_drake.loop.simulation import simulate
from wbimp_drake.scenario.loading import load_scenario
from wbimp_drake.scenario.overrides import apply_overrides

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "tests" / "fixtures" / "verdict"
DECIMATION = 5  # of the 5 ms log: a sample every 25 ms

# The two points of TIAGo's shipped map (diagrams/tiago.yaml, 21 x 21, --sampled)
# where the 1 kHz sampled verdict is unstable and the continuous one stable, one
# where the continuous map says +0.43 1/s, and one of the map sampled at 2 ms; the
# map's axes keep Table 3's ratios.
TIAGO_POINTS = {"a": (1.7077149461898806, 19.952623149688797),
                "b": (2.095670219841026, 19.952623149688797),
                "fast": (3.8729833462074175, 10.0),
                # sampled at 2 ms (--set simulation.control_period=0.002), a third
                # point where the sampled verdict is unstable and the continuous stable
                "c": (1.3915788418568702, 19.952623149688797)}


def tiago_admittance(point):
    mass, damping = TIAGO_POINTS[point]
    return [f"admittance.mass=[{mass}, {mass}, {mass / 3}]",
            f"admittance.damping=[{damping}, {damping}, {damping / 3}]",
            "impedance.compensation=false"]


CASES = {
    # E1 on a 50 rad/s lag platform without compensation, 16 s.
    "e1_lag50_off": ("justin_e1.yaml", ["impedance.compensation=false", "platform.kind=lag",
                                        "platform.lag.bandwidth=50", "simulation.duration=16"]),
    # TIAGo's E2 (20 N pull) at its shipped 8 s at the two points.
    "tiago_a_e2": ("tiago_e2.yaml", tiago_admittance("a")),
    "tiago_b_e2": ("tiago_e2.yaml", tiago_admittance("b")),
    # A 1 N pull keeps the motion linear; 40 s let the slow growth show.
    "tiago_a_small": ("tiago_e2.yaml", tiago_admittance("a") + [
        "push.force=[1.0, 0.0, 0.0]", "simulation.duration=40"]),
    "tiago_b_small": ("tiago_e2.yaml", tiago_admittance("b") + [
        "push.force=[1.0, 0.0, 0.0]", "simulation.duration=40"]),
    "tiago_c_small_2ms": ("tiago_e2.yaml", tiago_admittance("c") + [
        "push.force=[1.0, 0.0, 0.0]", "simulation.duration=40", "simulation.control_period=0.002"]),
    # A short run (6 s) at a point the continuous map calls unstable.
    "tiago_fast_short": ("tiago_e2.yaml", tiago_admittance("fast") + [
        "push.force=[1.0, 0.0, 0.0]", "simulation.duration=6"]),
}


def case_scenario(name):
    scenario_file, overrides = CASES[name]
    return apply_overrides(load_scenario(ROOT / "diagrams" / scenario_file), list(overrides))


def write_fixture(name):
    scenario = case_scenario(name)
    log = simulate(copy.deepcopy(scenario))
    run = analyze_run(scenario, log)
    signals = motion_signals(log, run)
    keep = np.arange(0, log.time.size, DECIMATION)
    if keep[-1] != log.time.size - 1:
        keep = np.append(keep, log.time.size - 1)
    predicted = predicted_rates(scenario, log.q[-1])
    OUT.mkdir(parents=True, exist_ok=True)
    np.savez_compressed(
        OUT / f"{name}.npz", time=log.time[keep],
        **{key: value[keep] for key, value in signals.items()},
        scenario=CASES[name][0], overrides=np.array(CASES[name][1]),
        predicted_continuous=predicted["continuous"], predicted_sampled=predicted["sampled"],
        predicted_posture=predicted["posture"], final_positions=log.q[-1],
    )
    print(f"{name}: {log.time[-1]:g} s, predicted at the {predicted['posture']} posture "
          f"{predicted['continuous']:+.4f} 1/s (continuous), {predicted['sampled']:+.4f} 1/s (sampled)")


if __name__ == "__main__":
    for name in sys.argv[1:] or CASES:
        write_fixture(name)
