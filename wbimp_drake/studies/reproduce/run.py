"""The driver of ``wbimp reproduce``: runs a manifest's studies side by side, checks
their claims, writes claims.json and index.html."""

import collections
import dataclasses
import json
import math
import os
import time
import typing
from pathlib import Path

from wbimp_drake.common import jit_cache
from wbimp_drake.common.drake_logging import drake_log_level
from wbimp_drake.common.validation import require_count
from wbimp_drake.output.files import make_directory, output_directory, write_atomically
from wbimp_drake.studies.reproduce.claims import claim_groups
from wbimp_drake.studies.reproduce.deviations import deviations
from wbimp_drake.studies.reproduce.experiment_choices import duration_entries, touch_entries
from wbimp_drake.studies.reproduce.experiment_mutations import mutation_entries
from wbimp_drake.studies.reproduce.experiments import experiment_study
from wbimp_drake.studies.reproduce.another_robot import another_robot_entries
from wbimp_drake.studies.reproduce.contact import contact_entries, wiping_entries
from wbimp_drake.studies.reproduce.damping_design import damping_design_entries
from wbimp_drake.studies.reproduce.hardware_region import hardware_region_entries
from wbimp_drake.studies.reproduce.manifest import MANIFEST, Manifest
from wbimp_drake.studies.reproduce.maps import MapCache, fig4_entries, justin_entries, lag_entries
from wbimp_drake.studies.reproduce.observers import observer_entries, observer_map_shares, observer_runs
from wbimp_drake.studies.reproduce.passivity import passivity_entries
from wbimp_drake.studies.reproduce.robustness import (
    SWEEPS, RobustnessResult, robustness_entries, robustness_sweep)
from wbimp_drake.studies.reproduce.sampled_margins import sampled_margins_entries
from wbimp_drake.studies.reproduce.stack import stack_entries
from wbimp_drake.studies.reproduce.page import Entry, write_index
from wbimp_drake.studies.warm_up import warm_up_unless_ready
from wbimp_drake.studies.reproduce.schedule import Task, TaskTime, schedule


def reproduce(out_dir: str | os.PathLike, quick: bool = False, *, full: bool = False,
              manifest: Manifest = MANIFEST,
              workers: int | None = None, sections: typing.Iterable[str] | None = None,
              show_progress: bool = False, verbose: bool = False) -> list[dict]:
    """Runs the studies of ``manifest`` (quickly if ``quick``, the beyond-paper ones at
    full resolution if ``full``, or as the manifest says; only ``sections`` of
    manifest.SECTIONS if given) on ``workers`` processes
    (default: one per CPU; 1 runs them in this process); writes figures, recordings,
    claims.json and index.html into out_dir. Drake's INFO lines only if ``verbose``.

    Returns:
        the claims.json groups: [{"section", "result", "claims": [Claim.record()]}].
    """
    start = time.perf_counter()
    if workers is not None:
        require_count(workers, "--workers")
    if quick or full:
        manifest = dataclasses.replace(manifest, quick=manifest.quick or quick, full=manifest.full or full)
    if sections is not None:
        manifest = dataclasses.replace(manifest, sections=tuple(sections))
    manifest.validate()
    out_dir = make_directory(output_directory(out_dir))
    load = os.getloadavg()
    tasks = reproduction_tasks(manifest)
    results, times = schedule(manifest, out_dir, tasks, workers=workers or os.cpu_count() or 1,
                              show_progress=show_progress, drake_log_level=drake_log_level(verbose))
    entries = page_entries(manifest, results)
    claims = claim_groups(entries)
    write_atomically(
        out_dir / "claims.json", lambda tmp: Path(tmp).write_text(json.dumps(claims, indent=2) + "\n")
    )
    found = deviations(entries)
    elapsed = time.perf_counter() - start
    write_timings(out_dir, tasks, times, elapsed, (load, os.getloadavg()))
    write_index(out_dir, entries, elapsed, found, {name: t.cpu for name, t in times.items()})
    print(outcome_line(claims, out_dir, elapsed))
    return claims


def write_timings(out_dir: Path, tasks: list[Task], times: dict[str, TaskTime], elapsed: float,
                  load: tuple) -> None:
    """out_dir/timings.json: the run's wall time, the machine's load average (1, 5, 15
    min) at its start and end, and per task its section, CPU seconds, and start and
    end (s since the tasks began)."""
    sections = {task.name: task.section for task in tasks}
    record = {
        "wall_s": round(elapsed, 2), "cpu_count": os.cpu_count(),
        "load_start": [round(x, 2) for x in load[0]], "load_end": [round(x, 2) for x in load[1]],
        "tasks": {name: {"section": sections[name], "cpu_s": round(t.cpu, 2),
                         "start_s": round(t.start, 2), "end_s": round(t.end, 2)}
                  for name, t in sorted(times.items(), key=lambda item: item[1].start)},
    }
    write_atomically(out_dir / "timings.json",
                     lambda tmp: Path(tmp).write_text(json.dumps(record, indent=2) + "\n"))


def outcome_line(claims: list[dict], out_dir: Path, elapsed: float) -> str:
    """The reproduction's last line: how many result groups held, the claims that
    failed by name, and where the page is."""
    held = sum(all(claim["holds"] for claim in group["claims"]) for group in claims)
    failed = collections.Counter(
        claim["name"] for group in claims for claim in group["claims"] if not claim["holds"])
    # A claim checked on several platforms is named once, with the number of its failures.
    named = [name if count == 1 else f"{name} (x{count})" for name, count in failed.items()]
    verdict = f"failed: {', '.join(named)}" if failed else "every claim held"
    return (f"wrote {out_dir}: claims held in {held} of {len(claims)} result groups ({elapsed:.0f} s); "
            f"{verdict}; open {out_dir / 'index.html'}")


def _experiment_name(experiment, platform):
    return f"experiment {experiment.scenario} on {platform}"


def reproduction_tasks(manifest: Manifest) -> list[Task]:
    """The manifest's studies as schedule Tasks, of its sections; ``cost`` is about
    the CPU seconds each took on the development machine (it sets the order they
    start in, no more)."""
    experiments = manifest.experiments
    index = {e.scenario: i for i, e in enumerate(experiments.experiments)}
    postures = manifest.run_postures()
    maps = {"fig4", "justin_maps", "lag_maps", "observers"} & set(manifest.sections)
    tasks = {
        "experiments": [
            Task(_experiment_name(experiment, platform), experiment_study, (i, platform),
                 cost=12.0 + 8.0 * len(experiment.extra_runs))
            for platform in experiments.platforms for i, experiment in enumerate(experiments.experiments)
            if experiment.runs_on(platform)]
        + ([Task("E1 durations", duration_entries, cost=4.0 * len(experiments.e1_durations))]
           if experiments.e1_durations else [])
        + ([Task("E3 touches", touch_entries, cost=6.0 * len(experiments.e3_touches))]
           if experiments.e3_touches else [])
        + ([Task("mutations", mutation_entries, cost=3.0 * len(experiments.mutations))]
           if experiments.mutations else []),
        "maps": [Task("maps", _map_studies, cost=58.0, simulates=False)] if maps else [],
        "justin_maps": [Task(
            "justin maps at run postures", _justin_maps_at_run_postures, cost=5.0 * len(postures),
            simulates=False, needs=tuple(_experiment_name(experiments.experiments[index[p.scenario]], p.platform)
                        for p in postures))],
        "passivity": [Task("passivity", passivity_entries, cost=40.0)],
        "hardware_region": [Task("hardware region", hardware_region_entries, cost=22.0)],
        "observers": [
            Task("observer margins and base pushes", _observer_runs, cost=25.0),
            Task("observers", _observers, needs=("maps", "observer margins and base pushes"), cost=1.0,
                 simulates=False)],
        "robustness": [
            *[Task(f"robustness {key}", _robustness_sweep, (key,), cost=36.0, simulates=False)
              for key in SWEEPS],
            Task("robustness", _robustness, needs=tuple(f"robustness {key}" for key in SWEEPS), cost=2.0,
                 simulates=False)],
        "sampled_margins": [Task("sampled margins", sampled_margins_entries, cost=11.0, simulates=False)],
        "another_robot": [Task("another robot", another_robot_entries, cost=33.0)],
        "damping_design": [Task("damping design", damping_design_entries, cost=9.0)],
        "contact": [Task("contact", contact_entries, cost=8.0),
                    Task("contact wiping", wiping_entries, cost=23.0)],
        "stack": [Task("stack maps", stack_entries, cost=40.0)],
    }
    return _compile_first([dataclasses.replace(task, section=section)
                           for section in ("maps", *manifest.sections) for task in tasks.get(section, [])])


COMPILE = "compile the fast path"


def _compile_first(tasks):
    """On a cold or stale numba cache, the fast path's warm-up as the first task, in the
    foreground: the tasks that simulate start after it (none runs on the slower Drake
    loop), the others run beside it."""
    if not any(task.simulates for task in tasks) or jit_cache.compiled_path_ready():
        return tasks
    return [Task(COMPILE, _compile, cost=math.inf, section="compile", simulates=False),
            *(dataclasses.replace(task, after=(*task.after, COMPILE)) if task.simulates else task
              for task in tasks)]


def _compile(manifest, out_dir):
    return warm_up_unless_ready()


def page_entries(manifest: Manifest, results: dict[str, typing.Any]) -> list[Entry]:
    """The tasks' entries in the page's order: the paper's studies, then beyond it."""
    maps = results.get("maps", {})
    entries = maps.get("fig4", []) + maps.get("justin", []) + results.get("justin maps at run postures", [])
    if manifest.runs("experiments"):
        entries += results.get("E1 durations", []) + results.get("E3 touches", [])
        for platform in manifest.experiments.platforms:
            for experiment in manifest.experiments.experiments:
                if experiment.runs_on(platform):
                    entries += results[_experiment_name(experiment, platform)][0]
        entries += results.get("mutations", [])
    entries += results.get("passivity", [])
    entries += maps.get("lag", [])
    for name in ("hardware region", "observers", "robustness", "sampled margins", "another robot",
                 "damping design", "contact", "contact wiping", "stack maps"):
        entries += results.get(name, [])
    return entries


# --- the tasks that join or split the studies' functions ------------------------------


def _map_studies(manifest, out_dir):
    """Fig. 4, Justin's map at its own posture, on the lag platforms and with the
    disturbance observer: one map cache (the lag study's reference is Justin's map,
    and the observer study's maps without observer are the lag study's)."""
    maps, runs = MapCache(), manifest.runs
    return {"fig4": fig4_entries(manifest, maps, out_dir) if runs("fig4") else [],
            "justin": justin_entries(manifest, maps, out_dir) if runs("justin_maps") else [],
            "lag": lag_entries(manifest, maps, out_dir) if runs("lag_maps") else [],
            "observer_shares": observer_map_shares(manifest, maps) if runs("observers") else None}


def _justin_maps_at_run_postures(manifest, out_dir, *experiments):
    """Justin's maps at the last postures of runs; ``experiments``: the results
    (entries, last posture) of the runs named in justin_maps.run_postures."""
    postures = {p.name: result[1] for p, result in zip(manifest.run_postures(), experiments)}
    return justin_entries(manifest, MapCache(), out_dir, postures) if postures else []


def _observer_runs(manifest, out_dir):
    return observer_runs(manifest)


def _observers(manifest, out_dir, maps, runs):
    """The observer section from the maps task's shares and its runs' task."""
    return observer_entries(manifest, out_dir, maps["observer_shares"], runs)


def _robustness_sweep(manifest, out_dir, key):
    """One of the robustness section's sweeps, in this task's process: its ModelErrorResults."""
    return robustness_sweep(manifest, make_directory(out_dir / "robustness"), key, workers=1)


def _robustness(manifest, out_dir, *sweeps):
    """The robustness section from its sweeps' results (in SWEEPS' order)."""
    return robustness_entries(manifest, out_dir, RobustnessResult(**dict(zip(SWEEPS, sweeps))))
