import contextlib
import fcntl
import hashlib
import os
import pickle
import sys
import tempfile
from pathlib import Path

import pytest
from hypothesis import HealthCheck, settings
from numba.core.compiler_lock import global_compiler_lock
from numba.core.dispatcher import Dispatcher

import planar_arm
from wbimp_drake.robot.config import RobotConfig
from wbimp_drake.robot.model import RobotPlants

# Deterministic runs: numba compiles on first use, in the foreground, as the fast path
# asks (common/jit_cache.py). test_jit_cache.py and test_warm_up.py test the tiers of
# the default mode, in processes and caches of their own.
os.environ["WBIMP_NUMBA_BACKGROUND"] = "0"


def _compiled_once(compile_signature):
    """numba's Dispatcher.compile, one process at a time per cached function.

    The xdist workers start on the same tests and would each compile the same kernels
    (tens of seconds of CPU apiece) into one cache. Under a file lock per cache index,
    the second waits and numba's compile then loads what the first saved. Only the
    outermost compile locks (a nested one runs inside it), so no holder waits for
    another lock; numba's compiler lock is taken first, so the threads of one process
    never contend for the file.
    """
    depth = [0]

    def compile_locked(dispatcher, sig):
        index = getattr(getattr(dispatcher, "_cache", None), "_cache_file", None)
        with global_compiler_lock:
            if depth[0] or index is None:  # nested, or a function numba does not cache
                return compile_signature(dispatcher, sig)
            name = hashlib.sha1(index._index_path.encode()).hexdigest()
            _COMPILE_LOCKS.mkdir(parents=True, exist_ok=True)
            with open(_COMPILE_LOCKS / name, "w") as lock:
                fcntl.flock(lock, fcntl.LOCK_EX)
                depth[0] += 1
                try:
                    return compile_signature(dispatcher, sig)
                finally:
                    depth[0] -= 1

    return compile_locked


_COMPILE_LOCKS = Path(tempfile.gettempdir()) / "wbimp-tests-numba-compile-locks"
Dispatcher.compile = _compiled_once(Dispatcher.compile)

settings.register_profile(
    "default",
    deadline=None,
    max_examples=40,
    suppress_health_check=[HealthCheck.too_slow],
)
settings.register_profile("thorough", deadline=None, max_examples=400)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "default"))


def pytest_collection_modifyitems(items):
    """The tests marked ``starts_first`` first (each worker collects the same order):
    started last, one would keep one worker busy while the other idles. Only tests
    that compile in a cache of their own: one that needs the suite's kernels would
    compile them again beside the first worker, and take longer."""
    items.sort(key=lambda item: item.get_closest_marker("starts_first") is None)


@pytest.fixture(scope="session")
def arm_robot(tmp_path_factory):
    """The symbolic-model robot of tests/planar_arm.py, as the controllers' RobotPlants."""
    path = planar_arm.write_urdf(tmp_path_factory.mktemp("planar_arm"))
    return RobotPlants(
        RobotConfig(
            model=path,
            base_joints=["base_planar"],
            tcp_frame="tcp",
            posture=[0.0, 0.0, 0.0, 0.3, -0.4],
        )
    )


@pytest.fixture(scope="session")
def linear3dof_sweep():
    """The default scenario's 3-DOF linear robot loop (tests/linear3dof_analytic.py) at
    its nominal posture, as an AdmittanceSweep (loop, context, pole filter). Shared:
    a test that moves the state works on a clone of the context."""
    from wbimp_drake.analysis.admittance_sweep import AdmittanceSweep
    from wbimp_drake.scenario.schema import Scenario

    return AdmittanceSweep(Scenario())


def is_png(path):
    """Whether ``path`` holds a non-trivial PNG image."""
    data = path.read_bytes()
    return len(data) > 1000 and data.startswith(b"\x89PNG\r\n\x1a\n")


@pytest.fixture
def closed_figures(monkeypatch):
    """The matplotlib figures closed during a test (the output modules close each
    figure they save), kept for inspecting their axes."""
    import matplotlib.pyplot as plt

    closed = []
    close = plt.close

    def keep(figure=None):
        closed.append(figure)
        close(figure)

    monkeypatch.setattr(plt, "close", keep)
    return closed


@contextlib.contextmanager
def _printed_to(out_path, err_path):
    """What Python and every process it starts print to stdout and stderr, into two files."""
    sys.stdout.flush()
    sys.stderr.flush()
    saved = os.dup(1), os.dup(2)
    with open(out_path, "w") as out, open(err_path, "w") as err:
        os.dup2(out.fileno(), 1)
        os.dup2(err.fileno(), 2)
        try:
            with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
                yield
        finally:
            out.flush()
            err.flush()
            os.dup2(saved[0], 1)
            os.dup2(saved[1], 2)
            os.close(saved[0])
            os.close(saved[1])


def _compile_fast_path():
    """The warm-up's runs (studies/warm_up.py) in this process, under the compile lock:
    the reproduction's two pool workers would each compile the same kernels at once,
    and now load them from numba's cache."""
    from wbimp_drake.loop.simulation import simulate
    from wbimp_drake.studies.warm_up import warm_up_runs

    for _, scenario, fast in warm_up_runs():
        simulate(scenario, fast=fast)


@pytest.fixture(scope="session")
def small_reproduction(tmp_path_factory, worker_id):
    """``wbimp reproduce --quick`` of tests/small_manifest.py's SMALL with its worker
    pool, run once a session (the first xdist worker to ask runs it, the others wait):
    (its out folder, the claim groups it returned, what it and its workers printed
    as (stdout, stderr))."""
    from small_manifest import SMALL
    from wbimp_drake.studies.reproduce import reproduce

    shared = tmp_path_factory.getbasetemp()
    if worker_id != "master":  # the session's folder, above each worker's own
        shared = shared.parent
    root = shared / "small_reproduction"
    root.mkdir(exist_ok=True)
    out, done = root / "out", root / "groups.pickle"
    with open(root / "lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        if not done.exists():
            _compile_fast_path()
            with _printed_to(root / "stdout", root / "stderr"):
                groups = reproduce(out, quick=True, manifest=SMALL)
            done.write_bytes(pickle.dumps(groups))
    printed = (root / "stdout").read_text(), (root / "stderr").read_text()
    return Path(out), pickle.loads(done.read_bytes()), printed
