"""Whether numba's cache holds the compiled float path, and its warm-up in the background.

Compiling the kernels of the fast simulation (common/jit.py, ``cache=True``) costs
tens of seconds of CPU once per machine and per change of their source; loading
them from numba's cache, a fraction of a second. So that no fresh process waits for
the compiler, the simulation is tiered (docs/architecture.md, section 9):

- :func:`compiled_path_ready` says whether the compiled kernels can be called
  without compiling: the warm-up has stamped numba's cache with this process's
  :func:`cache_key`, or this process found them ready before (what it has compiled
  or loaded stays compiled).
- Until then, build_simulation builds the scalar-convertible Drake loop of
  loop/closed_loop.py instead of the fast path (equal to it to rounding), with the
  impedance law in numpy (the controller asks here too), and :func:`start_warm_up`
  starts one detached, nice'd process, ``python -m wbimp_drake warm-up``,
  which compiles the fast path by tiny simulations and then writes the stamp. A
  lock file (flock) keeps it to one at a time per cache; the processes that find it
  locked run the Drake loop meanwhile.

The stamp, its lock and the warm-up's log sit in the directory where numba caches
this package's kernels (NUMBA_CACHE_DIR if set, else ``__pycache__`` or, where the
package cannot be written, a user cache directory). ``WBIMP_NUMBA_BACKGROUND=0``
compiles on first use instead, in the foreground (the test suite's mode);
``WBIMP_NUMBA=0`` runs the law in numpy (common/jit.py), with no tiers either.
"""

import dataclasses
import fcntl
import functools
import inspect
import json
import logging
import os
import subprocess
import sys
from collections.abc import Callable, Iterable
from pathlib import Path
from types import ModuleType

import numba

from wbimp_drake.common import jit, small_linalg

BACKGROUND_VARIABLE = "WBIMP_NUMBA_BACKGROUND"

# The source files whose code numba compiles into the fast path's kernels: each
# module that defines kernels registers here (compiled_from). numba's own index of a
# kernel keys on its file alone; the stamp keys on all of them.
_COMPILED_SOURCES = set()


def compiled_from(*sources: ModuleType | Callable | str) -> None:
    """Registers what numba compiles into the kernels: modules, functions (by their
    source file) or paths. A module calls it as it defines its kernels."""
    for source in sources:
        path = source if isinstance(source, str) else inspect.getsourcefile(source)
        _COMPILED_SOURCES.add(str(Path(path).resolve()))


# jit's overloads, and small_linalg's loops they call, are compiled into every kernel.
compiled_from(jit, small_linalg)

logger = logging.getLogger(__name__)


@dataclasses.dataclass
class _ProcessState:
    ready: bool = False  # the kernels were found ready: they stay so in this process
    told: bool = False  # the user has read why runs take the Drake loop
    warm_up: subprocess.Popen | None = None  # the warm-up this process started


_PROCESS = _ProcessState()


def background_mode() -> bool:
    """Whether a cold cache is compiled in the background (the default), not on first
    use in the foreground (nor where numba cannot cache: each process compiles)."""
    return (jit.COMPILED and os.environ.get(BACKGROUND_VARIABLE, "1") != "0"
            and cache_directory() is not None)


def compiled_path_ready(*, start: bool = False) -> bool:
    """Whether the compiled kernels can be called now without compiling them.

    Always in the foreground mode (they compile on first use). ``start``: if they
    are not, start the warm-up (:func:`start_warm_up`) and say so once.
    """
    if _PROCESS.ready or not background_mode():
        return True
    if _PROCESS.warm_up is not None:
        _PROCESS.warm_up.poll()  # reaps it once it has finished
    stamp = trusted_stamp()
    if stamp is not None:
        if stamp.get("ok"):
            _PROCESS.ready = True
            return True
        _tell_once(f"numba's warm-up of the fast path failed (see {stamp_path('log')})")
        return False
    if start:
        started = start_warm_up()
        _tell_once("numba is compiling the fast path in the background" if started else
                   "another process is compiling the fast path")
    return False


def trusted_stamp() -> dict | None:
    """The stamp if its key is this process's (:func:`read_stamp`), else None."""
    stamp = read_stamp()
    return stamp if stamp is not None and _trusted(stamp.get("key")) else None


def _trusted(key):
    """Whether a stamp's key is this process's: every source it lists is unchanged,
    and it lists every kernel source this process has loaded (a module the warm-up
    did not compile makes it stale)."""
    try:
        listed = [path for path, _, _ in key["sources"]]
        return key == cache_key(also=listed)
    except (KeyError, TypeError, ValueError, OSError):  # OSError: a listed source is gone
        return False


def _tell_once(why):
    if not _PROCESS.told:
        _PROCESS.told = True
        logger.warning(
            "wbimp: %s; until it is done, simulations run the scalar-convertible Drake loop (the "
            "same results, slower). %s=0 compiles in the foreground instead.",
            why, BACKGROUND_VARIABLE)


def kernel_sources() -> tuple[str, ...]:
    """The source files registered by compiled_from so far, by absolute path."""
    return tuple(sorted(_COMPILED_SOURCES))


@functools.cache
def _cpu():
    """The CPU numba compiles for (its cache keys on it too)."""
    from numba.core.registry import cpu_target

    return list(cpu_target.target_context.codegen().magic_tuple())


def cache_key(also: Iterable[str] = ()) -> dict:
    """What a stamp must hold to be trusted: numba's and Python's versions, the CPU,
    and the kernels' source files (kernel_sources and ``also``) by path, mtime and
    size (what numba's index keys on). An edited source, another Python or another
    numba makes a stamp stale."""
    sources = []
    for path in sorted(set(kernel_sources()) | set(also)):
        stat = os.stat(path)
        sources.append([path, stat.st_mtime_ns, stat.st_size])
    return {"numba": numba.__version__, "python": sys.version, "cpu": _cpu(), "sources": sources}


def _probe():
    """Never called: numba's cache locator tells where it would store this module's kernels."""


@functools.cache
def cache_directory() -> Path | None:
    """Where numba caches this package's kernels; None where numba cannot cache."""
    try:
        return Path(numba.njit(cache=True)(_probe)._cache._cache_path)
    except (RuntimeError, AttributeError):
        return None


def stamp_path(suffix: str = "json") -> Path | None:
    """The warm-up's stamp (``json``), lock (``lock``) or log (``log``) file of this
    Python (one per interpreter version: a 3.11 and a 3.12 share the cache
    directory)."""
    directory = cache_directory()
    if directory is None:
        return None
    return directory / f"wbimp_fast_path.{sys.implementation.cache_tag}.{suffix}"


def read_stamp() -> dict | None:
    """The stamp's content (the key and what the warm-up reports), or None if there
    is none."""
    try:
        return json.loads(stamp_path().read_text())
    except (AttributeError, OSError, ValueError):  # AttributeError: no cache directory
        return None


def warm_up_command() -> list[str]:
    """The warm-up's command line: ``wbimp warm-up`` of this package, run by this Python."""
    return [sys.executable, "-m", __name__.partition(".")[0], "warm-up"]


def start_warm_up() -> bool:
    """Starts the warm-up unless one runs already; whether it started.

    The lock is taken here and handed to the warm-up process, which holds it until
    it exits: a second process (or this one again) finds it taken.
    """
    lock_path = stamp_path("lock")
    lock_path.parent.mkdir(parents=True, exist_ok=True)
    with open(lock_path, "a") as lock:
        try:
            fcntl.flock(lock, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            return False
        with open(stamp_path("log"), "w") as log:
            _PROCESS.warm_up = subprocess.Popen(
                warm_up_command(), pass_fds=(lock.fileno(),),
                stdin=subprocess.DEVNULL, stdout=log, stderr=subprocess.STDOUT,
                start_new_session=True, env=dict(os.environ, **{BACKGROUND_VARIABLE: "0"}),
            )
    return True
