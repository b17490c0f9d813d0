"""Benchmark: one sweep on a local Dask cluster of one worker against one of two.

Each cluster (``distributed.LocalCluster``, one single-threaded worker process per
core asked, Dask's profiler off) first imports the toolkit on every worker, so that
the timing is the sweep's, not the workers' start. Both sweeps write their own HDF5
file; the result arrays of the two files are compared bit for bit. Prints one JSON
line: the wall time of each, their ratio, and whether the arrays are identical.

    python scripts/bench_dask.py                       # Justin's model-error sweep
    python scripts/bench_dask.py --sweep diagrams/sweep_justin_postures.yaml
"""

import argparse
import importlib
import json
import os
import tempfile
import time
from pathlib import Path

import numpy as np

from wbimp_drake.studies.sweep.run import run_sweep
from wbimp_drake.studies.sweep.spec import load_sweep_config
from wbimp_drake.studies.sweep.store import RESULT_ARRAYS, read_sweep

DEFAULT_SWEEP = Path(__file__).resolve().parent.parent / "diagrams" / "sweep_justin_model_error.yaml"


def _import_toolkit():
    # What a variant imports (pydrake, the law, the loop): the timing is the sweep's.
    for module in ("wbimp_drake.analysis.polemap", "wbimp_drake.scenario.schema"):
        importlib.import_module(module)


def timed_sweep(sweep_path: Path, out_path: Path, workers: int) -> float:
    """Wall time (s) of the sweep on a fresh local cluster of ``workers`` workers."""
    import distributed

    with distributed.LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as cluster, \
            distributed.Client(cluster) as client:
        client.run(_import_toolkit)
        start = time.perf_counter()
        run_sweep(load_sweep_config(sweep_path), out_path,
                  dask_address=cluster.scheduler_address, show_progress=False)
        return time.perf_counter() - start


def identical_results(first: Path, second: Path) -> bool:
    """Whether the two files' result arrays are equal bit for bit (NaN where NaN)."""
    a, b = read_sweep(first), read_sweep(second)
    return all(np.array_equal(a[name], b[name], equal_nan=True) for name in RESULT_ARRAYS)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sweep", type=Path, default=DEFAULT_SWEEP, help="a sweep YAML")
    args = parser.parse_args()
    os.environ["DASK_DISTRIBUTED__WORKER__PROFILE__ENABLED"] = "False"
    with tempfile.TemporaryDirectory() as folder:
        files = {workers: Path(folder) / f"workers_{workers}.h5" for workers in (1, 2)}
        seconds = {workers: timed_sweep(args.sweep, path, workers) for workers, path in files.items()}
        identical = identical_results(files[1], files[2])
    print(json.dumps({
        "sweep": str(args.sweep), "variants": len(load_sweep_config(args.sweep).variant_labels()),
        "wall_s_1_worker": round(seconds[1], 2), "wall_s_2_workers": round(seconds[2], 2),
        "speedup": round(seconds[1] / seconds[2], 3), "bit_identical": identical,
        "cpu_count": os.cpu_count(),
    }))


if __name__ == "__main__":
    main()
