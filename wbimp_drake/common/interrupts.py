"""Ctrl+C in compiled code: noted by a handler, raised where Python code can take it."""

import contextlib
import signal
import threading
from collections.abc import Iterator


@contextlib.contextmanager
def deferred_interrupt() -> Iterator[list[int]]:
    """Ctrl+C noted while the block runs; the block raises KeyboardInterrupt where it
    can take it (the simulation: between two AdvanceTo slices) when ``noted`` is not empty.

    A KeyboardInterrupt raised inside a compiled kernel (the fast path's numba code)
    or a monitor called from C++ surfaces as a SystemError with the exception half
    set; deferring it to Python code between slices makes it an ordinary
    KeyboardInterrupt. Off the main thread, or where SIGINT is ignored, nothing changes.
    """
    noted = []
    if (threading.current_thread() is not threading.main_thread()
            or signal.getsignal(signal.SIGINT) is not signal.default_int_handler):
        yield noted
        return
    previous = signal.signal(signal.SIGINT, lambda signum, frame: noted.append(signum))
    try:
        yield noted
    finally:
        signal.signal(signal.SIGINT, previous)
