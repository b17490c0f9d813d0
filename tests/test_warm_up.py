"""studies/warm_up.py (`wbimp warm-up`), and the tiers end to end: a fresh process with an empty numba cache
runs the Drake loop at once while one warm-up compiles; then the fast path; a stale
stamp is not trusted.

The end-to-end test is the suite's one real warm-up (tens of seconds of CPU).
"""

import fcntl
import json
import os
import subprocess
import sys
import time

import pytest

from wbimp_drake.common import jit_cache
from wbimp_drake.studies import warm_up

# A fresh process: import, then 0.05 s of E1 on each platform kind of its arguments.
FIRST_RUNS = """
import json, sys, time
start, cpu = time.perf_counter(), time.process_time()
from wbimp_drake.loop.simulation import simulate
from wbimp_drake.scenario.loading import load_scenario, shipped_scenario
paths = []
for kind in sys.argv[1:]:
    scenario = load_scenario(shipped_scenario("justin_e1.yaml"))
    scenario.platform.kind = kind
    scenario.simulation.duration = 0.05
    paths.append(simulate(scenario).path)
print(json.dumps({"paths": paths, "wall_s": time.perf_counter() - start,
                  "cpu_s": time.process_time() - cpu}))
"""

# Far below the foreground compile (over 25 s of CPU), far above the Drake loop's 2 s.
FIRST_RUNS_CPU_S = 8.0


def test_the_runs_cover_the_fast_kinds_briefly():
    runs = warm_up.warm_up_runs()
    kinds = [(scenario.platform.kind, scenario.platform.lag.delay, fast) for _, scenario, fast in runs]
    assert kinds == [("ideal", 0.0, True), ("lag", 0.0, True), ("type12", 0.0, True),
                     ("lag", 0.1, True), ("ideal", 0.0, False)]
    assert all(scenario.simulation.duration <= 0.05 for _, scenario, _ in runs)
    assert all(scenario.impedance.nullspace.manipulability_gain > 0 for _, scenario, _ in runs)
    assert runs[3][1].impedance.nullspace.manipulability_threshold == warm_up.ACTING_THRESHOLD


@pytest.fixture
def stamp_directory(tmp_path, monkeypatch):
    monkeypatch.setattr(jit_cache, "cache_directory", lambda: tmp_path)
    monkeypatch.setenv(jit_cache.BACKGROUND_VARIABLE, "0")  # warm_up() sets it: restored
    return tmp_path


def test_the_warm_up_stamps_the_cache_with_the_key_at_its_start(stamp_directory, monkeypatch, capsys):
    first_run = warm_up.warm_up_runs()[:1]  # one is enough for the stamp
    monkeypatch.setattr(warm_up, "warm_up_runs", lambda: first_run)
    facts = warm_up.warm_up()
    stamp = jit_cache.read_stamp()
    assert stamp == {"key": jit_cache.cache_key(), **facts} and facts["ok"] and facts["seconds"] > 0
    assert capsys.readouterr().out.startswith("ideal: fast, ")


def test_a_source_keeps_its_first_seen_stat():
    key = {"numba": "x", "sources": [["a.py", 1, 10]]}
    later = {"numba": "x", "sources": [["a.py", 2, 11], ["b.py", 3, 12]]}
    assert warm_up.first_seen(key, later) == {
        "numba": "x", "sources": [["a.py", 1, 10], ["b.py", 3, 12]]}


def test_a_failed_run_stamps_the_failure(stamp_directory, monkeypatch):
    def fails(scenario, fast):
        raise RuntimeError("no compiler today")

    monkeypatch.setattr(warm_up, "simulate", fails)
    with pytest.raises(RuntimeError, match="no compiler today"):
        warm_up.warm_up()
    stamp = jit_cache.read_stamp()
    assert stamp["key"] == jit_cache.cache_key() and stamp["ok"] is False


def fresh_process(cache, *kinds):
    # LLVM unoptimized (NUMBA_OPT=0, the warm-up's too): what is compiled and when is
    # the same, and it compiles sooner.
    env = dict(os.environ, NUMBA_CACHE_DIR=str(cache), NUMBA_OPT="0",
               **{jit_cache.BACKGROUND_VARIABLE: "1"})
    return subprocess.Popen([sys.executable, "-c", FIRST_RUNS, *kinds], env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def finished(process):
    """(the process's report, the lines that told why it ran the Drake loop)."""
    out, err = process.communicate(timeout=300)
    assert process.returncode == 0, err
    told = [line for line in err.splitlines() if "Drake loop" in line]
    return json.loads(out.strip().splitlines()[-1]), told


def cache_file(cache, suffix):
    (path,) = cache.glob(f"*/wbimp_fast_path.{sys.implementation.cache_tag}.{suffix}")
    return path


def wait_for_stamp(cache, timeout=600.0):
    deadline = time.monotonic() + timeout
    while not list(cache.glob("*/wbimp_fast_path.*.json")):
        assert time.monotonic() < deadline, cache_file(cache, "log").read_text()
        time.sleep(0.5)
    return json.loads(cache_file(cache, "json").read_text())


def compiled_files(cache):
    return sorted(path.name for path in cache.rglob("*.nbc"))


@pytest.mark.starts_first
def test_a_cold_cache_runs_the_drake_loop_until_one_warm_up_is_done(tmp_path):
    cache, key = tmp_path / "numba", jit_cache.cache_key()
    # Two at once, as two sweep workers: one starts the warm-up, the other finds it locked.
    first, second = fresh_process(cache, "ideal", "type12"), fresh_process(cache, "ideal")
    (report, told), (report_2, told_2) = finished(first), finished(second)
    # Neither waited for the compile (a wall-clock bound would fail on a busy machine):
    # both are done before the warm-up's stamp is written.
    assert not list(cache.glob("*/wbimp_fast_path.*.json"))
    assert report["paths"] == ["drake", "drake"] and report_2["paths"] == ["drake"]
    for r in (report, report_2):
        assert r["cpu_s"] < FIRST_RUNS_CPU_S, r
    assert len(told) == len(told_2) == 1  # once a process, not once a run
    assert sorted("in the background" in line for line in told + told_2) == [False, True]
    assert any("another process is compiling" in line for line in told + told_2)

    stamp = wait_for_stamp(cache)
    assert stamp["ok"] and stamp["niceness"] >= warm_up.NICENESS
    compiled = compiled_files(cache)
    report, told = finished(fresh_process(cache, "ideal", "type12"))
    if jit_cache.cache_key() != key:
        pytest.skip("a kernel's source was edited during the test: the stamp is stale, rightly")
    assert report["paths"] == ["fast", "fast"] and told == []
    assert compiled_files(cache) == compiled  # the warm-up compiled all these runs call
    assert any(name.startswith("manipulability.manipulability_differences") for name in compiled)

    # A stamp of another key is stale. The lock held here stands for a warm-up under
    # way, so the process starts none of its own.
    stale = {**stamp, "key": {**stamp["key"], "numba": "0.0"}}
    cache_file(cache, "json").write_text(json.dumps(stale))
    with open(cache_file(cache, "lock"), "a") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX | fcntl.LOCK_NB)
        report, told = finished(fresh_process(cache, "ideal"))
    assert report["paths"] == ["drake"] and "another process is compiling" in told[0]
