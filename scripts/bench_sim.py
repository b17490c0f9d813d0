"""Benchmark: real-time factor (simulated s per wall s) of the closed-loop simulations.

Prints one JSON line. All cases run in this process, one after the other:
E1 on Rollin' Justin with the ideal and with the type (1,2) platform, and the 3-DOF
loop pushed at its TCP; each with the controller sampled at 1 kHz.

    python scripts/bench_sim.py [--duration 3] [--integrator runge_kutta3]
"""

import argparse
import json
import platform
import resource

from wbimp_drake.scenarios import load_scenario, shipped_scenario
from wbimp_drake.simulation import INTEGRATORS, simulate

CASES = {
    "e1_ideal": ("justin_e1.yaml", "ideal"),
    "e1_type12": ("justin_e1.yaml", "type12"),
    "linear3dof": ("linear3dof_push.yaml", "ideal"),
}


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=3.0, help="simulated seconds per case")
    parser.add_argument("--integrator", choices=INTEGRATORS, default="runge_kutta3")
    args = parser.parse_args()
    result = {"duration": args.duration, "integrator": args.integrator,
              "machine": platform.processor() or platform.machine()}
    for name, (scenario_file, platform_kind) in CASES.items():
        scenario = load_scenario(shipped_scenario(scenario_file))
        scenario.platform.kind = platform_kind
        scenario.simulation.duration = args.duration
        scenario.simulation.integrator = args.integrator
        log = simulate(scenario)
        result[f"{name}_real_time_factor"] = round(log.time[-1] / log.wall_time, 3)
    result["peak_rss_mb"] = round(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024, 1)
    print(json.dumps(result))


if __name__ == "__main__":
    main()
