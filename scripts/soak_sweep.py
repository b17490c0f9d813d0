"""Soak test of ``wbimp sweep``: concurrent, interrupted and killed sweeps into one file.

Each round starts several sweeps of one tiny 3-DOF sweep into one new file at once,
interrupting some with SIGINT or SIGKILL at random moments; then a few more sweeps
one after the other, each interrupted or killed at a random moment; then a resume
that must finish. The file must then hold, bit for bit, what an uninterrupted run
writes, and nothing else may be left beside it. Every process must end as one of:
done (0), refused because another sweep holds the file (2, one line), interrupted
(130 or SIGINT), killed (SIGKILL), or interrupted while Python itself starts (its
own KeyboardInterrupt traceback, before any wbimp code runs); anything else, or any
other traceback, is a failure.

    python scripts/soak_sweep.py --rounds 50

Prints one JSON line: rounds, failures, seconds, and the count of each outcome.
Exits 1 if any round failed (the failures are described on stderr).
"""

import argparse
import collections
import json
import random
import re
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import h5py
import numpy as np

BASE = """\
preset: linear3dof
polemap:
  m_adm: {lo: 0.05, hi: 5.0, n: 15, log: true}
  d_adm: {lo: 0.05, hi: 5.0, n: 13, log: true}
"""
STIFFNESSES = [0.5, 0.8, 1.0, 1.5, 2.0, 3.0, 5.0, 8.0]
LOCKED = "is being written by another sweep (pid "
# "Exception ignored in: ..." with its traceback, for a KeyboardInterrupt.
IGNORED = re.compile(r"Exception ignored in: [^\n]*\n(?:Traceback[^\n]*\n(?:  [^\n]*\n)*)?"
                     r"KeyboardInterrupt: ?\n")
COUNTS = collections.Counter()
# A traceback frame inside a function of wbimp_drake (not a module-level import).
IN_WBIMP = re.compile(r'wbimp_drake/[^"]*", line \d+, in (?!<module>)')


def write_sweep(directory):
    (directory / "base.yaml").write_text(BASE)
    variants = "".join(f'  - ["impedance.stiffness=[{k}]"]\n' for k in STIFFNESSES)
    path = directory / "sweep.yaml"
    path.write_text(f"scenario: base.yaml\nvariants:\n{variants}")
    return path


def start(sweep, out):
    return subprocess.Popen(
        [sys.executable, "-m", "wbimp_drake.cli", "sweep", str(sweep), "--out", str(out),
         "--workers", "1"],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )


def outcome(process, interrupted):
    """The process's outcome name, or a failure description."""
    out, err = process.communicate(timeout=300)
    status = process.returncode
    if interrupted:
        # Python's report of a Ctrl+C it could not raise (inside a callback); the
        # process then carries on, and what it does next is judged on its own.
        err, ignored = IGNORED.subn("", err)
        COUNTS["python_ignored_interrupts"] += ignored
    if "Traceback" in err:
        # Ctrl+C while Python starts, before wbimp's code runs: Python's own traceback.
        if interrupted and err.rstrip().endswith("KeyboardInterrupt") and not IN_WBIMP.search(err):
            return "interrupted_at_startup"
        return f"traceback (exit {status}): {err.strip()}"
    if status == 0 and out.startswith("wrote "):
        return "done"
    if status == 2 and err.count("\n") == 1 and LOCKED in err:
        return "refused_locked"
    if interrupted and status in (130, -signal.SIGINT):
        return "interrupted"
    if interrupted and status == -signal.SIGKILL:
        return "killed"
    return f"unexpected exit {status}: {err.strip()[-300:]!r}"


def run_all(sweep, out, signals, window, rng):
    """Starts one sweep per entry of ``signals`` at once; sends each its signal (or
    none) at a random moment within ``window`` seconds; returns their outcomes."""
    processes = [start(sweep, out) for _ in signals]
    moments = sorted((rng.uniform(0, window), i) for i, sig in enumerate(signals) if sig)
    began = time.perf_counter()
    for moment, i in moments:
        try:  # no need to wait for the moment if the process has ended already
            processes[i].wait(timeout=max(0.0, moment - (time.perf_counter() - began)))
        except subprocess.TimeoutExpired:
            processes[i].send_signal(signals[i])
    return [outcome(p, bool(sig)) for p, sig in zip(processes, signals)]


def contents(path):
    with h5py.File(path, "r") as h5:
        data = {name: h5[name][()] for name in h5}
        data.update({f"attr:{k}": v for k, v in h5.attrs.items()})
    return data


def same(a, b):
    if a.keys() != b.keys():
        return False
    for key in a:
        x, y = np.asarray(a[key]), np.asarray(b[key])
        if x.dtype.kind == "f":
            if x.shape != y.shape or x.tobytes() != y.tobytes():
                return False
        elif not np.array_equal(x, y):
            return False
    return True


def one_round(sweep, directory, reference, window, args, rng):
    """The failures of one round (empty if it passed) and its outcomes."""
    out = directory / "sweep.h5"
    choices = [None, signal.SIGINT, signal.SIGKILL]
    outcomes = run_all(sweep, out, [rng.choice(choices) for _ in range(args.concurrent)],
                       window, rng)
    for _ in range(args.interrupts):
        outcomes += run_all(sweep, out, [rng.choice(choices[1:])], window, rng)
    outcomes += run_all(sweep, out, [None], window, rng)
    failures = [o for o in outcomes if " " in o]
    if outcomes[-1] != "done":
        failures.append(f"the final resume did not finish: {outcomes[-1]}")
    elif not same(contents(out), reference):
        failures.append("the file differs from the uninterrupted run")
    left = sorted(p.name for p in directory.iterdir())
    if left != ["sweep.h5"] and outcomes[-1] == "done":
        failures.append(f"left beside the file: {left}")
    return failures, [o for o in outcomes if " " not in o]


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=50)
    parser.add_argument("--concurrent", type=int, default=3, help="sweeps started at once")
    parser.add_argument("--interrupts", type=int, default=2,
                        help="sweeps then interrupted or killed one after the other")
    parser.add_argument("--seed", type=int, default=None)
    args = parser.parse_args(argv)
    seed = args.seed if args.seed is not None else random.randrange(2**32)
    rng = random.Random(seed)
    began = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="soak_sweep_") as tmp:
        tmp = Path(tmp)
        sweep = write_sweep(tmp)
        (tmp / "reference").mkdir()
        t0 = time.perf_counter()
        first = run_all(sweep, tmp / "reference" / "sweep.h5", [None], 0.0, rng)
        window = time.perf_counter() - t0  # kills land anywhere from start-up to the end
        if first != ["done"]:
            sys.exit(f"soak_sweep: the uninterrupted run failed: {first}")
        reference = contents(tmp / "reference" / "sweep.h5")
        failures, counts = 0, collections.Counter()
        for round_index in range(args.rounds):
            directory = tmp / f"round_{round_index}"
            directory.mkdir()
            problems, outcomes = one_round(sweep, directory, reference, window, args, rng)
            counts.update(outcomes)
            for problem in problems:
                print(f"soak_sweep: round {round_index}: {problem}", file=sys.stderr)
            failures += bool(problems)
    print(json.dumps({"rounds": args.rounds, "failures": failures,
                      "seconds": round(time.perf_counter() - began, 1), "seed": seed,
                      "window_s": round(window, 2), "outcomes": dict(sorted(counts.items())),
                      **COUNTS}))
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
