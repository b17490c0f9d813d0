"""Random mobile manipulators through the sweep machinery: is the compensated loop stable?

Draws N robots (wbimp_drake/studies/random_robots.py), computes the remaining poles of
each at its own admittance with and without compensation on a process pool or a Dask
cluster, saves every counterexample (compensated and unstable) as a scenario YAML
that ``wbimp run`` replays, with its URDF beside it, and prints one JSON line.

    .venv/bin/python scripts/random_robots.py --count 10000 --workers 2 --out out/random_robots
    .venv/bin/python scripts/random_robots.py --count 10000 --dask tcp://host:8786 --out ...

The URDFs are written under --out: Dask workers must see that folder (a shared disk).
"""

import argparse
import json
import sys
import tempfile
import time
from pathlib import Path

from wbimp_drake.common.errors import ConfigError

# s: to reach the scheduler, and to wait for a worker once there.
DASK_TIMEOUT = 10.0


def parse_arguments(argv):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--count", type=int, default=10_000, help="robots to draw (10000)")
    parser.add_argument("--seed", type=int, default=0, help="of the draw (0)")
    parser.add_argument("--workers", type=int, default=2, help="local processes (2)")
    parser.add_argument("--dask", default=None, help="a dask.distributed scheduler address")
    parser.add_argument("--out", required=True, help="folder for the robots and counterexamples")
    args = parser.parse_args(argv)
    if args.count < 1:
        raise ConfigError(f"--count must be >= 1, got {args.count}")
    if args.workers < 1:
        raise ConfigError(f"--workers must be >= 1, got {args.workers}")
    return args


def save_counterexample(out, scenario_yaml, label):
    """The scenario as ``wbimp run`` reads it, its URDF kept beside it."""
    path = out / "counterexamples" / f"{label}.yaml"
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text("# A compensated random robot whose linearized loop is unstable\n"
                    f"#   wbimp run {path.name} --out out/{label}\n" + scenario_yaml)
    return path


def main(argv=None):
    from wbimp_drake.studies.robustness import random_robot_plan, random_robot_results

    args = parse_arguments(argv)
    out = Path(args.out).expanduser().resolve()
    out.mkdir(parents=True, exist_ok=True)
    robots = Path(tempfile.mkdtemp(prefix="robots_", dir=out))
    start = time.perf_counter()
    plan = random_robot_plan(robots, args.count, args.seed)
    client = None
    if args.dask:
        from wbimp_drake.studies.sweep import backends

        client = backends.connect(args.dask, DASK_TIMEOUT)
    counterexamples, unstable_without, worst = [], 0, -float("inf")
    for index, compensated, uncompensated, tolerance in random_robot_results(
            plan, workers=args.workers, client=client, address=args.dask or "", timeout=DASK_TIMEOUT):
        worst = max(worst, compensated)
        unstable_without += uncompensated > tolerance
        if compensated > tolerance:
            label = plan.labels[index]
            counterexamples.append(str(save_counterexample(out, plan.scenarios[index], label)))
    wall = time.perf_counter() - start
    print(json.dumps({
        "robots": args.count, "seed": args.seed, "workers": args.workers,
        "backend": "dask" if client else ("pool" if args.workers > 1 else "local"),
        "counterexamples": counterexamples,
        "unstable_without_compensation": int(unstable_without),
        "worst_max_real_compensated": worst,
        "wall_time_s": round(wall, 2), "seconds_per_robot": round(wall / args.count, 4),
        "robots_folder": str(robots),
    }))
    return 0


if __name__ == "__main__":
    try:
        sys.exit(main())
    except ConfigError as error:
        print(f"error: {error}", file=sys.stderr)
        sys.exit(2)
