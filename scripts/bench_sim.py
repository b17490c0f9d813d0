"""Benchmark: real-time factor (simulated s per wall s) of the closed-loop simulations.

Prints one JSON line. All cases run in this process, one after the other, with the
controller sampled at 1 kHz: E1 on Rollin' Justin with the ideal and with the type
(1,2) platform, and the 3-DOF loop pushed at its TCP; each with every integrator
(the contenders), unless --integrator picks one. Each figure is the best of
--repeats runs, since a shared machine's speed drifts between runs. The accuracy of
each integrator is E1's (ideal platform) largest joint-position deviation from an
RK3 run at accuracy 1e-8.

    python scripts/bench_sim.py [--duration 3] [--integrator runge_kutta2] [--repeats 3]
"""

import argparse
import json
import platform
import resource

import numpy as np

from wbimp_drake.scenario.schema import load_scenario, shipped_scenario
from wbimp_drake.loop.simulation import INTEGRATORS, simulate

CASES = {
    "e1_ideal": ("justin_e1.yaml", "ideal"),
    "e1_type12": ("justin_e1.yaml", "type12"),
    "linear3dof": ("linear3dof_push.yaml", "ideal"),
}


# The reference of the accuracy figures: error-controlled RK3, tightly.
REFERENCE_ACCURACY = 1e-8


def run(scenario_file, platform_kind, integrator, duration, accuracy=None):
    scenario = load_scenario(shipped_scenario(scenario_file))
    scenario.platform.kind = platform_kind
    scenario.simulation.duration = duration
    scenario.simulation.integrator = integrator
    if accuracy is not None:
        scenario.simulation.accuracy = accuracy
    return simulate(scenario)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=3.0, help="simulated seconds per case")
    parser.add_argument("--integrator", choices=INTEGRATORS, help="only this one")
    parser.add_argument("--repeats", type=int, default=1, help="runs per figure (best counts)")
    args = parser.parse_args()
    integrators = [args.integrator] if args.integrator else list(INTEGRATORS)
    result = {"duration": args.duration, "repeats": args.repeats,
              "machine": platform.processor() or platform.machine()}
    reference = run(*CASES["e1_ideal"], "runge_kutta3", args.duration, REFERENCE_ACCURACY)
    for integrator in integrators:
        for name, (scenario_file, platform_kind) in CASES.items():
            logs = [run(scenario_file, platform_kind, integrator, args.duration)
                    for _ in range(max(1, args.repeats))]
            best = max(log.time[-1] / log.wall_time for log in logs)
            result[f"{name}_{integrator}_real_time_factor"] = round(best, 3)
            if name == "e1_ideal":
                deviation = np.abs(logs[0].q - reference.q).max()
                result[f"e1_ideal_{integrator}_max_position_error_rad"] = float(f"{deviation:.2g}")
    result["peak_rss_mb"] = round(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024, 1)
    print(json.dumps(result))


if __name__ == "__main__":
    main()
