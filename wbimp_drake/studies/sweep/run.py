"""Running a sweep: plan, lock, check or create the file, compute what is pending.

Pending variants of one computation (``SweepPlan.computed_as``) are computed once and
written to each of them. A variant whose twin the file already holds is computed again
rather than copied from the file: the same scenario gives the same arrays bit for bit,
and the file is only ever written from computed results.
"""

import contextlib
import dataclasses
import os
import time
from pathlib import Path

import numpy as np

from wbimp_drake.common.errors import ConfigError
from wbimp_drake.common.validation import require_count
from wbimp_drake.output.files import parent_folders
import wbimp_drake.studies.sweep.backends as backends
import wbimp_drake.studies.sweep.store as store
from wbimp_drake.studies.sweep.plan import plan_sweep
from wbimp_drake.studies.sweep.spec import SweepConfig


@dataclasses.dataclass
class SweepResult:
    """What one call of :func:`run_sweep` did."""

    path: Path
    computed: int  # variants computed (and written) by this call
    already_done: int  # variants the file held when it started
    total: int
    wall_time: float  # s
    backend: str
    computations: int  # distinct computations of this call (``computed`` less the twins)

    def summary(self) -> str:
        distinct = ""
        if self.computations < self.computed:
            distinct = f" ({self.computations} distinct)"
        return (
            f"wrote {self.path}: {self.computed} variants computed now{distinct}, "
            f"{self.already_done} already done, {self.total} in all ({self.backend}); wall "
            f"time {self.wall_time:.1f} s"
        )


def run_sweep(config: SweepConfig, out_path: str | Path, *, workers: int | None = None,
              dask_address: str | None = None, dask_timeout: float = 10.0,
              max_points: int | None = None, show_progress: bool = True) -> SweepResult:
    """Computes the sweep's pole maps into ``out_path``, resuming an unfinished file.

    Everything is checked before anything is written: the sweep (:func:`plan_sweep`),
    the arguments, the output path and, for an existing file, that it holds this
    same sweep undamaged. The sweep holds the file's lock throughout; a second
    writer fails at once.

    Args:
        config: a SweepConfig.
        out_path: the HDF5 file; created, or resumed if it holds this same sweep.
        workers: local processes (default os.cpu_count()); 1 computes in this process.
        dask_address: a dask.distributed scheduler to send the variants to instead.
        dask_timeout: seconds to wait for the scheduler, and for a worker while it
            has none (then the sweep stops: what is done is saved).
        max_points: the largest N_m x N_d accepted for a variant (None: the default).
    """
    from wbimp_drake.output.files import output_file

    start = time.perf_counter()
    _check_arguments(workers, dask_address, dask_timeout)
    plan = plan_sweep(config, max_points=max_points)
    out_path = output_file(out_path)
    with parent_folders(out_path), store.SweepLock(out_path):
        store.remove_stale_creations(out_path)
        if out_path.exists():
            done = store.check_existing(out_path, plan)
        else:
            done = np.zeros(len(plan.labels), bool)
        pending = [i for i in range(len(plan.labels)) if not done[i]]
        backend = _compute(out_path, plan, pending, workers, (dask_address, dask_timeout),
                           show_progress)
    return SweepResult(
        path=out_path,
        computed=len(pending),
        already_done=len(plan.labels) - len(pending),
        total=len(plan.labels),
        wall_time=time.perf_counter() - start,
        backend=backend,
        computations=len(plan.to_compute(pending)),
    )


def _compute(out_path, plan, pending, workers, dask, show_progress):
    """Creates the file if it is new, computes ``pending`` into it; returns the
    backend's description. ``dask`` is (address or None, timeout)."""
    client, quiet = None, contextlib.nullcontext()
    if dask[0] is not None and pending:
        client = backends.connect(*dask)
        quiet = backends.quiet_dask_logs()
    try:
        with quiet, contextlib.closing(client) if client else contextlib.nullcontext():
            if not out_path.exists():
                store.create(out_path, plan)
            backend, results = _backend(plan, plan.to_compute(pending), workers, client, dask)
            store.write_results(out_path, plan, plan.shared(results, pending), len(pending),
                                show_progress)
    except backends.DaskStopped as error:
        saved = store.saved_count(out_path) or (0, len(plan.labels))
        raise ConfigError(f"{error}; {saved[0]} of {saved[1]} variants are saved in "
                          f"{str(out_path)!r}, resume with the same command once the "
                          "cluster has a worker") from None
    return backend


def _check_arguments(workers, dask_address, dask_timeout):
    if workers is not None:
        require_count(workers, "--workers")
    if dask_address is not None and workers is not None:
        raise ConfigError("--workers and --dask exclude each other")
    if isinstance(dask_timeout, bool) or not isinstance(dask_timeout, (int, float)) or not (
        0 < dask_timeout < float("inf")
    ):
        raise ConfigError(f"--dask-timeout must be a number of seconds > 0, got {dask_timeout!r}")


def _backend(plan, pending, workers, client, dask):
    """(its description, the results generator) of the backend that computes ``pending``
    (distinct computations); ``dask`` is (address, timeout)."""
    if client is not None:
        return f"dask at {dask[0]}", backends.dask_results(client, plan, pending, *dask)
    n = min(workers or os.cpu_count() or 1, max(len(pending), 1))
    if n > 1:
        return f"{n} worker processes", backends.pool_results(plan, pending, n)
    backend = "in-process" if pending else "nothing left to do"
    return backend, backends.local_results(plan, pending)
