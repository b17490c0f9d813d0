"""wbimp_drake.studies.reproduce.schedule: tasks in this process and on spawned workers."""

import logging
import os

import pytest

from wbimp_drake.common.errors import ConfigError
from wbimp_drake.studies.reproduce.schedule import Task, run_tasks


def record(manifest, out_dir, label, *needed):
    """A task: what it was given, and the process it ran in."""
    return {"label": label, "manifest": manifest, "out_dir": out_dir, "needed": needed,
            "pid": os.getpid()}


def refuse(manifest, out_dir, message):
    raise ConfigError(message)


def crash(manifest, out_dir):
    raise ZeroDivisionError("no")


def _tasks():
    return [
        Task("cheap", record, ("c",), cost=1.0),
        Task("costly", record, ("x",), cost=10.0),
        Task("joined", record, ("j",), needs=("costly", "cheap"), cost=100.0),
    ]


def test_tasks_in_this_process_run_costliest_first_and_after_their_needs():
    order = []

    def traced(manifest, out_dir, label, *needed):
        order.append(label)
        return record(manifest, out_dir, label, *needed)

    tasks = [Task(t.name, traced, t.args, t.needs, t.cost) for t in _tasks()]
    results, seconds = run_tasks("manifest", "out", tasks, workers=1)
    assert order == ["x", "c", "j"]
    joined = results["joined"]
    assert [n["label"] for n in joined["needed"]] == ["x", "c"]  # in the order of needs
    assert (joined["manifest"], joined["out_dir"]) == ("manifest", "out")
    assert {r["pid"] for r in results.values()} == {os.getpid()}
    assert set(seconds) == {"cheap", "costly", "joined"} and min(seconds.values()) >= 0.0


def test_tasks_on_spawned_workers_give_the_same_results():
    results, seconds = run_tasks("manifest", "out", _tasks(), workers=2)
    assert os.getpid() not in {r["pid"] for r in results.values()}
    assert [n["label"] for n in results["joined"]["needed"]] == ["x", "c"]
    assert results["cheap"]["label"] == "c" and set(seconds) == set(results)


def test_a_failing_task_is_named_and_a_config_error_stays_one():
    tasks = [Task("fine", record, ("f",)), Task("bad input", refuse, ("robot.model: 'x' missing",))]
    with pytest.raises(ConfigError, match=r"^bad input: robot.model: 'x' missing$"):
        run_tasks("m", "o", tasks, workers=2)
    with pytest.raises(RuntimeError, match=r"^reproduce: broken: ZeroDivisionError: no$"):
        run_tasks("m", "o", [Task("broken", crash)], workers=1)


@pytest.mark.parametrize("tasks, message", [
    ([Task("a", record), Task("a", record)], "task names repeat"),
    ([Task("a", record, needs=("b",))], r"task 'a' needs \['b'\], which no task is"),
    ([Task("a", record, needs=("b",)), Task("b", record, needs=("a",)), Task("c", record)],
     r"tasks need each other: \['a', 'b'\]"),
])
def test_inconsistent_tasks_are_refused(tasks, message):
    with pytest.raises(ValueError, match=message):
        run_tasks("m", "o", tasks)


def drake_level(manifest, out_dir):
    """A task: the level of Drake's logger in the process it ran in."""
    return logging.getLogger("drake").getEffectiveLevel()


@pytest.mark.parametrize("workers", [1, 2])
@pytest.mark.parametrize("level", [logging.WARNING, logging.INFO])
def test_each_task_runs_with_drake_logging_at_the_level_asked(workers, level):
    tasks = [Task("a", drake_level), Task("b", drake_level)]
    results, _ = run_tasks("m", "o", tasks, workers=workers, drake_log_level=level)
    assert results == {"a": level, "b": level}
