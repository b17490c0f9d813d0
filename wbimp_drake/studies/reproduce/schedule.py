"""The reproduction's studies as tasks, run side by side on spawned processes.

A :class:`Task` is a module-level function called as ``function(manifest, out_dir,
*args, *needed)``: it writes its own part of out_dir and returns what the page needs
(picklable: entries, postures). ``needed`` are the results of the tasks it
``needs``, in that order; it starts once they are done, and once the tasks it comes
``after`` are (whose results it is not given). :func:`run_tasks` runs the tasks on
``workers`` spawned processes (pydrake and fork do not mix), longest first as the
manifest's ``cost`` estimates say, or one after the other in this process
(``workers`` = 1); :func:`schedule` also says when each ran.
"""

import dataclasses
import logging
import time
import typing
from concurrent.futures import FIRST_COMPLETED, wait
from pathlib import Path

from tqdm import tqdm

from wbimp_drake.common.drake_logging import set_drake_log_level
from wbimp_drake.common.errors import ConfigError
from wbimp_drake.studies.reproduce.manifest import Manifest
from wbimp_drake.studies.sweep.backends import interrupts_ignored, spawned_pool, stop_workers


@dataclasses.dataclass(frozen=True)
class Task:
    """One study of the reproduction (see the module docstring)."""

    name: str
    function: typing.Callable[..., typing.Any]  # module-level (spawned processes import it by name)
    args: tuple = ()
    needs: tuple[str, ...] = ()  # names of the tasks whose results follow args
    cost: float = 1.0  # relative CPU time: the costliest start first
    after: tuple[str, ...] = ()  # names of tasks that must be done first (results not given)
    section: str = ""  # of manifest.SECTIONS, for the timings
    simulates: bool = True  # runs simulations, which want numba's compiled fast path


@dataclasses.dataclass(frozen=True)
class TaskTime:
    """When a task ran: its CPU seconds in its process, and its start and end (s of wall
    time since the schedule began)."""

    cpu: float
    start: float
    end: float


def run_tasks(manifest: Manifest, out_dir: Path, tasks: list[Task], workers: int = 1,
              show_progress: bool = False, drake_log_level: int = logging.WARNING
              ) -> tuple[dict[str, typing.Any], dict[str, float]]:
    """({task name: its result}, {task name: its CPU seconds}), running ``tasks`` on
    ``workers`` processes, with Drake's logger at ``drake_log_level`` in each.

    With ``show_progress``, one bar over the tasks (on a terminal): done of total,
    elapsed and remaining time, and the tasks running now.
    A task that fails stops the others and raises its error, naming the task.
    """
    results, times = schedule(manifest, out_dir, tasks, workers, show_progress, drake_log_level)
    return results, {name: time.cpu for name, time in times.items()}


def schedule(manifest: Manifest, out_dir: Path, tasks: list[Task], workers: int = 1,
             show_progress: bool = False, drake_log_level: int = logging.WARNING
             ) -> tuple[dict[str, typing.Any], dict[str, TaskTime]]:
    """run_tasks, with each task's TaskTime instead of its CPU seconds."""
    _check(tasks)
    begun = time.time()  # wall clock: the workers' clocks are this machine's
    with tqdm(total=len(tasks), desc="reproduce", unit="study", disable=None if show_progress else True,
              dynamic_ncols=True) as progress:
        if workers <= 1 or len(tasks) <= 1:
            results, spans = _run_here(manifest, out_dir, tasks, progress, drake_log_level)
        else:
            results, spans = _run_on_pool(manifest, out_dir, tasks, workers, progress, drake_log_level)
    return results, {name: TaskTime(cpu, start - begun, end - begun)
                     for name, (cpu, start, end) in spans.items()}


def _prerequisites(task):
    return (*task.needs, *task.after)


def _check(tasks):
    names = [task.name for task in tasks]
    if len(set(names)) != len(names):
        raise ValueError(f"task names repeat: {names}")
    for task in tasks:
        missing = [need for need in _prerequisites(task) if need not in names]
        if missing:
            raise ValueError(f"task {task.name!r} needs {missing}, which no task is")
    done = set()
    while len(done) < len(tasks):  # every task can start once the ones before it are done
        ready = {t.name for t in tasks if t.name not in done and set(_prerequisites(t)) <= done}
        if not ready:
            raise ValueError(f"tasks need each other: {sorted(set(names) - done)}")
        done |= ready


def _ready(tasks, results, started):
    """The tasks whose needs are done and that have not started, costliest first."""
    ready = [t for t in tasks if t.name not in started
             and all(n in results for n in _prerequisites(t))]
    return sorted(ready, key=lambda task: -task.cost)


def _arguments(task, manifest, out_dir, results):
    return (task.function, manifest, out_dir, *task.args, *(results[need] for need in task.needs))


def timed(drake_log_level: int, function: typing.Callable[..., typing.Any],
          *args: typing.Any) -> tuple[typing.Any, tuple[float, float, float]]:
    """(function(*args), (the CPU seconds it took in this process, its start and end
    on the wall clock)), with Drake's logger at ``drake_log_level`` (a spawned worker
    starts at Drake's default, INFO)."""
    set_drake_log_level(drake_log_level)
    start, wall = time.process_time(), time.time()
    result = function(*args)
    return result, (time.process_time() - start, wall, time.time())


def _failed(task, error):
    """A worker's failure, naming the task (a ConfigError stays one: the CLI's one line)."""
    if isinstance(error, ConfigError):
        return ConfigError(f"{task.name}: {error}")
    return RuntimeError(f"reproduce: {task.name}: {type(error).__name__}: {error}")


def _show_running(progress, names):
    progress.set_postfix_str(", ".join(sorted(names)), refresh=True)


def _run_here(manifest, out_dir, tasks, progress, drake_log_level):
    results, spans, started = {}, {}, set()
    while len(results) < len(tasks):
        task = _ready(tasks, results, started)[0]
        started.add(task.name)
        _show_running(progress, [task.name])
        try:
            results[task.name], spans[task.name] = timed(
                drake_log_level, *_arguments(task, manifest, out_dir, results))
        except Exception as error:
            raise _failed(task, error) from error
        progress.update()
    return results, spans


def _run_on_pool(manifest, out_dir, tasks, workers, progress, drake_log_level):
    executor = spawned_pool(min(workers, len(tasks)))
    results, spans, started, running = {}, {}, set(), {}
    try:
        while len(results) < len(tasks):
            with interrupts_ignored():  # a worker spawned now starts with Ctrl+C ignored
                for task in _ready(tasks, results, started):
                    started.add(task.name)
                    running[executor.submit(
                        timed, drake_log_level, *_arguments(task, manifest, out_dir, results))] = task
            _show_running(progress, [task.name for task in running.values()])
            done, _ = wait(running, return_when=FIRST_COMPLETED)
            for future in done:
                task = running.pop(future)
                error = future.exception()
                if error is not None:
                    raise _failed(task, error) from error
                results[task.name], spans[task.name] = future.result()
                progress.update()
    except BaseException:
        stop_workers(executor)
        raise
    finally:
        executor.shutdown(wait=True, cancel_futures=True)
    return results, spans
