"""Benchmark: pole maps by the fast affine path against Linearize at every point.

Prints one JSON line. Both contenders run in this process on the same grid; the
per-point path runs on a random subsample (its rate is what matters), and the
poles of both are compared there.

    python scripts/bench_polemap.py --model linear3dof --grid 200
    python scripts/bench_polemap.py --model justin --grid 100

It also times, on the same grid, the sampled-data map at simulation.control_period
(analysis/sampled.py, its own linearizations included) and the delay and bandwidth
margin maps (analysis/margins.py, bandwidth_margins.py) on a lag platform of --margin-bandwidth rad/s,
both compensation modes each (issue 13's targets: sampled <= 2x continuous; Justin's
50 x 50 delay-margin map under 60 s):

    python scripts/bench_polemap.py --model justin --grid 50

The Linearize calls of both go through the AutoDiffXd controller's compiled law
(complex-step derivatives) on the sweep's AutoDiffXd Diagram, converted once;
``--compare-autodiff`` also runs the continuous map and the per-point rate on
today's AutoDiff path (the law in numpy on AutoDiffXd object arrays, Drake's
Linearize converting the Diagram per call), in the same process, and reports both,
their ratios and the largest pole difference between them (``--no-margins`` leaves
out the sampled and margin maps):

    python scripts/bench_polemap.py --model justin --grid 50 --compare-autodiff
"""

import argparse
import dataclasses
import json
import resource
import time

import numpy as np

from wbimp_drake.analysis.admittance_sweep import AdmittanceSweep
from wbimp_drake.analysis.polemap import compute_polemap
from wbimp_drake.control.impedance_law import autodiff_law
from wbimp_drake.scenario.loading import preset


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--model", default="linear3dof")
    parser.add_argument("--grid", type=int, default=200, help="N for an N x N grid")
    parser.add_argument("--naive-samples", type=int, default=200)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--margin-bandwidth", type=float, default=20.0,
                        help="lag platform of the margin maps (rad/s)")
    parser.add_argument("--compare-autodiff", action="store_true",
                        help="also time the law in numpy on AutoDiffXd object arrays")
    parser.add_argument("--no-margins", action="store_true",
                        help="leave out the sampled and margin maps")
    args = parser.parse_args()

    scenario = preset(args.model)  # its own (m_adm, d_adm) ranges, at --grid points
    scenario.polemap.m_adm = dataclasses.replace(scenario.polemap.m_adm, n=args.grid)
    scenario.polemap.d_adm = dataclasses.replace(scenario.polemap.d_adm, n=args.grid)
    n_points = 2 * args.grid * args.grid  # both compensation modes

    start, cpu = time.perf_counter(), time.process_time()
    compute_polemap(scenario, show_progress=False)
    fast_seconds = time.perf_counter() - start
    fast_cpu = time.process_time() - cpu

    rng = np.random.default_rng(args.seed)
    m_values, d_values = scenario.polemap.m_adm.values(), scenario.polemap.d_adm.values()
    samples = [
        (m_values[rng.integers(args.grid)], d_values[rng.integers(args.grid)], bool(rng.integers(2)))
        for _ in range(args.naive_samples)
    ]
    naive_seconds, max_diff = _per_point_linearize(scenario, samples)

    costs = {}
    if not args.no_margins:
        costs = _sampled_and_margin_costs(scenario, args.margin_bandwidth)
        costs["sampled_over_continuous"] = round(costs["sampled_seconds"] / fast_seconds, 2)
        # CPU seconds of this process: less sensitive than wall time to a busy machine
        costs["sampled_cpu_seconds"] = round(costs["_sampled_cpu"], 3)
        costs["sampled_over_continuous_cpu"] = round(costs.pop("_sampled_cpu") / fast_cpu, 2)
    if args.compare_autodiff:
        costs["autodiff_comparison"] = _autodiff_comparison(
            scenario, samples, (fast_seconds, fast_cpu, naive_seconds))
    naive_rate = args.naive_samples / naive_seconds
    fast_rate = n_points / fast_seconds
    print(json.dumps({
        "model": args.model,
        "grid": args.grid,
        "n_points": n_points,
        "fast_seconds": round(fast_seconds, 4),
        "fast_cpu_seconds": round(fast_cpu, 3),
        "fast_points_per_s": round(fast_rate, 1),
        "naive_points_per_s": round(naive_rate, 1),
        "speedup": round(fast_rate / naive_rate, 1),
        "max_abs_pole_diff": max_diff,
        **costs,
        "peak_rss_mb": round(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024, 1),
    }))


def _per_point_linearize(scenario, samples: list) -> tuple[float, float]:
    """(wall seconds of Linearize and eigenvalues at every sample, the largest pole
    difference from the fast path's affine row model there)."""
    sweep = AdmittanceSweep(scenario)
    m_values, d_values = scenario.polemap.m_adm.values(), scenario.polemap.d_adm.values()
    max_diff = naive_seconds = 0.0
    for m_adm, d_adm, compensation in samples:
        tick = time.perf_counter()
        exact = sweep.pole_filter.reduce(sweep.linearize_at(m_adm, d_adm, compensation))
        exact_poles = np.sort_complex(np.linalg.eigvals(exact))
        naive_seconds += time.perf_counter() - tick
        # The fast path's matrix at this point: its row model (with the d_adm slope
        # from the grid's first m, as in the map), evaluated at d_adm.
        rows = sweep.row_models([m_values[0], m_adm], compensation, d_range=(d_values[0], d_values[-1]))
        B0, B1 = rows[-1]
        fast_poles = np.sort_complex(np.linalg.eigvals(B0 + d_adm * B1))
        max_diff = max(max_diff, float(np.abs(fast_poles - exact_poles).max()))
    return naive_seconds, max_diff


def _autodiff_comparison(scenario, samples: list, compiled_times: tuple[float, float, float]
                         ) -> dict:
    """The continuous map and the per-point Linearize on today's AutoDiff path (the
    law on AutoDiffXd object arrays, Drake's Linearize per call), then on the compiled
    law's (complex steps, the AutoDiffXd Diagram converted once per sweep) again, the
    same points, in this process: both contenders' seconds, the ratios, and the
    largest pole difference between them. The points are at the sweep's one rest
    state, as a map's are; ``linearize_new_state_cpu_ms`` times one at a new state."""
    seconds = {}
    for law in ("object_arrays", "complex_step"):
        with autodiff_law(law):
            start, cpu = time.perf_counter(), time.process_time()
            polemap = compute_polemap(scenario, show_progress=False)
            map_times = (time.perf_counter() - start, time.process_time() - cpu)
            sweep = AdmittanceSweep(scenario)
            start, cpu, poles = time.perf_counter(), time.process_time(), []
            for m_adm, d_adm, compensation in samples:
                A = sweep.pole_filter.reduce(sweep.linearize_at(m_adm, d_adm, compensation))
                poles.append(np.sort_complex(np.linalg.eigvals(A)))
            seconds[law] = (*map_times, time.perf_counter() - start, time.process_time() - cpu,
                            polemap, poles, _new_state_cpu_ms(sweep, len(samples)))
    old, new = seconds["object_arrays"], seconds["complex_step"]
    pole_diff = max(float(np.abs(a - b).max()) for a, b in zip(old[5], new[5]))
    map_diff = max(float(np.nanmax(np.abs(old[4].max_real(c) - new[4].max_real(c))))
                   for c in (False, True))
    report = {"points": len(samples), "max_abs_pole_diff": pole_diff,
              "max_abs_map_diff": map_diff}
    for law, (map_s, map_cpu, points_s, points_cpu, _, _, new_state_ms) in seconds.items():
        report[law] = {"map_seconds": round(map_s, 3), "map_cpu_seconds": round(map_cpu, 3),
                       "linearize_ms": round(1e3 * points_s / len(samples), 3),
                       "linearize_cpu_ms": round(1e3 * points_cpu / len(samples), 3),
                       "linearize_new_state_cpu_ms": round(new_state_ms, 3)}
    for key in ("map_seconds", "map_cpu_seconds", "linearize_ms", "linearize_cpu_ms",
                "linearize_new_state_cpu_ms"):
        report[f"speedup_{key}"] = round(report["object_arrays"][key]
                                         / report["complex_step"][key], 2)
    report["first_run_compiled"] = {"map_seconds": round(compiled_times[0], 3),
                                    "map_cpu_seconds": round(compiled_times[1], 3)}
    return report


def _new_state_cpu_ms(sweep: AdmittanceSweep, count: int) -> float:
    """CPU ms of one Linearize at a state no call before was at (the plant's positions
    moved by 1e-9 rad or m more each time, the equilibrium check off): what a sweep at
    one rest state reuses (the controller's plant terms) computed every time."""
    plant = sweep.loop.plant
    plant_context = plant.GetMyMutableContextFromRoot(sweep.context)
    positions, tolerance = plant.GetPositions(plant_context).copy(), sweep.tolerance
    sweep.tolerance = np.inf
    try:
        cpu = time.process_time()
        for k in range(count):
            plant.SetPositions(plant_context, positions + 1e-9 * (k + 1))
            sweep.linearize()
        return 1e3 * (time.process_time() - cpu) / count
    finally:
        plant.SetPositions(plant_context, positions)
        sweep.tolerance = tolerance


def _sampled_and_margin_costs(scenario, bandwidth):
    """Seconds of the sampled map and of the delay / bandwidth margin maps (both modes)."""
    from wbimp_drake.analysis.bandwidth_margins import BandwidthSweep
    from wbimp_drake.analysis.margins import MarginSweep
    from wbimp_drake.analysis.sampled import sampled_maps

    m_values, d_values = scenario.polemap.m_adm.values(), scenario.polemap.d_adm.values()
    start, cpu = time.perf_counter(), time.process_time()
    sampled_maps(AdmittanceSweep(scenario), scenario, m_values, d_values)
    sampled_seconds, sampled_cpu = time.perf_counter() - start, time.process_time() - cpu
    lag = dataclasses.replace(scenario, platform=dataclasses.replace(
        scenario.platform, kind="lag", lag=dataclasses.replace(scenario.platform.lag,
                                                              bandwidth=bandwidth)))
    start, cpu = time.perf_counter(), time.process_time()
    margins = MarginSweep(lag)
    for compensation in (False, True):
        margins.delay_margins(m_values, d_values, compensation)
    delay_seconds, delay_cpu = time.perf_counter() - start, time.process_time() - cpu
    start, cpu = time.perf_counter(), time.process_time()
    bandwidths = BandwidthSweep(lag)
    for compensation in (False, True):
        bandwidths.margins(m_values, d_values, compensation)
    return {
        "sampled_seconds": round(sampled_seconds, 4),
        "_sampled_cpu": sampled_cpu,
        "margin_platform": lag.platform.describe(),
        "delay_margin_seconds": round(delay_seconds, 3),
        "delay_margin_cpu_seconds": round(delay_cpu, 3),
        "bandwidth_margin_seconds": round(time.perf_counter() - start, 3),
        "bandwidth_margin_cpu_seconds": round(time.process_time() - cpu, 3),
    }


if __name__ == "__main__":
    main()
