"""Benchmark: real-time factor (simulated s per wall s) of today's loop and the fast path.

Prints one JSON line. E1 on Rollin' Justin as shipped (with the whole null-space
stack: diagrams/justin_stack.yaml's self-collision avoidance and strict hierarchy)
with the ideal and with the type (1,2) platform, and on both without the stack
(``*_no_stack``, diagrams/justin_e1_no_stack.yaml), controller sampled
at 1 kHz, RK2 at fixed 1 ms steps, each on today's
scalar-convertible loop (``simulate(..., fast=False)``) and on the fast path
(the loop sections' float-only variants), interleaved in this process; each figure is the best of
--repeats runs, since a shared machine's speed drifts between runs. Also:

- ``*_cpu_real_time_factor``: simulated s per CPU s of the run, which a loaded
  machine disturbs less than the wall-clock factor;
- ``*_speedup``: the fast path's factor over today's loop, in the same run;
- ``*_max_deviation_rad``: the largest |q_fast - q_today| over the whole run;
- ``e1_ideal_max_position_error_rad``: the fast RK2 run against an RK3 run at
  accuracy 1e-8 (the integrator's own error);
- ``cold_start_s``: a fresh process with an empty numba cache (NUMBA_CACHE_DIR in a
  temporary directory), in the default mode: importing wbimp_drake.loop.simulation,
  then its first simulation (0.05 s of E1 on each platform), in wall and CPU seconds
  (``cpu_s``, less noisy on a loaded machine), and the loop each run took
  (``paths``: the Drake loop while numba compiles in the background,
  common/jit_cache.py);
- ``warm_up_s``: that background warm-up, from the start of the cold process until
  its stamp appeared (``until_stamp_s``), and its own wall and CPU seconds;
- ``warm_start_s``: the same fresh process once the cache is filled (the fast path);
- ``cold_start_foreground_s``: a fresh process with an empty cache that compiles in
  the foreground (``WBIMP_NUMBA_BACKGROUND=0``): the compiler's cost;
- with ``--full-length``, ``full_length_max_deviation_rad``: max |q_fast - q_today|
  of E1-E3 at their scenario files' own durations on both platforms (the tests run
  them cut short), and the same with the singularity avoidance off
  (``..._without_avoidance``), which tells the avoidance's share.

The in-process figures are in the foreground mode (the fast path, compiled first).

    python scripts/bench_sim.py [--duration 3] [--repeats 3] [--no-cold-start] [--full-length]
"""

import argparse
import json
import os
import platform
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from wbimp_drake.common.jit_cache import BACKGROUND_VARIABLE
from wbimp_drake.loop.simulation import simulate
from wbimp_drake.scenario.loading import load_scenario, shipped_scenario
from wbimp_drake.scenario.overrides import apply_overrides

# E1 as shipped runs with the whole null-space stack; its _no_stack file without.
CASES = {"e1_ideal": ("justin_e1.yaml", "ideal"), "e1_type12": ("justin_e1.yaml", "type12"),
         "e1_ideal_no_stack": ("justin_e1_no_stack.yaml", "ideal"),
         "e1_type12_no_stack": ("justin_e1_no_stack.yaml", "type12")}

# The reference of the accuracy figure: error-controlled RK3, tightly.
REFERENCE_ACCURACY = 1e-8

# What a fresh process does for the cold start: import, then simulate briefly.
START_SCRIPT = """
import json, sys, time
start, cpu_start = time.perf_counter(), time.process_time()
from wbimp_drake.loop.simulation import simulate
from wbimp_drake.scenario.loading import load_scenario, shipped_scenario
imported = time.perf_counter()
first, paths = {}, {}
for kind in ("ideal", "type12"):
    scenario = load_scenario(shipped_scenario("justin_e1.yaml"))
    scenario.platform.kind = kind
    scenario.simulation.duration = 0.05
    begin = time.perf_counter()
    paths[kind] = simulate(scenario).path
    first[kind] = time.perf_counter() - begin
from wbimp_drake.common.jit_cache import stamp_path
print(json.dumps({"import_s": imported - start, "first_simulation_s": first, "paths": paths,
                  "cpu_s": time.process_time() - cpu_start, "stamp": str(stamp_path())}))
"""

# How long the background warm-up may take on a loaded machine.
WARM_UP_TIMEOUT = 900.0  # s


def scenario_for(scenario_file, platform_kind, duration, overrides=(), integrator="runge_kutta2",
                 accuracy=None):
    scenario = apply_overrides(load_scenario(shipped_scenario(scenario_file)), list(overrides))
    scenario.platform.kind = platform_kind
    scenario.simulation.duration = duration
    scenario.simulation.simulator.integration_scheme = integrator
    if accuracy is not None:
        scenario.simulation.simulator.accuracy = accuracy
    return scenario


def real_time_factor(log):
    return log.time[-1] / log.wall_time


def bench_case(name, duration, repeats, result):
    """Best real-time factors of both paths, their ratio and deviation, into result."""
    scenario_file, kind, *overrides = CASES[name]
    scenario = scenario_for(scenario_file, kind, duration, *overrides)
    # Compile the fast path's kernels first (an empty numba cache costs tens of seconds,
    # which the start figures report apart), so the timed runs measure the simulation.
    simulate(scenario_for(scenario_file, kind, 0.01, *overrides), fast=True)
    best = {"today": 0.0, "fast": 0.0}
    best_cpu = dict(best)
    logs = {}
    for _ in range(max(1, repeats)):
        for path, fast in (("today", False), ("fast", True)):
            logs[path] = simulate(scenario, fast=fast)
            best[path] = max(best[path], real_time_factor(logs[path]))
            best_cpu[path] = max(best_cpu[path], logs[path].time[-1] / logs[path].cpu_time)
    for path, factor in best.items():
        result[f"{name}_{path}_real_time_factor"] = round(factor, 3)
        result[f"{name}_{path}_cpu_real_time_factor"] = round(best_cpu[path], 3)
    result[f"{name}_speedup"] = float(f"{best['fast'] / best['today']:.3g}")
    deviation = np.abs(logs["fast"].q - logs["today"].q).max()
    result[f"{name}_max_deviation_rad"] = float(f"{deviation:.2g}")
    return logs["fast"]


def fresh_start(cache, background):
    """START_SCRIPT's figures in a fresh process on the numba cache ``cache``, and the
    path of its warm-up's stamp."""
    environment = dict(os.environ, NUMBA_CACHE_DIR=cache, **{BACKGROUND_VARIABLE: background})
    done = subprocess.run([sys.executable, "-c", START_SCRIPT], env=environment,
                          capture_output=True, text=True, check=True)
    times = json.loads(done.stdout.strip().splitlines()[-1])
    total = times["import_s"] + sum(times["first_simulation_s"].values())
    return {"total_s": round(total, 2), "cpu_s": round(times["cpu_s"], 2),
            "import_s": round(times["import_s"], 2),
            **{f"first_{k}_s": round(v, 2) for k, v in times["first_simulation_s"].items()},
            "paths": times["paths"]}, Path(times["stamp"])


def wait_for_stamp(path, since):
    """The warm-up's stamp once it appears, and the seconds from ``since`` until then."""
    while not path.is_file():
        if time.perf_counter() - since > WARM_UP_TIMEOUT:
            raise RuntimeError(f"no warm-up stamp after {WARM_UP_TIMEOUT} s: see {path.with_suffix('.log')}")
        time.sleep(0.2)
    return json.loads(path.read_text()), time.perf_counter() - since


def start_times():
    """The fresh-process figures: an empty cache (tiered), the warm-up until its stamp,
    the filled cache, and an empty cache compiled in the foreground."""
    figures = {}
    with tempfile.TemporaryDirectory() as cache:
        since = time.perf_counter()
        figures["cold_start_s"], stamp_path = fresh_start(cache, "1")
        stamp, until_stamp = wait_for_stamp(stamp_path, since)
        figures["warm_up_s"] = {"until_stamp_s": round(until_stamp, 2), "ok": stamp["ok"],
                                "wall_s": stamp.get("seconds"), "cpu_s": stamp.get("cpu_s")}
        figures["warm_start_s"], _ = fresh_start(cache, "1")
    with tempfile.TemporaryDirectory() as cache:
        figures["cold_start_foreground_s"], _ = fresh_start(cache, "0")
    return figures


def full_length_deviations(avoidance=True):
    """{experiment/platform: max |q_fast - q_today|} at the scenario files' durations."""
    deviations = {}
    for name in ("justin_e1.yaml", "justin_e2.yaml", "justin_e3.yaml"):
        for kind in ("ideal", "type12"):
            scenario = load_scenario(shipped_scenario(name))
            scenario.platform.kind = kind
            if not avoidance:
                scenario.impedance.nullspace.manipulability_gain = 0.0
            today, fast = simulate(scenario, fast=False), simulate(scenario)
            key = f"{name.removeprefix('justin_').removesuffix('.yaml')}_{kind}"
            deviations[key] = float(f"{np.abs(fast.q - today.q).max():.2g}")
    return deviations


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=3.0, help="simulated seconds per case")
    parser.add_argument("--repeats", type=int, default=3, help="runs per figure (best counts)")
    parser.add_argument("--no-cold-start", action="store_true", help="skip the fresh-process figures")
    parser.add_argument("--full-length", action="store_true",
                        help="also E1-E3 at full length on both paths (a few minutes)")
    args = parser.parse_args()
    result = {"duration": args.duration, "repeats": args.repeats,
              "machine": platform.processor() or platform.machine(), "cpus": os.cpu_count(),
              "load_average": round(os.getloadavg()[0], 2)}
    os.environ[BACKGROUND_VARIABLE] = "0"  # this process times the fast path, compiled first
    if not args.no_cold_start:
        result.update(start_times())
    fast = {name: bench_case(name, args.duration, args.repeats, result) for name in CASES}
    reference = simulate(scenario_for(*CASES["e1_ideal"], args.duration, (), "runge_kutta3", REFERENCE_ACCURACY),
                         fast=False)
    deviation = np.abs(fast["e1_ideal"].q - reference.q).max()
    result["e1_ideal_max_position_error_rad"] = float(f"{deviation:.2g}")
    if args.full_length:
        result["full_length_max_deviation_rad"] = full_length_deviations()
        result["full_length_max_deviation_rad_without_avoidance"] = full_length_deviations(False)
    result["load_average_end"] = round(os.getloadavg()[0], 2)
    result["peak_rss_mb"] = round(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024, 1)
    print(json.dumps(result))


if __name__ == "__main__":
    main()
