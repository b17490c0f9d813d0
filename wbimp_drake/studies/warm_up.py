"""The fast path's warm-up: tiny simulations that fill numba's cache, then its stamp.

``wbimp warm-up`` (``python -m wbimp_drake warm-up``) is the process
common/jit_cache.py starts in the background (nice'd, in a session of its own,
holding the cache's lock) when a simulation asks for the fast path before numba's
cache holds its kernels. It runs a few control periods of E1 (its null-space tasks
and singularity avoidance) on every platform kind, on the lag platform once more
behind a Pade delay with the singularity avoidance acting (its gradient's kernel),
and once on the Drake loop, whose controller calls the same law
kernels, then one Linearize of Justin's loop (the AutoDiffXd controller's kernels,
compiled for complex steps); it compiles each kernel on first use, as in the foreground mode, so numba
writes them to its cache. Then it writes the stamp: the cache key of each kernel
source as it was when first seen (a source edited while it compiles leaves the
stamp stale), and how long it took; if a run failed, a stamp that says so (no
process starts another for the same key), and the traceback in the log next to it.

``wbimp reproduce`` does not wait in the background: :func:`warm_up_unless_ready` is
its first task on a cold cache, in the foreground, while the tasks that simulate
wait for it and the others run beside it.
"""

import contextlib
import fcntl
import json
import logging
import os
import resource
import time
import typing
from pathlib import Path

from wbimp_drake.analysis.polemap import AdmittanceSweep
from wbimp_drake.common import jit_cache
from wbimp_drake.loop.simulation import simulate
from wbimp_drake.output.files import write_atomically
from wbimp_drake.platforms.registry import PLATFORM_KINDS
from wbimp_drake.scenario.loading import load_scenario, shipped_scenario
from wbimp_drake.scenario.schema import Scenario

# Long enough for every kernel to run: the controller at its first sample.
WARM_UP_DURATION = 0.01  # s
NICENESS = 10
ACTING_THRESHOLD = 0.2

logger = logging.getLogger(__name__)


def _e1_on(kind: str) -> Scenario:
    scenario = load_scenario(shipped_scenario("justin_e1.yaml"))
    scenario.platform.kind = kind
    scenario.simulation.duration = WARM_UP_DURATION
    return scenario


def warm_up_runs() -> list[tuple[str, Scenario, bool]]:
    """(name, scenario, fast) of the warm-up's simulations."""
    runs = [(kind, _e1_on(kind), True) for kind in PLATFORM_KINDS]
    delayed = _e1_on("lag")
    delayed.platform.lag.delay = 0.1  # the Pade delay's kernel branch
    # Above E1's manipulability (0.11): the avoidance acts, and its gradient's kernel runs.
    delayed.impedance.nullspace.manipulability_threshold = ACTING_THRESHOLD
    return runs + [("lag with a Pade delay, the singularity avoidance acting", delayed, True),
                   ("ideal on the Drake loop", _e1_on("ideal"), False)]


def write_stamp(key: dict, **facts: typing.Any) -> None:
    """Stamps numba's cache for ``key``, with ``facts`` (written whole, never half)."""
    path = jit_cache.stamp_path()
    write_atomically(path, lambda tmp: Path(tmp).write_text(json.dumps({"key": key, **facts})))


def first_seen(key: dict, later: dict) -> dict:
    """``later`` with each source ``key`` lists as ``key`` saw it."""
    seen = {entry[0]: entry for entry in key["sources"]}
    return {**later, "sources": [seen.get(entry[0], entry) for entry in later["sources"]]}


def _cpu_seconds():
    usage = resource.getrusage(resource.RUSAGE_SELF)
    return usage.ru_utime + usage.ru_stime


def warm_up() -> dict:
    """Runs the warm-up's simulations and stamps the cache; returns the stamp's facts."""
    os.environ[jit_cache.BACKGROUND_VARIABLE] = "0"  # compile here, never start another
    key = jit_cache.cache_key()
    start = time.perf_counter()
    try:
        for name, scenario, fast in warm_up_runs():
            log = simulate(scenario, fast=fast)
            print(f"{name}: {log.path}, {time.perf_counter() - start:.1f} s", flush=True)
            key = first_seen(key, jit_cache.cache_key())  # with the kernels it imported
        AdmittanceSweep(load_scenario(shipped_scenario("justin.yaml")))  # its Linearize
        print(f"Linearize: {time.perf_counter() - start:.1f} s", flush=True)
    except Exception:  # its traceback goes to the log
        write_stamp(key, ok=False, seconds=time.perf_counter() - start)
        raise
    facts = {"ok": True, "seconds": round(time.perf_counter() - start, 2),
             "cpu_s": round(_cpu_seconds(), 2), "niceness": os.nice(0), "pid": os.getpid()}
    write_stamp(key, **facts)
    return facts


def warm_up_unless_ready() -> dict:
    """The warm-up in this process, not nice'd, unless numba's cache is stamped for
    this process's kernels; a warm-up under way elsewhere (its lock) is waited for,
    not run beside. Returns the stamp's facts, ``compiled`` True if it compiled here;
    ``ok`` False if a run failed (simulations then take the Drake loop; its traceback
    is logged). Its runs are listed in the log beside the stamp, as the background
    warm-up's are. The mode of this process (jit_cache.BACKGROUND_VARIABLE) is kept."""
    lock_path = jit_cache.stamp_path("lock")
    lock_path.parent.mkdir(parents=True, exist_ok=True)
    mode = os.environ.get(jit_cache.BACKGROUND_VARIABLE)
    with open(lock_path, "a") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        stamp = jit_cache.trusted_stamp()
        if stamp is not None or not jit_cache.background_mode():
            return {"ok": True if stamp is None else bool(stamp.get("ok")), "compiled": False}
        try:
            with open(jit_cache.stamp_path("log"), "w") as log, contextlib.redirect_stdout(log):
                return {**warm_up(), "compiled": True}
        except Exception:
            logger.exception("wbimp: numba's warm-up of the fast path failed")
            return {"ok": False, "compiled": True}
        finally:
            if mode is None:
                os.environ.pop(jit_cache.BACKGROUND_VARIABLE, None)
            else:
                os.environ[jit_cache.BACKGROUND_VARIABLE] = mode


def main() -> int:
    """``wbimp warm-up``: the warm-up, nice'd; prints the stamp's facts."""
    os.nice(NICENESS)
    print(json.dumps(warm_up()), flush=True)
    return 0
