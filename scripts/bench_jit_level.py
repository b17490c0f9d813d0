"""Benchmark: the kernels' LLVM optimization level, compile time against speed.

Prints one JSON line. For numba's default level 3 (``NUMBA_OPT=3``) and for the
package's own (common/jit.py: KERNEL_OPT_LEVEL, NUMBA_OPT unset), in this order and
then again in the other, each in fresh processes:

- ``compile_s``: a process with an empty numba cache (a temporary NUMBA_CACHE_DIR)
  compiles in the foreground what 0.01 s of E1 on the ideal platform's fast path
  calls, in CPU seconds (wall seconds in ``compile_wall_s``);
- ``real_time_factor``: a second process on that cache simulates E1's first
  --duration seconds on the fast path --repeats times; the best and the median.

    python scripts/bench_jit_level.py [--duration 2] [--repeats 5]
"""

import argparse
import json
import os
import subprocess
import sys
import tempfile

from wbimp_drake.common.jit import KERNEL_OPT_LEVEL

RUN = """
import json, resource, statistics, sys, time
from wbimp_drake.loop.simulation import simulate
from wbimp_drake.scenario.loading import load_scenario, shipped_scenario

def e1(duration):
    scenario = load_scenario(shipped_scenario("justin_e1.yaml"))
    scenario.simulation.duration = duration
    return scenario

duration, repeats = float(sys.argv[1]), int(sys.argv[2])
start = time.perf_counter()
simulate(e1(0.01), fast=True)
wall = time.perf_counter() - start
usage = resource.getrusage(resource.RUSAGE_SELF)
factors = []
for _ in range(repeats):
    begin = time.perf_counter()
    simulate(e1(duration), fast=True)
    factors.append(duration / (time.perf_counter() - begin))
print(json.dumps({"first_run_cpu_s": usage.ru_utime + usage.ru_stime, "first_run_wall_s": wall,
                  "best": max(factors), "median": statistics.median(factors)}))
"""


def run(level, cache, duration, repeats):
    environment = {**os.environ, "NUMBA_CACHE_DIR": cache, "WBIMP_NUMBA_BACKGROUND": "0"}
    environment.pop("NUMBA_OPT", None)
    if level is not None:
        environment["NUMBA_OPT"] = str(level)
    done = subprocess.run([sys.executable, "-c", RUN, str(duration), str(repeats)], env=environment,
                          check=True, capture_output=True, text=True)
    return json.loads(done.stdout.strip().splitlines()[-1])


def measure(level, duration, repeats):
    with tempfile.TemporaryDirectory() as cache:
        cold = run(level, cache, 0.01, 1)
        warm = run(level, cache, duration, repeats)
    return {"compile_s": round(cold["first_run_cpu_s"], 1), "compile_wall_s": round(cold["first_run_wall_s"], 1),
            "real_time_factor": {"best": round(warm["best"], 3), "median": round(warm["median"], 3)}}


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=2.0, help="simulated seconds per timed run")
    parser.add_argument("--repeats", type=int, default=5, help="timed runs per level and round")
    args = parser.parse_args()
    contenders = {"numba_default_3": 3, f"package_{KERNEL_OPT_LEVEL}": None}
    result = {"cpus": os.cpu_count(), "load_average": round(os.getloadavg()[0], 2)}
    for round_number, order in enumerate((list(contenders), list(contenders)[::-1]), start=1):
        for name in order:
            result[f"{name}_round{round_number}"] = measure(contenders[name], args.duration, args.repeats)
    result["load_average_end"] = round(os.getloadavg()[0], 2)
    print(json.dumps(result))


if __name__ == "__main__":
    main()
