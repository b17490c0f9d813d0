"""Benchmark: the CPU cost of the figures of one whole-body run, of a comparison figure
and of pole maps.

Prints one JSON line: the CPU seconds (best of --repeats, ``time.process_time``) of
each figure ``wbimp run`` writes (tcp, energy, base, joint, snapshots, as
studies/whole_body_run.py calls them) and of the reproduction's comparison figure
(with and without compensation overlaid), and their total. The logs are E1 on
Rollin' Justin, --duration simulated seconds on the fast path, one run with and one
without compensation; the five run figures draw the one with. ``wbimp reproduce``
draws the five figures 21 times and the comparison 9 times, so ``total_cpu_s`` is
about what one run costs in figures there. ``first_total_cpu_s`` is the same for the
first draw of each figure in the process, as in a ``wbimp run`` of one scenario.

Apart from the total, two pole maps as the reproduction draws them: Justin's with the
Table 3 and E3 admittances marked and Fig. 4's 3-DOF map at K = 1 N/m, log axes both,
on the shipped scenarios' grids or --grid points per axis. ``wbimp reproduce`` draws
about 13 pole maps, Fig. 4's, Justin's and the lag maps in one task's process, the
others one to a process; ``polemap_first_cpu_s`` is the first map's (Justin's) in
this process. --out keeps the PNGs of the last repeat, to look at.

    python scripts/bench_figures.py [--duration 3] [--repeats 3] [--grid N] [--out DIR]
"""

import argparse
import json
import os
import platform
import tempfile
import time
from pathlib import Path

from wbimp_drake.analysis.energy import analyze_run
from wbimp_drake.analysis.polemap import compute_polemap
from wbimp_drake.loop.simulation import simulate
from wbimp_drake.output import plots
from wbimp_drake.robot.model import RobotPlants
from wbimp_drake.scenario.loading import load_scenario, shipped_scenario
from wbimp_drake.scenario.overrides import apply_overrides


def e1_runs(duration):
    """{compensation: (log, analysis)} of E1 with and without compensation, and the plant."""
    runs = {}
    for compensation in (True, False):
        scenario = apply_overrides(load_scenario(shipped_scenario("justin_e1.yaml")), [
            f"simulation.duration={duration}",
            f"impedance.compensation={str(compensation).lower()}"])
        robot_plants = RobotPlants(scenario.robot)
        log = simulate(scenario, fast=True)
        runs[compensation] = (log, analyze_run(scenario, log, robot_plants))
    return scenario, runs, robot_plants


def figure_calls(scenario, runs, robot_plants):
    """{figure name: function(path)}, each drawing one figure as the studies do."""
    log, run = runs[True]
    names = list(log.joint_names)
    joint_name = scenario.simulation.plot_joint or names[0]
    joint = names.index(joint_name)
    title = f"{scenario.description} (with compensation)"
    logs = {
        f"{'with' if compensation else 'without'} compensation":
            {**each.arrays(), **{f"analysis_{k}": v for k, v in analysis.arrays().items()}}
        for compensation, (each, analysis) in runs.items()
    }
    return {
        "tcp": lambda path: plots.plot_tcp_response(log, run, path, title=title),
        "energy": lambda path: plots.plot_energy(log, run, path, title=title),
        "base": lambda path: plots.plot_base(log, path, title=title),
        "joint": lambda path: plots.plot_joint(
            log, joint, path, title=f"{title}: {joint_name}",
            compensation_torque=log.tau_comp[:, joint]),
        "snapshots": lambda path: plots.plot_snapshots(
            robot_plants.float_plant, log, run, path, title=title),
        "comparison": lambda path: plots.plot_comparison(
            logs, path, title=f"{scenario.description} (ideal platform)", joint_name=joint_name),
    }


def polemap_calls(grid=None):
    """{figure name: function(path)}: Justin's and Fig. 4's pole maps (``grid`` points
    per axis, or the scenarios' own), drawn as the reproduction draws them."""
    admittances = {label: load_scenario(shipped_scenario(name)).admittance
                   for label, name in [("Table 3", "justin.yaml"), ("E3", "justin_e3.yaml")]}
    markers = {label: (config.mass[0], config.damping[0]) for label, config in admittances.items()}
    maps = {}
    for name, filename in [("justin", "justin.yaml"), ("fig4", "fig4_linear3dof.yaml")]:
        scenario = load_scenario(shipped_scenario(filename))
        if grid:
            scenario.polemap.m_adm.n = scenario.polemap.d_adm.n = grid
        maps[name] = compute_polemap(scenario, show_progress=False)
    return {
        "polemap_justin": lambda path: plots.plot_polemap(
            maps["justin"], path, title="Rollin' Justin (reference): M_adm, D_adm scaled at Table "
            "3's ratios", markers=markers),
        "polemap_fig4": lambda path: plots.plot_polemap(
            maps["fig4"], path, title="Fig. 4: 3-DOF linear robot, K = 1 N/m"),
    }


def cpu_seconds(draw, path, repeats):
    """(the first draw's CPU seconds, the best draw's)."""
    times = []
    for _ in range(max(1, repeats)):
        start = time.process_time()
        draw(path)
        times.append(time.process_time() - start)
    return times[0], min(times)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=3.0, help="simulated seconds of E1")
    parser.add_argument("--repeats", type=int, default=3, help="draws per figure (best counts)")
    parser.add_argument("--grid", type=int, help="pole map points per axis (default: the "
                        "scenarios' own)")
    parser.add_argument("--out", type=Path, help="keep the PNGs here")
    args = parser.parse_args()
    result = {"duration": args.duration, "repeats": args.repeats,
              "machine": platform.processor() or platform.machine(), "cpus": os.cpu_count(),
              "load_average": round(os.getloadavg()[0], 2)}
    calls = figure_calls(*e1_runs(args.duration))
    maps = polemap_calls(args.grid)
    with tempfile.TemporaryDirectory() as scratch:
        out = args.out or Path(scratch)
        out.mkdir(parents=True, exist_ok=True)
        seconds = {name: cpu_seconds(draw, out / f"{name}.png", args.repeats)
                   for name, draw in calls.items()}
        map_seconds = {name: cpu_seconds(draw, out / f"{name}.png", args.repeats)
                       for name, draw in maps.items()}
    for name, (_, best) in seconds.items():
        result[f"{name}_cpu_s"] = round(best, 3)
    result["total_cpu_s"] = round(sum(best for _, best in seconds.values()), 3)
    result["first_total_cpu_s"] = round(sum(first for first, _ in seconds.values()), 3)
    for name, (_, best) in map_seconds.items():
        result[f"{name}_cpu_s"] = round(best, 3)
    result["polemap_first_cpu_s"] = round(map_seconds["polemap_justin"][0], 3)
    result["load_average_end"] = round(os.getloadavg()[0], 2)
    print(json.dumps(result))


if __name__ == "__main__":
    main()
