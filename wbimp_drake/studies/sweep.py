"""``wbimp sweep``: pole maps over a list of scenario variants, into one resumable file.

A sweep file (:class:`SweepConfig`) names a base scenario and a list of variants, each
a list of ``key.path=value`` overrides (as ``wbimp run --set`` takes them). Every
variant is resolved and checked in this process before anything is computed; the
workers then get each variant's resolved scenario as YAML text
(:func:`compute_variant`), so they read no files and every backend (in-process, a
local process pool, a Dask cluster) computes exactly the same thing.

Results go to one HDF5 file (format version :data:`FORMAT_VERSION`):

- ``max_real_uncompensated``, ``max_real_compensated``: (n_variants, N_m, N_d),
  one chunk per variant, NaN until computed;
- ``m_adm`` (n_variants, N_m), ``d_adm`` (n_variants, N_d): the grid axes;
- ``stiffness`` (n_variants, n_K; NaN-padded), ``marginal_tolerance`` (n_variants,);
- ``labels``, ``scenarios`` (the resolved scenario YAML of each variant), ``done``;
- attributes ``format``, ``version`` and ``sweep`` (the sweep specification as YAML).

The file and all its chunks are allocated when it is created (all or nothing), so
writing a variant changes raw data only; each finished variant is flushed before its
``done`` flag is set and flushed again. A killed sweep leaves a readable file whose
``done`` variants are complete, and running it again computes only the others.
"""

import contextlib
import copy
import dataclasses
import multiprocessing
import os
import re
import signal
import sys
import threading
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from pathlib import Path

import numpy as np
from tqdm import tqdm

from wbimp_drake.common.errors import ConfigError

# pydrake, the models and h5py are imported where they are used: the CLI imports this
# module to build its parser, and `wbimp --help` should not load them.

FORMAT = "wbimp-sweep"
FORMAT_VERSION = 1
# Largest N_m x N_d of one variant's map (--max-points).
MAX_GRID_POINTS = 4_000_000
# The two maps of Fig. 4, each (n_variants, N_m, N_d) in the file.
MAP_ARRAYS = ("max_real_uncompensated", "max_real_compensated")


@dataclasses.dataclass
class SweepConfig:
    """A list of scenario variants to map.

    Attributes:
        description: what the sweep studies (free text).
        scenario: the base scenario file, relative to the sweep file's directory
            (absolute once loaded; relative to the working directory for a
            SweepConfig made in code); empty for the ``model`` preset.
        model: the built-in preset the base is when ``scenario`` is empty.
        overrides: ``key.path=value`` assignments applied to the base before each
            variant's own (a coarser grid for every variant, say).
        variants: one list of ``key.path=value`` overrides per variant; an empty
            list is the base scenario itself.
        labels: a name per variant (default ``variant_<i>``).
        exact: calls Linearize at every grid point (slow; see ``wbimp polemap --exact``).
    """

    description: str = ""
    scenario: str = ""
    model: str = "linear3dof"
    overrides: list[str] = dataclasses.field(default_factory=list)
    variants: list[list[str]] = dataclasses.field(default_factory=lambda: [[]])
    labels: list[str] = dataclasses.field(default_factory=list)
    exact: bool = False

    def validate(self):
        from wbimp_drake.scenario.schema import PRESETS

        if not self.scenario and self.model not in PRESETS:
            raise ConfigError(
                f"model must be one of {', '.join(sorted(PRESETS))}, got {self.model!r}"
            )
        if not self.variants:
            raise ConfigError("variants must list at least one variant ([] is the base scenario)")
        if self.labels and len(self.labels) != len(self.variants):
            raise ConfigError(
                f"labels: {len(self.labels)} labels for {len(self.variants)} variants"
            )
        for label in self.labels:
            if not label.strip():
                raise ConfigError(f"labels: a label must not be empty, got {label!r}")
        if len(set(self.labels)) != len(self.labels):
            duplicate = next(label for label in self.labels if self.labels.count(label) > 1)
            raise ConfigError(f"labels: {duplicate!r} names more than one variant")
        for where, assignments in [("overrides", self.overrides)] + [
            (f"variants[{i}]", variant) for i, variant in enumerate(self.variants)
        ]:
            for assignment in assignments:
                key, sep, _ = assignment.partition("=")
                if not sep or not key:
                    raise ConfigError(
                        f"{where}: each entry must be key.path=value, got {assignment!r}"
                    )
        return self

    def variant_labels(self):
        return list(self.labels) or [f"variant_{i}" for i in range(len(self.variants))]


def load_sweep_config(path):
    """Loads and validates a sweep file; ``scenario`` becomes an absolute path."""
    from wbimp_drake.scenario.schema import load_typed_yaml

    path = Path(path)
    _, config = load_typed_yaml(path, SweepConfig, defaults=SweepConfig(), what="sweep")
    if config.scenario:
        config.scenario = str((path.parent / Path(config.scenario).expanduser()).resolve())
    return config.validate()


@dataclasses.dataclass
class SweepPlan:
    """A validated sweep: each variant's resolved scenario, as workers receive it."""

    config: SweepConfig
    spec: str  # the sweep specification (YAML), stored in and checked against the file
    labels: list
    scenarios: list  # resolved scenario YAML per variant
    shape: tuple  # (N_m, N_d), the same for every variant
    stiffness_size: int


def plan_sweep(config, *, max_points=MAX_GRID_POINTS):
    """Resolves and checks every variant (keys, values, grid size, model) up front."""
    from pydrake.common.yaml import yaml_dump_typed

    from wbimp_drake.loop.closed_loop import build_closed_loop
    from wbimp_drake.studies.whole_body_run import apply_overrides

    config = copy.deepcopy(config).validate()
    if config.scenario:
        config.scenario = str(Path(config.scenario).expanduser().resolve())
    labels = config.variant_labels()
    n_variants = len(config.variants)
    base = _base_scenario(config, n_variants)
    scenarios, shape, stiffness_size = [], None, 0
    for label, variant in zip(labels, config.variants):
        assignments = list(config.overrides) + list(variant)
        for assignment in assignments:
            key, _, text = assignment.partition("=")
            if _yaml_value(text) is _NOT_YAML:
                raise ConfigError(f"variant {label!r}: {key}: not a YAML value: {text!r}")
        requested = _requested_shape(base.polemap, assignments)
        if requested is not None and min(requested) < 1:
            raise ConfigError(_grid_message(
                f"variant {label!r}", requested, n_variants, None, "each n must be >= 1"
            ))
        try:
            scenario = apply_overrides(copy.deepcopy(base), assignments)
        except ConfigError as error:
            raise ConfigError(f"variant {label!r}: {_without_set(error)}") from None
        grid = (scenario.polemap.m_adm.n, scenario.polemap.d_adm.n)
        if shape is not None and grid != shape:
            raise ConfigError(
                f"variant {label!r}: its grid is {grid[0]} x {grid[1]}, the first variant's "
                f"{shape[0]} x {shape[1]}; one sweep file holds maps of one shape"
            )
        shape = grid
        if not scenario.robot.model.startswith("package://"):
            # Workers may run elsewhere: name the model file as this process finds it.
            scenario.robot.model = str(Path(scenario.robot.model).expanduser().resolve())
        try:
            loop = build_closed_loop(scenario)
        except ConfigError as error:
            raise ConfigError(f"variant {label!r}: {error}") from None
        if grid[0] * grid[1] > max_points:
            n_states = loop.diagram.CreateDefaultContext().num_continuous_states()
            raise ConfigError(_grid_message(
                f"variant {label!r}", grid, n_variants, n_states,
                f"{grid[0] * grid[1]:,} points are above the maximum of {max_points:,} per map "
                "(--max-points)",
            ))
        scenarios.append(yaml_dump_typed(scenario))
        stiffness_size = max(stiffness_size, len(scenario.impedance.stiffness))
    return SweepPlan(
        config=config,
        spec=yaml_dump_typed(config),
        labels=labels,
        scenarios=scenarios,
        shape=shape,
        stiffness_size=stiffness_size,
    )


def _base_scenario(config, n_variants):
    """The base scenario; a grid N < 1 in its file is reported like a variant's."""
    from wbimp_drake.scenario.schema import load_scenario, preset

    if not config.scenario:
        return preset(config.model)
    try:
        return load_scenario(config.scenario)
    except ConfigError:
        requested = _file_shape(config.scenario)
        if requested is not None and min(requested) < 1:
            raise ConfigError(_grid_message(
                f"base scenario {config.scenario!r}", requested, n_variants, None,
                "each n must be >= 1",
            )) from None
        raise


def _file_shape(path):
    """(N_m, N_d) a scenario file asks for, read without validating it (None if unreadable)."""
    from pydrake.common.yaml import yaml_load

    from wbimp_drake.scenario.schema import PoleMapConfig, preset

    try:
        data = yaml_load(filename=str(path)) or {}
        defaults = preset(data["preset"]).polemap if data.get("preset") else PoleMapConfig()
        return _shape_over(defaults, data.get("polemap"))
    except Exception:  # whatever is wrong with the file, load_scenario has said it
        return None


def _requested_shape(defaults, assignments):
    """(N_m, N_d) after the ``polemap.*`` assignments, before validation rejects N < 1.

    Assignments that do not parse are skipped here; apply_overrides reports them.
    """
    data = {}
    for assignment in assignments:
        key, _, text = assignment.partition("=")
        parts = key.split(".")
        if parts[0] != "polemap":
            continue
        value = _yaml_value(text)
        if value is _NOT_YAML:
            continue
        if len(parts) == 1:
            if not isinstance(value, dict):
                continue
            data.update(value)
            continue
        node = data
        for part in parts[1:-1]:
            node = node.setdefault(part, {})
            if not isinstance(node, dict):
                return None
        node[parts[-1]] = value
    return _shape_over(defaults, data)


_NOT_YAML = object()


def _yaml_value(text):
    """The value of an override's YAML text, or _NOT_YAML."""
    import yaml

    from pydrake.common.yaml import yaml_load

    try:
        return yaml_load(data=f"value: {text}")["value"]
    except (RuntimeError, yaml.YAMLError):
        return _NOT_YAML


def _shape_over(defaults, data):
    from pydrake.common.yaml import yaml_dump, yaml_load_typed

    from wbimp_drake.scenario.schema import PoleMapConfig

    if not data:
        return defaults.m_adm.n, defaults.d_adm.n
    try:
        grid = yaml_load_typed(schema=PoleMapConfig, data=yaml_dump(data), defaults=defaults)
    except (RuntimeError, ValueError, TypeError, AssertionError):
        return None
    return grid.m_adm.n, grid.d_adm.n


def eigenvalue_chunk_bytes(n_m, n_d, n_states):
    """About the peak memory of one batched eigenvalue call of polemap.max_real_fast.

    A chunk holds whole rows of the grid: max(1, EIGENVALUE_CHUNK // N_d) rows of N_d
    state matrices (the stack and one temporary of it, float64), plus the complex
    eigenvalues.
    """
    from wbimp_drake.analysis.polemap import EIGENVALUE_CHUNK

    if n_m < 1 or n_d < 1:
        return 0
    matrices = min(n_m, max(1, EIGENVALUE_CHUNK // n_d)) * n_d
    return matrices * (2 * n_states * n_states * 8 + n_states * 16)


def result_bytes(n_variants, n_m, n_d):
    """Bytes of the sweep's result arrays (two float64 maps per variant)."""
    return len(MAP_ARRAYS) * n_variants * max(n_m, 0) * max(n_d, 0) * 8


def _grid_message(where, shape, n_variants, n_states, problem):
    n_m, n_d = shape
    chunk = ""
    if n_states is not None:
        chunk_bytes = _format_bytes(eigenvalue_chunk_bytes(n_m, n_d, n_states))
        chunk = f", one batched eigenvalue chunk {chunk_bytes} ({n_states} states)"
    results = _format_bytes(result_bytes(n_variants, n_m, n_d))
    return (
        f"{where}: polemap grid m_adm.n x d_adm.n = {n_m} x {n_d}: {problem}; "
        f"estimated memory: result arrays {results} "
        f"for {n_variants} variant{'' if n_variants == 1 else 's'}{chunk}"
    )


def _format_bytes(n):
    for unit in ("B", "KiB", "MiB", "GiB"):
        if n < 1024 or unit == "GiB":
            return f"{n:.0f} {unit}" if unit == "B" else f"{n:.1f} {unit}"
        n /= 1024
    return f"{n:.1f} TiB"


def _without_set(error):
    """apply_overrides speaks of --set; in a sweep file the entries are overrides."""
    return re.sub(r"^--set:? ?", "", str(error))


def compute_variant(scenario_yaml, exact=False):
    """One variant's pole maps, from its resolved scenario (the workers' task).

    Returns:
        PoleMap.arrays() of the variant: grid axes, both maps, stiffness, tolerance.
    """
    from pydrake.common.yaml import yaml_load_typed

    from wbimp_drake.analysis.polemap import compute_polemap
    from wbimp_drake.scenario.schema import Scenario

    scenario = yaml_load_typed(schema=Scenario, data=scenario_yaml).validate()
    return compute_polemap(scenario, exact=exact, show_progress=False).arrays()


@dataclasses.dataclass
class SweepResult:
    """What one call of :func:`run_sweep` did."""

    path: Path
    computed: int  # variants computed by this call
    already_done: int  # variants the file held when it started
    total: int
    wall_time: float  # s
    backend: str

    def summary(self):
        return (
            f"wrote {self.path}: {self.computed} variants computed now, {self.already_done} "
            f"already done, {self.total} in all ({self.backend}); wall time {self.wall_time:.1f} s"
        )


def run_sweep(config, out_path, *, workers=None, dask_address=None, dask_timeout=10.0,
              max_points=MAX_GRID_POINTS, show_progress=True):
    """Computes every variant the file at out_path does not hold yet.

    Args:
        config: a SweepConfig (see :func:`load_sweep_config`).
        out_path: the HDF5 file; created, or resumed if it holds this same sweep.
        workers: local processes (default os.cpu_count()); 1 computes in this process.
        dask_address: a dask.distributed scheduler to send the variants to instead.
        dask_timeout: seconds to wait for the scheduler.
        max_points: the largest N_m x N_d accepted for a variant.
    """
    start = time.perf_counter()
    if isinstance(max_points, bool) or not isinstance(max_points, int) or max_points < 1:
        raise ConfigError(f"--max-points must be a whole number >= 1, got {max_points!r}")
    if workers is not None and (
        isinstance(workers, bool) or not isinstance(workers, int) or workers < 1
    ):
        raise ConfigError(f"--workers must be a whole number >= 1, got {workers!r}")
    if dask_address is not None and workers is not None:
        raise ConfigError("--workers and --dask exclude each other")
    if not dask_timeout > 0:
        raise ConfigError(f"--dask-timeout must be > 0 s, got {dask_timeout!r}")
    plan = plan_sweep(config, max_points=max_points)
    out_path = Path(out_path)

    n_variants = len(plan.labels)
    done = _check_existing(out_path, plan) if out_path.exists() else np.zeros(n_variants, bool)
    pending = [i for i in range(n_variants) if not done[i]]
    client = None
    if dask_address is not None and pending:
        client = _connect(dask_address, dask_timeout)
    try:
        if not out_path.exists():
            _create(out_path, plan)
        if client is not None:
            backend = f"dask at {dask_address}"
            results = _dask_results(client, plan, pending)
        else:
            n = min(workers or os.cpu_count() or 1, max(len(pending), 1))
            if n > 1:
                backend, results = f"{n} worker processes", _pool_results(plan, pending, n)
            else:
                backend = "in-process" if pending else "nothing left to do"
                results = _local_results(plan, pending)
        _write_results(out_path, plan, results, len(pending), show_progress)
    finally:
        if client is not None:
            client.close()
    return SweepResult(
        path=out_path,
        computed=len(pending),
        already_done=n_variants - len(pending),
        total=n_variants,
        wall_time=time.perf_counter() - start,
        backend=backend,
    )


def _check_existing(path, plan):
    """The done mask of an existing sweep file; refuses anything but this same sweep."""
    import h5py

    where = f"--out {str(path)!r}"
    if path.is_dir():
        raise ConfigError(f"{where} is a directory")
    if not h5py.is_hdf5(path):
        raise ConfigError(f"{where} exists and is not an HDF5 file; refusing to overwrite it "
                          "(remove it or choose another --out)")
    try:
        h5 = h5py.File(path, "r")
    except OSError as error:
        raise ConfigError(f"{where}: cannot read it as HDF5 ({_first_line(error)}); "
                          "refusing to overwrite it") from None
    with h5:
        if h5.attrs.get("format") != FORMAT:
            raise ConfigError(f"{where} is an HDF5 file but not a wbimp sweep file; refusing "
                              "to overwrite it (remove it or choose another --out)")
        version = h5.attrs.get("version")
        if version != FORMAT_VERSION:
            raise ConfigError(f"{where} is a sweep file of format version {version}; this wbimp "
                              f"reads version {FORMAT_VERSION}")
        if h5.attrs.get("sweep") != plan.spec:
            raise ConfigError(f"{where} holds a different sweep specification; resume it with the "
                              "sweep file it was started with, or choose another --out")
        n = len(plan.labels)
        expected = {name: (n, *plan.shape) for name in MAP_ARRAYS}
        expected.update(done=(n,), scenarios=(n,), labels=(n,))
        for name, shape in expected.items():
            if name not in h5 or h5[name].shape != shape:
                raise ConfigError(f"{where}: dataset {name!r} is missing or not of shape {shape}; "
                                  "the file is damaged")
        stored = [_text(s) for s in h5["scenarios"][:]]
        for label, old, new in zip(plan.labels, stored, plan.scenarios):
            if old != new:
                raise ConfigError(
                    f"{where}: variant {label!r} now resolves to another scenario than when the "
                    "file was started (the scenario file, its preset or wbimp's defaults "
                    "changed); choose another --out"
                )
        return h5["done"][:].astype(bool)


def _text(value):
    return value.decode() if isinstance(value, bytes) else str(value)


def _first_line(error):
    text = str(error).strip()
    return text.splitlines()[0] if text else type(error).__name__


def _create(path, plan):
    """Creates the sweep file with every chunk allocated (NaN), all or nothing."""
    import h5py

    from wbimp_drake.analysis.polemap import write_atomically

    try:
        path.parent.mkdir(parents=True, exist_ok=True)
    except OSError as error:
        raise ConfigError(f"--out: cannot create {str(path.parent)!r}: {error.strerror}") from None
    n = len(plan.labels)
    n_m, n_d = plan.shape

    def write(tmp):
        # v108: no superblock consistency flags, so a killed writer leaves a file that
        # opens again; dense attribute storage for long specifications.
        with h5py.File(tmp, "w", libver=("v108", "v108")) as h5:
            h5.attrs["format"] = FORMAT
            h5.attrs["version"] = FORMAT_VERSION
            h5.attrs["sweep"] = plan.spec
            strings = h5py.string_dtype()
            h5.create_dataset("labels", data=np.array(plan.labels, dtype=object), dtype=strings)
            h5.create_dataset(
                "scenarios", data=np.array(plan.scenarios, dtype=object), dtype=strings
            )
            for name in MAP_ARRAYS:
                h5.create_dataset(name, shape=(n, n_m, n_d), dtype="f8", chunks=(1, n_m, n_d),
                                  fillvalue=np.nan, dcpl=_early_allocation(h5py))
            h5.create_dataset("m_adm", shape=(n, n_m), dtype="f8", fillvalue=np.nan)
            h5.create_dataset("d_adm", shape=(n, n_d), dtype="f8", fillvalue=np.nan)
            h5.create_dataset(
                "stiffness", shape=(n, plan.stiffness_size), dtype="f8", fillvalue=np.nan
            )
            h5.create_dataset("marginal_tolerance", shape=(n,), dtype="f8", fillvalue=np.nan)
            h5.create_dataset("done", shape=(n,), dtype=bool, fillvalue=False)

    write_atomically(path, write)


def _early_allocation(h5py):
    dcpl = h5py.h5p.create(h5py.h5p.DATASET_CREATE)
    dcpl.set_alloc_time(h5py.h5d.ALLOC_TIME_EARLY)
    return dcpl


def _write_results(path, plan, results, n_pending, show_progress):
    """Stores each (index, arrays) as it arrives: data, flush, done flag, flush."""
    import h5py

    try:
        h5 = h5py.File(path, "r+")
    except OSError as error:
        raise ConfigError(f"--out {str(path)!r}: cannot open it for writing "
                          f"({_first_line(error)}); is another sweep writing it?") from None
    n = len(plan.labels)
    with h5, tqdm(total=n, initial=n - n_pending, desc="sweep", unit="variant",
                  disable=None if show_progress else True) as progress:
        for index, arrays in results:
            for name in MAP_ARRAYS:
                h5[name][index] = arrays[name]
            h5["m_adm"][index] = arrays["m_adm"]
            h5["d_adm"][index] = arrays["d_adm"]
            stiffness = np.full(plan.stiffness_size, np.nan)
            values = np.atleast_1d(arrays["stiffness"])
            stiffness[: values.size] = values
            h5["stiffness"][index] = stiffness
            h5["marginal_tolerance"][index] = arrays["marginal_tolerance"]
            h5.flush()
            h5["done"][index] = True
            h5.flush()
            progress.update(1)


def _labelled(plan, index, error):
    """A worker's failure, naming the variant."""
    label = plan.labels[index]
    if isinstance(error, ConfigError):
        return ConfigError(f"variant {label!r}: {error}")
    return RuntimeError(f"variant {label!r}: {type(error).__name__}: {error}")


def _local_results(plan, pending):
    for index in pending:
        try:
            arrays = compute_variant(plan.scenarios[index], plan.config.exact)
        except Exception as error:
            raise _labelled(plan, index, error) from error
        yield index, arrays


def _init_worker():
    # Ctrl+C reaches the whole process group: the parent alone handles it.
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    # tqdm's default lock is a multiprocessing semaphore; one made in a spawned worker
    # that is then terminated is reported as leaked. The worker's bars are disabled.
    tqdm.set_lock(threading.RLock())


def _pool_results(plan, pending, workers):
    """Runs the variants on spawned processes (pydrake and fork do not mix)."""
    executor = ProcessPoolExecutor(
        max_workers=workers,
        mp_context=multiprocessing.get_context("spawn"),
        initializer=_init_worker,
    )
    try:
        with _interrupts_ignored():  # the workers start with Ctrl+C ignored
            futures = {
                executor.submit(compute_variant, plan.scenarios[i], plan.config.exact): i
                for i in pending
            }
        yield from _labelled_results(plan, futures, as_completed(futures))
    except BaseException:
        _stop_workers(executor)
        raise
    finally:
        executor.shutdown(wait=True, cancel_futures=True)


@contextlib.contextmanager
def _interrupts_ignored():
    """Ignores SIGINT while the pool spawns its processes, which inherit that.

    A worker that is still importing pydrake when Ctrl+C comes would otherwise die
    with a traceback of its own before its initializer can ignore SIGINT.
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)


def _stop_workers(executor):
    """Ends the pool's processes now rather than after their current variant."""
    if hasattr(executor, "terminate_workers"):  # Python >= 3.14
        executor.terminate_workers()
        return
    # What terminate_workers does: shut down without waiting, then terminate.
    processes = dict(getattr(executor, "_processes", None) or {})
    executor.shutdown(wait=False, cancel_futures=True)
    for process in processes.values():
        try:
            if process.is_alive():
                process.terminate()
        except (ValueError, ProcessLookupError):
            continue


def _connect(address, timeout):
    try:
        from distributed import Client
    except ImportError:
        raise ConfigError(
            "--dask needs dask.distributed: install wbimp-drake[dask]"
        ) from None
    try:
        return Client(address, timeout=timeout, set_as_default=False)
    except (OSError, ValueError, TimeoutError) as error:
        raise ConfigError(
            f"--dask: cannot reach a scheduler at {address!r} within {timeout:g} s "
            f"({_first_line(error)})"
        ) from None


def _dask_results(client, plan, pending):
    from distributed import as_completed as dask_as_completed

    futures = {
        client.submit(compute_variant, plan.scenarios[i], plan.config.exact, pure=False): i
        for i in pending
    }
    try:
        yield from _labelled_results(
            plan, futures, dask_as_completed(list(futures), loop=client.loop)
        )
    except BaseException:
        client.cancel(list(futures))
        raise


def _labelled_results(plan, futures, completed):
    """(variant index, arrays) of each future as it completes (either backend); a
    failed variant raises with its label."""
    for future in completed:
        index = futures[future]
        try:
            arrays = future.result()
        except Exception as error:
            raise _labelled(plan, index, error) from error
        yield index, arrays


def read_sweep(path):
    """The arrays of a sweep file, by dataset name (texts as lists of str)."""
    import h5py

    with h5py.File(path, "r") as h5:
        data = {name: h5[name][()] for name in h5}
        data["labels"] = [_text(s) for s in data["labels"]]
        data["scenarios"] = [_text(s) for s in data["scenarios"]]
        data["sweep"] = _text(h5.attrs["sweep"])
        data["version"] = int(h5.attrs["version"])
    return data


def add_sweep_parser(subparsers):
    """Adds ``wbimp sweep`` to the CLI's subcommands."""
    parser = subparsers.add_parser(
        "sweep",
        help="pole maps over a list of scenario variants, into one resumable HDF5 file",
    )
    parser.add_argument("sweep", metavar="SWEEP.yaml",
                        help="sweep file (see diagrams/sweep_*.yaml)")
    parser.add_argument("--out", required=True, metavar="FILE.h5",
                        help="result file; an unfinished one of the same sweep is continued")
    backend = parser.add_mutually_exclusive_group()
    backend.add_argument("--workers", type=int, metavar="N",
                         help="local worker processes (default: the core count); 1 computes "
                         "in this process")
    backend.add_argument("--dask", metavar="ADDRESS",
                         help="send the variants to this dask.distributed scheduler, e.g. "
                         "tcp://host:8786")
    parser.add_argument("--dask-timeout", type=float, default=10.0, metavar="S",
                        help="seconds to wait for the scheduler (default: 10)")
    parser.add_argument("--max-points", type=int, default=MAX_GRID_POINTS, metavar="N",
                        help="largest grid of one variant, N_m x N_d "
                        f"(default: {MAX_GRID_POINTS:,})")
    return parser


def run_sweep_command(args):
    """``wbimp sweep``: runs the sweep and prints one line of what it did."""
    config = load_sweep_config(args.sweep)
    try:
        result = run_sweep(
            config, args.out, workers=args.workers, dask_address=args.dask,
            dask_timeout=args.dask_timeout, max_points=args.max_points,
        )
    except KeyboardInterrupt:
        done = _done_count(args.out)
        if done is not None:
            print(f"wbimp sweep: {done[0]} of {done[1]} variants are saved in {args.out}; "
                  "run the same command again to continue", file=sys.stderr)
        raise
    print(result.summary())
    return 0


def _done_count(path):
    import h5py

    try:
        with h5py.File(path, "r") as h5:
            done = h5["done"][:]
            return int(done.sum()), done.size
    except (OSError, KeyError):
        return None
