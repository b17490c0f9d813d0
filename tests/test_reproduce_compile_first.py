"""The reproduction on a cold numba cache: the fast path's warm-up is its first task,
the tasks that simulate wait for it (none runs on the Drake loop), the others run
beside it; and the schedule's ``after`` and timings that make it so."""

import dataclasses
import os
import sys

import pytest

from wbimp_drake.common import jit_cache
from wbimp_drake.studies import warm_up
from wbimp_drake.studies.reproduce import run
from wbimp_drake.studies.reproduce.manifest import MANIFEST
from wbimp_drake.studies.reproduce.schedule import Task, schedule


def test_on_a_cold_cache_the_compile_comes_first_and_the_simulations_after_it(monkeypatch):
    monkeypatch.setattr(jit_cache, "compiled_path_ready", lambda start=False: False)
    tasks = run.reproduction_tasks(MANIFEST)
    first, rest = tasks[0], {task.name: task for task in tasks[1:]}
    assert first.name == run.COMPILE and not first.simulates and first.cost == max(t.cost for t in tasks)
    waiting = {name for name, task in rest.items() if run.COMPILE in task.after}
    assert waiting == {name for name, task in rest.items() if task.simulates}
    # The pole maps and sweeps linearize, never simulate: they run beside the compile.
    assert {"maps", "robustness monte_carlo", "robustness grid_map", "sampled margins"} <= set(rest) - waiting
    assert {"experiment justin_e1.yaml on ideal", "another robot", "passivity"} <= waiting


def test_on_a_warm_cache_or_without_simulations_nothing_is_compiled(monkeypatch):
    monkeypatch.setattr(jit_cache, "compiled_path_ready", lambda start=False: True)
    assert run.COMPILE not in [task.name for task in run.reproduction_tasks(MANIFEST)]
    monkeypatch.setattr(jit_cache, "compiled_path_ready", lambda start=False: False)
    maps_only = run.reproduction_tasks(dataclasses.replace(MANIFEST, sections=("fig4",)))
    assert [task.name for task in maps_only] == ["maps"]


def record(manifest, out_dir, label, *needed):
    return label, needed


@pytest.mark.parametrize("workers", [1, 2])
def test_a_task_after_another_starts_once_it_is_done_without_its_result(workers):
    tasks = [Task("first", record, ("f",), cost=1.0),
             Task("second", record, ("s",), cost=10.0, after=("first",))]
    results, times = schedule("m", "o", tasks, workers=workers)
    assert results == {"first": ("f", ()), "second": ("s", ())}
    assert times["second"].start >= times["first"].end >= times["first"].start >= 0.0
    assert all(time.cpu >= 0.0 for time in times.values())


def test_a_task_after_an_unknown_one_is_refused():
    with pytest.raises(ValueError, match=r"task 'a' needs \['b'\], which no task is"):
        schedule("m", "o", [Task("a", record, after=("b",))])


@pytest.fixture
def background(tmp_path, monkeypatch):
    """A stamp directory of its own, in the background mode (warm_up() sets the foreground)."""
    monkeypatch.setattr(jit_cache, "cache_directory", lambda: tmp_path)
    monkeypatch.setenv(jit_cache.BACKGROUND_VARIABLE, "1")
    return tmp_path


def test_a_trusted_stamp_is_not_compiled_again(background, monkeypatch):
    monkeypatch.setattr(jit_cache, "trusted_stamp", lambda: {"ok": True})
    monkeypatch.setattr(warm_up, "warm_up", lambda: pytest.fail("compiled again"))
    assert warm_up.warm_up_unless_ready() == {"ok": True, "compiled": False}
    monkeypatch.setattr(jit_cache, "trusted_stamp", lambda: {"ok": False})  # failed: not retried
    assert warm_up.warm_up_unless_ready() == {"ok": False, "compiled": False}


def test_a_cold_cache_is_compiled_here_and_the_mode_kept(background, monkeypatch, capsys):
    def compiles():
        os.environ[jit_cache.BACKGROUND_VARIABLE] = "0"  # as the real one does
        print("ideal: fast, 1.0 s")
        return {"ok": True, "seconds": 1.0}

    monkeypatch.setattr(warm_up, "warm_up", compiles)
    assert warm_up.warm_up_unless_ready() == {"ok": True, "seconds": 1.0, "compiled": True}
    assert os.environ[jit_cache.BACKGROUND_VARIABLE] == "1"
    # Its runs go to the log beside the stamp, not between the reproduction's lines.
    assert capsys.readouterr().out == ""
    assert jit_cache.stamp_path("log").read_text() == "ideal: fast, 1.0 s\n"
    assert (background / f"wbimp_fast_path.{sys.implementation.cache_tag}.lock").exists()


def test_a_failed_compile_lets_the_reproduction_go_on(background, monkeypatch, caplog):
    def fails():
        raise RuntimeError("no compiler today")

    monkeypatch.setattr(warm_up, "warm_up", fails)
    assert warm_up.warm_up_unless_ready() == {"ok": False, "compiled": True}
    assert "no compiler today" in caplog.text and "warm-up of the fast path failed" in caplog.text
