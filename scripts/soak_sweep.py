"""Soak test of ``wbimp sweep``: concurrent, interrupted and killed sweeps into one file.

Each round starts several sweeps of one tiny 3-DOF sweep into one new file at once,
interrupting some with SIGINT or SIGKILL at random moments; then a few more sweeps
one after the other, each interrupted or killed at a random moment; then the model
file the sweep reads is edited (a mass 1 -> 3) and a sweep started, which must be
refused naming the file, and the model restored; then a resume that must finish. In
every ``--dask-every``-th round two sweeps then go into a second file on a local Dask
cluster, one losing its worker and one its scheduler (SIGKILL) at a random moment,
each of which must finish or stop in one line with what is saved, and a resume of
that file in this process must finish. Each file must then hold, bit for bit, what
an uninterrupted run writes (so no variant of the edited model got in), and nothing
else may be left beside them. Every process must end as one of: done (0),
refused because another sweep holds the file or because the model changed (2, one
line), stopped by the Dask cluster (2, one line, after one line saying it waits for
a worker), interrupted (130 or SIGINT), killed (SIGKILL), or interrupted while
Python itself starts (its own KeyboardInterrupt traceback, before any wbimp code
runs); anything else, any other traceback, or a process still running after 300 s
(a hang) is a failure.

    python scripts/soak_sweep.py --rounds 50

Prints one JSON line: rounds, failures, seconds, and the count of each outcome.
Exits 1 if any round failed (the failures are described on stderr).
"""

import argparse
import collections
import json
import os
import random
import re
import signal
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import h5py
import numpy as np

BASE = """\
extends: linear3dof
robot:
  model: robot.urdf
polemap:
  m_adm: {lo: 0.05, hi: 5.0, n: 15, log: true}
  d_adm: {lo: 0.05, hi: 5.0, n: 13, log: true}
"""
STIFFNESSES = [0.5, 0.8, 1.0, 1.5, 2.0, 3.0, 5.0, 8.0]
LOCKED = "is being written by another sweep (pid "
CHANGED = "its model file '{model}' changed since the sweep file was started"
# The one-line ends of a sweep the Dask cluster stopped, and the line said while waiting.
DASK_STOPPED = {"dask_no_worker": "--dask: no worker at the scheduler ",
                "dask_scheduler_lost": "--dask: lost the scheduler ",
                "dask_scheduler_silent": "--dask: the scheduler at ",
                "dask_unreachable": "--dask: cannot reach a scheduler "}
WAITING = re.compile(r"wbimp sweep: the scheduler at \S+ has no worker; waiting up to [\d.]+ s "
                     r"\(--dask-timeout\) for one\n")
HANG_S = 300  # a sweep still running after this long is hung
MODEL = Path(__file__).resolve().parents[1] / "models" / "linear3dof" / "linear3dof.urdf"
# "Exception ignored in: ..." with its traceback, for a KeyboardInterrupt.
IGNORED = re.compile(r"Exception ignored in: [^\n]*\n(?:Traceback[^\n]*\n(?:  [^\n]*\n)*)?"
                     r"KeyboardInterrupt: ?\n")
# Besides the outcomes: rounds whose file was lost or mixed, and processes that hung.
COUNTS = collections.Counter(lost=0, mixed=0, hangs=0)
# A traceback frame inside a function of wbimp_drake (not a module-level import).
IN_WBIMP = re.compile(r'wbimp_drake/[^"]*", line \d+, in (?!<module>)')


def write_sweep(directory):
    (directory / "base.yaml").write_text(BASE)
    (directory / "robot.urdf").write_bytes(MODEL.read_bytes())
    variants = "".join(f'  - ["impedance.stiffness=[{k}]"]\n' for k in STIFFNESSES)
    path = directory / "sweep.yaml"
    path.write_text(f"scenario: base.yaml\nvariants:\n{variants}")
    return path


def start(sweep, out, dask=None):
    backend = ["--workers", "1"] if dask is None else ["--dask", dask, "--dask-timeout", "3"]
    return subprocess.Popen(
        [sys.executable, "-m", "wbimp_drake.cli", "sweep", str(sweep), "--out", str(out),
         *backend],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
        env={**os.environ, "PYTHONFAULTHANDLER": "1"},
    )


def outcome(process, interrupted, model=None):
    """The process's outcome name, or a failure description."""
    try:
        out, err = process.communicate(timeout=HANG_S)
    except subprocess.TimeoutExpired:
        process.send_signal(signal.SIGABRT)  # PYTHONFAULTHANDLER: its threads' stacks
        _, err = process.communicate()
        return f"hang (still running after {HANG_S} s): {err.strip()[-3000:]}"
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
    if status == 2 and err.count("\n") == 1 and model and CHANGED.format(model=model) in err:
        return "refused_model_changed"
    last = WAITING.sub("", err)
    for name, words in DASK_STOPPED.items():
        saved = name == "dask_unreachable" or " variants are saved in " in last
        if status == 2 and last.count("\n") == 1 and words in last and saved:
            return name
    if interrupted and status in (130, -signal.SIGINT):
        return "interrupted"
    if interrupted and status == -signal.SIGKILL:
        return "killed"
    return f"unexpected exit {status}: {err.strip()[-300:]!r}"


class DaskCluster:
    """A scheduler and one worker (no nanny: a killed worker stays dead), as processes."""

    def __init__(self):
        with socket.socket() as probe:
            probe.bind(("127.0.0.1", 0))
            self.port = probe.getsockname()[1]
        self.address = f"tcp://127.0.0.1:{self.port}"
        self.scheduler = self.worker = None

    def start(self):
        """Starts whichever of the two is not running; returns once the scheduler lists
        a worker, and not one it listed before a restart (a killed worker's entry may
        outlive it for a while)."""
        quiet = {"stdout": subprocess.DEVNULL, "stderr": subprocess.DEVNULL}
        before = set()
        if self.scheduler is None or self.scheduler.poll() is not None:
            self.stop()
            self.scheduler = subprocess.Popen(
                [sys.executable, "-m", "distributed.cli.dask_scheduler", "--host", "127.0.0.1",
                 "--port", str(self.port), "--no-dashboard"], **quiet)
        elif self.worker is not None and self.worker.poll() is not None:
            before = self._workers()
        if self.worker is None or self.worker.poll() is not None:
            self.worker = subprocess.Popen(
                [sys.executable, "-m", "distributed.cli.dask_worker", self.address,
                 "--nthreads", "1", "--no-nanny", "--no-dashboard"], **quiet)
        deadline = time.monotonic() + 120
        while not self._workers() - before or self._workers() & before:
            if time.monotonic() > deadline:
                sys.exit("soak_sweep: the Dask worker did not join its scheduler in 120 s")
            time.sleep(0.2)

    def _workers(self):
        """The addresses of the workers the scheduler lists (empty if it does not answer)."""
        from distributed import Client

        try:
            with Client(self.address, timeout=30) as client:
                return set(client.scheduler_info(n_workers=-1)["workers"])
        except (OSError, TimeoutError):
            return set()

    def kill(self, which):
        getattr(self, which).kill()
        getattr(self, which).wait()

    def stop(self):
        for process in (self.worker, self.scheduler):
            if process is not None and process.poll() is None:
                process.kill()
                process.wait()
        self.scheduler = self.worker = None


def dask_sweeps(sweep, out, cluster, window, rng):
    """Two sweeps into ``out`` on the cluster: the first loses its worker, the second its
    scheduler, at a random moment from half to one and a half ``window`` after its start
    (it starts up and plans for about the window, then computes). The cluster is whole
    again afterwards."""
    outcomes = []
    for which in ("worker", "scheduler"):
        cluster.start()
        process = start(sweep, out, dask=cluster.address)
        try:
            process.wait(timeout=rng.uniform(0.5 * window, 1.5 * window))
        except subprocess.TimeoutExpired:
            cluster.kill(which)
        outcomes.append(outcome(process, False))
    cluster.start()
    return outcomes


def edited_model_sweep(sweep, out):
    """A sweep started while its model file holds another mass, which must be refused;
    the model is restored afterwards (the same bytes, so the file resumes)."""
    model = sweep.parent / "robot.urdf"
    original = model.read_text()
    edited = original.replace('<mass value="1.0"/>', '<mass value="3.0"/>', 1)
    assert edited != original
    model.write_text(edited)
    try:
        process = start(sweep, out)
        result = outcome(process, False, model=model)
    finally:
        model.write_text(original)
    return [result] if result == "refused_model_changed" else [
        f"the sweep of the edited model was not refused: {result}"]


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


def one_round(sweep, directory, reference, window, args, rng, cluster=None):
    """The failures of one round (empty if it passed) and its outcomes; ``cluster``
    (a DaskCluster) for a round with Dask sweeps."""
    out = directory / "sweep.h5"
    choices = [None, signal.SIGINT, signal.SIGKILL]
    outcomes = run_all(sweep, out, [rng.choice(choices) for _ in range(args.concurrent)],
                       window, rng)
    for _ in range(args.interrupts):
        outcomes += run_all(sweep, out, [rng.choice(choices[1:])], window, rng)
    if out.exists():  # a sweep that creates the file would rightly use the edited model
        outcomes += edited_model_sweep(sweep, out)
    outcomes += run_all(sweep, out, [None], window, rng)
    files, finals = [out], [outcomes[-1]]
    if cluster is not None:
        # A file of its own: the one above is complete, and a Dask sweep would have nothing to do.
        files.append(directory / "dask.h5")
        outcomes += dask_sweeps(sweep, files[-1], cluster, window, rng)
        outcomes += run_all(sweep, files[-1], [None], window, rng)  # resumed here
        finals.append(outcomes[-1])
    failures = [o for o in outcomes if " " in o]
    COUNTS["hangs"] += sum(o.startswith("hang") for o in outcomes)
    for path, final in zip(files, finals):
        if final != "done":
            COUNTS["lost"] += 1
            failures.append(f"the final resume of {path.name} did not finish: {final}")
    for path in files:
        if path.exists() and not same(contents(path), reference):
            COUNTS["mixed"] += 1
            failures.append(f"{path.name} differs from the uninterrupted run")
    left = sorted(p.name for p in directory.iterdir())
    if left != sorted(p.name for p in files) and set(finals) == {"done"}:
        failures.append(f"left beside the file: {left}")
    return failures, [o for o in outcomes if " " not in o]


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=50)
    parser.add_argument("--concurrent", type=int, default=3, help="sweeps started at once")
    parser.add_argument("--interrupts", type=int, default=2,
                        help="sweeps then interrupted or killed one after the other")
    parser.add_argument("--dask-every", type=int, default=5, metavar="N",
                        help="every N-th round also sweeps on a local Dask cluster whose "
                        "worker and scheduler are killed (0: never)")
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
        cluster = DaskCluster() if args.dask_every > 0 else None
        try:
            for round_index in range(args.rounds):
                directory = tmp / f"round_{round_index}"
                directory.mkdir()
                with_dask = cluster if cluster and round_index % args.dask_every == 0 else None
                problems, outcomes = one_round(sweep, directory, reference, window, args, rng,
                                               with_dask)
                counts.update(outcomes)
                for problem in problems:
                    print(f"soak_sweep: round {round_index}: {problem}", file=sys.stderr,
                          flush=True)
                failures += bool(problems)
                # A round's line as it ends, so a soak stopped early still says how far it got.
                print(f"soak_sweep: round {round_index} {'FAILED' if problems else 'passed'} "
                      f"({failures} failed so far, {time.perf_counter() - began:.0f} s)",
                      file=sys.stderr, flush=True)
        finally:
            if cluster is not None:
                cluster.stop()
    print(json.dumps({"rounds": args.rounds, "failures": failures,
                      "seconds": round(time.perf_counter() - began, 1), "seed": seed,
                      "window_s": round(window, 2), "outcomes": dict(sorted(counts.items())),
                      **COUNTS}))
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
