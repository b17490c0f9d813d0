"""Where a sweep's variants are computed: in this process, a spawned pool, or Dask.

Every backend gets each variant's resolved scenario as YAML text
(:func:`compute_variant`), so the workers read no files and all three compute
exactly the same thing. Each yields (variant index, arrays) as variants finish; a
failed variant raises with its label.
"""

import asyncio
import contextlib
import logging
import multiprocessing
import signal
import sys
import threading
import time
import typing
from concurrent.futures import ProcessPoolExecutor, as_completed

from tqdm import tqdm

from wbimp_drake.common.errors import ConfigError
from wbimp_drake.studies.sweep.plan import SweepPlan


class DaskClient(typing.Protocol):
    """What a sweep uses of a dask.distributed Client (dask is optional: imported only
    for --dask)."""

    status: str
    loop: typing.Any
    scheduler: typing.Any

    def submit(self, function: typing.Callable[..., typing.Any], *args: typing.Any,
               **kwargs: typing.Any) -> typing.Any: ...

    def cancel(self, futures: list) -> None: ...

    def sync(self, function: typing.Callable[..., typing.Any], *args: typing.Any,
             **kwargs: typing.Any) -> typing.Any: ...


# (variant index, its PoleMap.arrays()) as the variants finish.
Results = typing.Iterator[tuple[int, dict]]

# A Dask worker with several threads runs tasks side by side in one process; two
# closed loops linearized at once on two threads crash pydrake (a segfault in a
# context's copy was seen). One variant at a time per process.
_ONE_VARIANT_AT_A_TIME = threading.Lock()


def compute_variant(scenario_yaml: str, exact: bool = False) -> dict:
    """One variant's pole maps, from its resolved scenario (the workers' task); one
    at a time in a process, whatever its number of threads.

    Returns:
        PoleMap.arrays() of the variant: grid axes, both maps, stiffness, tolerance.
    """
    from pydrake.common.yaml import yaml_load_typed

    from wbimp_drake.analysis.polemap import compute_polemap
    from wbimp_drake.scenario.schema import Scenario

    with _ONE_VARIANT_AT_A_TIME:
        scenario = yaml_load_typed(schema=Scenario, data=scenario_yaml).validate()
        return compute_polemap(scenario, exact=exact, show_progress=False).arrays()


def _labelled(plan, index, error):
    """A worker's failure, naming the variant."""
    label = plan.labels[index]
    if isinstance(error, ConfigError):
        return ConfigError(f"variant {label!r}: {error}")
    return RuntimeError(f"variant {label!r}: {type(error).__name__}: {error}")


def local_results(plan: SweepPlan, pending: typing.Iterable[int]) -> Results:
    """Computes the variants one after the other in this process."""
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


def spawned_pool(workers: int) -> ProcessPoolExecutor:
    """A pool of ``workers`` spawned processes (pydrake and fork do not mix) that leave
    Ctrl+C to their parent."""
    return ProcessPoolExecutor(
        max_workers=workers, mp_context=multiprocessing.get_context("spawn"), initializer=_init_worker
    )


def pool_results(plan: SweepPlan, pending: typing.Iterable[int], workers: int) -> Results:
    """Runs the variants on spawned processes."""
    executor = spawned_pool(workers)
    try:
        with interrupts_ignored():  # the workers start with Ctrl+C ignored
            futures = {
                executor.submit(compute_variant, plan.scenarios[i], plan.config.exact): i
                for i in pending
            }
        yield from _labelled_results(plan, futures, as_completed(futures))
    except BaseException:
        stop_workers(executor)
        raise
    finally:
        executor.shutdown(wait=True, cancel_futures=True)


@contextlib.contextmanager
def interrupts_ignored() -> typing.Iterator[None]:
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


def stop_workers(executor: ProcessPoolExecutor) -> None:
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


def connect(address: str, timeout: float) -> DaskClient:
    """A dask.distributed Client of the scheduler at ``address``, or a one-line ConfigError.

    The scheduler is first asked who it is, on a thread bounded by ``timeout``: a
    server that never answers, answers in another protocol, or is not there fails
    within the timeout, and no Client is made (whose half-built state would be
    reported again when it is collected).
    """
    try:
        from distributed import Client
    except ImportError:
        raise ConfigError("--dask needs dask.distributed: install wbimp-drake[dask]") from None
    reached = f"--dask: cannot reach a scheduler at {address!r} within {timeout:g} s"
    outcome = {}

    def probe() -> None:
        try:
            outcome["reply"] = asyncio.run(asyncio.wait_for(_identity(address, timeout), timeout))
        except BaseException as error:  # noqa: BLE001 (reported in this thread's caller)
            outcome["error"] = error

    thread = threading.Thread(target=probe, name="wbimp-dask-probe", daemon=True)
    thread.start()
    thread.join(timeout + 1.0)
    if thread.is_alive() or isinstance(outcome.get("error"), (TimeoutError, asyncio.TimeoutError)):
        raise ConfigError(f"{reached} (no answer)")
    if "error" in outcome:
        error = outcome["error"]
        if isinstance(error, (OSError, ValueError, TypeError)):
            raise ConfigError(f"{reached} ({_first_line(error)})")
        raise ConfigError(f"--dask: the server at {address!r} does not answer as a dask "
                          f"scheduler ({type(error).__name__})")
    reply = outcome.get("reply")
    if not isinstance(reply, dict) or reply.get("type") != "Scheduler":
        raise ConfigError(f"--dask: the server at {address!r} does not answer as a dask "
                          "scheduler")
    try:
        return Client(address, timeout=timeout, set_as_default=False)
    except (OSError, ValueError, TimeoutError) as error:
        raise ConfigError(f"{reached} ({_first_line(error)})") from None


async def _identity(address, timeout):
    """The scheduler's answer to the ``identity`` request of the dask protocol."""
    from distributed.comm import connect as dask_connect

    comm = await dask_connect(address, timeout=timeout)
    try:
        await comm.write({"op": "identity"})
        return await comm.read()
    finally:
        comm.abort()


def _first_line(error):
    text = str(error).strip()
    return text.splitlines()[0] if text else type(error).__name__


class DaskStopped(ConfigError):
    """The Dask cluster cannot go on: no worker within the timeout, or the scheduler lost."""


_POLL_S = 0.2  # how often a waiting sweep looks for results and workers


def dask_results(client: DaskClient, plan: SweepPlan, pending: typing.Iterable[int], address: str,
                 timeout: float) -> Results:
    """Sends the variants to the scheduler of ``client``.

    While the scheduler has no worker, says so once on stderr and waits at most
    ``timeout`` seconds for one; then, or when the scheduler is lost, raises
    DaskStopped (the results yielded so far are the caller's to keep).
    """
    from distributed import as_completed as dask_as_completed

    futures = {
        client.submit(compute_variant, plan.scenarios[i], plan.config.exact, pure=False): i
        for i in pending
    }
    completed = dask_as_completed(list(futures), loop=client.loop)
    remaining, since = len(futures), (None, None)
    try:
        while remaining:
            done = completed.next_batch(block=False)
            if any(future.cancelled() for future in done):
                raise DaskStopped(f"--dask: lost the scheduler at {address!r} (its variants "
                                  "were cancelled)")
            yield from _labelled_results(plan, futures, done,
                                         fetch=lambda future: _fetch(future, address, timeout))
            remaining -= len(done)
            if remaining and not done:
                since = _check_workers(client, address, timeout, since)
                time.sleep(_POLL_S)
    except BaseException:
        with contextlib.suppress(Exception):
            client.cancel(list(futures))
        raise


def _check_workers(client, address, timeout, since):
    """``since``, updated: when the scheduler's workers went missing, and when it stopped
    answering (each None while it is not so); raises DaskStopped after ``timeout``."""
    alone_since, silent_since = since
    if client.status != "running":
        raise DaskStopped(f"--dask: lost the scheduler at {address!r} (the client is "
                          f"{client.status})")
    now = time.monotonic()
    try:
        # The scheduler's own list: Client.scheduler_info() answers from a cache
        # without workers when its query fails.
        identity = client.sync(client.scheduler.identity, n_workers=-1)
    except Exception as error:  # noqa: BLE001 (whatever a broken connection raises)
        silent_since = now if silent_since is None else silent_since
        if now - silent_since > timeout:
            raise DaskStopped(f"--dask: the scheduler at {address!r} has not answered for "
                              f"{timeout:g} s ({type(error).__name__})") from None
        return alone_since, silent_since
    if identity.get("workers"):
        return None, None
    if alone_since is None:
        print(f"wbimp sweep: the scheduler at {address} has no worker; waiting up to "
              f"{timeout:g} s (--dask-timeout) for one", file=sys.stderr, flush=True)
        return now, None
    if now - alone_since > timeout:
        raise DaskStopped(f"--dask: no worker at the scheduler {address!r} for {timeout:g} s "
                          "(--dask-timeout)")
    return alone_since, None


@contextlib.contextmanager
def quiet_dask_logs() -> typing.Iterator[None]:
    """Keeps dask.distributed's own log records (a lost scheduler's reconnection
    tracebacks, say) off stderr while the sweep's client runs: the sweep reports what
    happened in one line of its own."""
    # dask configures some of its loggers (the client's) with levels of their own.
    names = ["distributed"] + [name for name in logging.root.manager.loggerDict
                               if name.startswith("distributed.")]
    levels = {name: logging.getLogger(name).level for name in names}
    for name in names:
        logging.getLogger(name).setLevel(logging.CRITICAL + 1)
    try:
        yield
    finally:
        for name, level in levels.items():
            logging.getLogger(name).setLevel(level)


def _fetch(future, address, timeout):
    """A finished Dask future's result, fetched within ``timeout`` seconds."""
    try:
        return future.result(timeout=timeout)
    except TimeoutError:
        raise DaskStopped(f"--dask: a finished variant's results did not arrive from the "
                          f"cluster at {address!r} within {timeout:g} s (--dask-timeout)") from None


def _labelled_results(plan, futures, completed, fetch=lambda future: future.result()):
    """(variant index, arrays) of each future as it completes (either backend); a
    failed variant raises with its label."""
    for future in completed:
        index = futures[future]
        try:
            arrays = fetch(future)
        except DaskStopped:
            raise
        except Exception as error:
            raise _labelled(plan, index, error) from error
        yield index, arrays
