"""Where variants are computed (wbimp_drake/studies/sweep/backends.py): the process pool
and Dask give the in-process arrays bit for bit; a bad Dask server fails in one line
within --dask-timeout."""

import re
import socket
import subprocess
import sys
import threading
import time

import pytest

from sweep_files import assert_same_results
from sweep_files import duplicates_file, duplicates_in_one_go  # noqa: F401 (fixtures)
from sweep_files import in_process, sweep_file  # noqa: F401 (fixtures)
from wbimp_drake import cli
from wbimp_drake.common.errors import ConfigError
from wbimp_drake.studies.sweep import backends, load_sweep_config, read_sweep, run_sweep


def test_process_pool_gives_bit_identical_arrays(sweep_file, in_process, tmp_path):
    result = run_sweep(load_sweep_config(sweep_file), tmp_path / "pool.h5", workers=2,
                       show_progress=False)
    assert result.backend == "2 worker processes"
    assert_same_results(read_sweep(tmp_path / "pool.h5"), in_process)


def test_dask_cluster_gives_bit_identical_arrays(sweep_file, in_process, tmp_path):
    import distributed

    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as cluster:
        result = run_sweep(load_sweep_config(sweep_file), tmp_path / "dask.h5",
                           dask_address=cluster.scheduler_address, show_progress=False)
    assert result.backend.startswith("dask at tcp://")
    assert_same_results(read_sweep(tmp_path / "dask.h5"), in_process)


@pytest.mark.parametrize("backend", ["pool", "dask"])
def test_variants_of_one_computation_get_its_arrays_on_every_backend(
        duplicates_file, duplicates_in_one_go, tmp_path, backend):
    # 4 computations for 7 variants; their results come back in any order.
    out = tmp_path / f"{backend}.h5"
    config = load_sweep_config(duplicates_file)
    if backend == "pool":
        result = run_sweep(config, out, workers=3, show_progress=False)
        assert result.backend == "3 worker processes"
    else:
        import distributed

        with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                      dashboard_address=None) as cluster:
            result = run_sweep(config, out, dask_address=cluster.scheduler_address,
                               show_progress=False)
    assert (result.computed, result.computations) == (7, 4)
    assert_same_results(read_sweep(out), duplicates_in_one_go)


def test_a_failing_variant_is_named(sweep_file, tmp_path, monkeypatch):
    def failing(scenario_yaml, exact=False):
        raise RuntimeError("no luck")

    monkeypatch.setattr(backends, "compute_variant", failing)
    with pytest.raises(RuntimeError, match="^variant 'variant_0': RuntimeError: no luck$"):
        run_sweep(load_sweep_config(sweep_file), tmp_path / "out.h5", workers=1,
                  show_progress=False)


class FakeServer:
    """A TCP server on 127.0.0.1 that accepts and then stays silent, or answers garbage."""

    def __init__(self, reply):
        self.reply = reply
        self.socket = socket.create_server(("127.0.0.1", 0))
        self.socket.settimeout(0.2)
        self.address = f"tcp://127.0.0.1:{self.socket.getsockname()[1]}"
        self.connections = []
        self.stop = threading.Event()
        self.thread = threading.Thread(target=self._serve, daemon=True)

    def _serve(self):
        while not self.stop.is_set():
            try:
                connection, _ = self.socket.accept()
            except OSError:
                continue
            self.connections.append(connection)
            if self.reply:
                connection.sendall(self.reply)

    def __enter__(self):
        self.thread.start()
        return self

    def __exit__(self, *exc):
        self.stop.set()
        self.thread.join(5.0)
        for connection in self.connections:
            connection.close()
        self.socket.close()


@pytest.fixture(scope="module")
def distributed_imported():
    """dask.distributed imported before a test times its probe: the first import takes
    seconds on a busy machine, and the bound is on the probe."""
    import distributed

    return distributed.__version__


@pytest.mark.parametrize(
    "reply, message",
    [
        (None, r"--dask: cannot reach a scheduler at '{address}' within 2 s \(no answer\)"),
        (b"HTTP/1.1 400 Bad Request\r\nContent-Length: 0\r\n\r\n" * 20,
         r"--dask: the server at '{address}' does not answer as a dask scheduler"),
    ],
    ids=["silent", "garbage"],
)
def test_a_bad_dask_server_fails_in_one_line_within_the_timeout(
        sweep_file, tmp_path, capsys, distributed_imported, reply, message):
    out = tmp_path / "out.h5"
    with FakeServer(reply) as server:
        start = time.perf_counter()
        status = cli.main(["sweep", str(sweep_file), "--out", str(out), "--dask", server.address,
                           "--dask-timeout", "2"])
        elapsed = time.perf_counter() - start
        assert server.connections  # it was reached
    assert status == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1, err
    assert re.fullmatch(f"wbimp sweep: error: {message.format(address=server.address)}.*\n", err)
    assert "EiB" not in err
    # Planning the 4 variants takes well under a second; the probe is bounded by 2 s.
    assert elapsed < 6.0
    assert sorted(tmp_path.iterdir()) == []


@pytest.mark.parametrize(
    "address, message",
    [
        ("not a url", r"cannot reach a scheduler at 'not a url' within 2 s \(.*port.*\)"),
        ("tcp://127.0.0.1:1", r"cannot reach a scheduler at 'tcp://127.0.0.1:1' within 2 s"),
    ],
    ids=["not_a_url", "unreachable_port"],
)
def test_a_bad_dask_address_fails_within_the_timeout(
        sweep_file, tmp_path, distributed_imported, address, message):
    out = tmp_path / "sub" / "out.h5"
    start = time.perf_counter()
    with pytest.raises(ConfigError, match="--dask: " + message) as error:
        run_sweep(load_sweep_config(sweep_file), out, dask_address=address, dask_timeout=2.0,
                  show_progress=False)
    assert "\n" not in str(error.value)
    assert time.perf_counter() - start < 5.0
    assert not out.parent.exists()  # the directory it made for --out is gone again


def _import_seconds():
    start = time.perf_counter()
    subprocess.run([sys.executable, "-c", "import wbimp_drake.studies.sweep.run, dask.distributed"],
                   check=True, timeout=60)
    return time.perf_counter() - start


def test_not_a_url_exits_at_once_without_a_client_traceback(sweep_file, tmp_path):
    imports_before = _import_seconds()
    start = time.perf_counter()
    done = subprocess.run(
        [sys.executable, "-m", "wbimp_drake.cli", "sweep", str(sweep_file), "--out",
         str(tmp_path / "out.h5"), "--dask", "not a url", "--dask-timeout", "3"],
        capture_output=True, text=True, timeout=60,
    )
    elapsed = time.perf_counter() - start
    assert done.returncode == 2
    assert done.stderr.count("\n") == 1 and "Traceback" not in done.stderr, done.stderr
    assert "cannot reach a scheduler at 'not a url'" in done.stderr
    # No 22 s Client teardown: within a few seconds of what the imports alone take on
    # this machine, measured before and after (a fixed bound fails on a busy one).
    assert elapsed < 2.0 * max(imports_before, _import_seconds()) + 8.0, elapsed


def test_random_robots_get_the_same_verdicts_on_a_dask_cluster(tmp_path):
    """scripts/random_robots.py --dask: the robots' verdicts as on this process (the
    call to the Dask backend once lacked the scheduler's address and timeout)."""
    import distributed

    from wbimp_drake.studies.robustness import random_robot_plan, random_robot_results

    plan = random_robot_plan(tmp_path, 2, 0)
    here = sorted(random_robot_results(plan))
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=False,
                                  dashboard_address=None) as cluster, distributed.Client(cluster) as client:
        there = sorted(random_robot_results(plan, client=client, address=cluster.scheduler_address,
                                            timeout=10.0))
    assert there == here and len(here) == 2
