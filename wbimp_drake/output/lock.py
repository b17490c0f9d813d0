"""One writer per output: an exclusive ``flock`` on ``.<name>.lock`` beside it.

A sweep holds it on its .h5 file for the whole sweep, ``wbimp run`` on its
``--out`` directory from the check of the directory to the last file written, and
every command that writes a directory (:func:`wbimp_drake.output.files.atomic_directory`)
while it moves its output into place. The holder writes its pid, host and start time
into the lock file; a second writer fails at once with a ConfigError naming them.

The lock file is opened with ``O_NOFOLLOW`` and must be a regular file with one
link: a symbolic or hard link planted at its name is refused, never written
through. It is removed on release; an acquirer checks that the file it locked is
still the one at the path. A ``joining`` acquirer in a process that holds the lock
already shares it (a run's write phase inside the run); any other is refused.
"""

import errno
import fcntl
import os
import socket
import stat
import time
from pathlib import Path

from wbimp_drake.common.errors import ConfigError

_HELD = {}  # lock path -> depth, for the locks this process holds


class OutputLock:
    """The lock of the output ``path``, held by ``writer`` (e.g. "sweep", "wbimp run").

    ``joining``: share the lock if this process holds it already.
    """

    def __init__(self, path: str | os.PathLike, writer: str = "wbimp command",
                 flag: str = "--out", joining: bool = False):
        self.path = Path(path)
        self.lock_path = self.path.absolute().with_name(f".{self.path.name}.lock")
        self.writer = writer
        self.flag = flag
        self.joining = joining
        self._fd = None

    def __enter__(self):
        key = str(self.lock_path)
        if self.joining and key in _HELD:
            _HELD[key] += 1
            return self
        for _ in range(20):
            fd = self._open()
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                holder = _holder(fd)
                os.close(fd)
                raise ConfigError(
                    f"{self.flag} {str(self.path)!r} is being written by another "
                    f"{self.writer} ({holder}); wait for it to finish, or choose another "
                    f"{self.flag}") from None
            if _same_file(fd, self.lock_path):
                self._write_holder(fd)
                self._fd = fd
                _HELD[key] = 1
                return self
            os.close(fd)  # its holder removed it meanwhile: lock the new one
        raise ConfigError(f"{self.flag} {str(self.path)!r}: cannot take the lock "
                          f"{str(self.lock_path)!r}; it keeps being replaced")

    def __exit__(self, *exc):
        key = str(self.lock_path)
        _HELD[key] -= 1
        if _HELD[key]:
            return False
        del _HELD[key]
        if _same_file(self._fd, self.lock_path):
            self.lock_path.unlink(missing_ok=True)
        os.close(self._fd)
        self._fd = None
        return False

    def _open(self):
        where = f"{self.flag} {str(self.path)!r}: the lock file {str(self.lock_path)!r}"
        flags = os.O_RDWR | os.O_CREAT | os.O_CLOEXEC | os.O_NOFOLLOW | os.O_NONBLOCK
        try:
            fd = os.open(self.lock_path, flags, 0o666)
        except OSError as error:
            if error.errno == errno.ELOOP:
                raise ConfigError(f"{where} is a symbolic link; refusing to write through it "
                                  "(remove it)") from None
            raise ConfigError(f"{where} cannot be created: {error.strerror}") from None
        info = os.fstat(fd)
        if not stat.S_ISREG(info.st_mode) or info.st_nlink > 1:
            os.close(fd)
            what = "has other links" if stat.S_ISREG(info.st_mode) else "is not a regular file"
            raise ConfigError(f"{where} {what}; refusing to write it (remove it)")
        return fd

    def _write_holder(self, fd):
        started = time.strftime("%Y-%m-%d %H:%M:%S %Z")
        line = f"pid {os.getpid()} on {socket.gethostname()}, started {started}\n".encode()
        try:
            os.ftruncate(fd, 0)
            if os.write(fd, line) != len(line):
                raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
        except OSError as error:
            self.lock_path.unlink(missing_ok=True)
            os.close(fd)
            raise ConfigError(f"{self.flag} {str(self.path)!r}: cannot write the lock file "
                              f"{str(self.lock_path)!r}: {error.strerror}") from None


def _holder(fd):
    """The holder's line in a lock file (it may still be writing it)."""
    for _ in range(10):
        text = os.pread(fd, 512, 0).decode(errors="replace").strip()
        if text:
            return text.splitlines()[0]
        time.sleep(0.05)
    return "its holder has not written its pid yet"


def _same_file(fd, path):
    try:
        return os.path.samestat(os.fstat(fd), os.stat(path, follow_symlinks=False))
    except FileNotFoundError:
        return False
