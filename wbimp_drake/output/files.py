"""Output files and directories: checked before any work, written all or nothing.

Every command writes through these helpers:

- :func:`output_directory` / :func:`output_file` check an ``--out`` path before any
  work (not empty, not the wrong kind of entry, in a writable directory), so a bad
  path is a one-line ConfigError instead of a traceback after the simulation;
- :func:`atomic_directory` builds a command's output directory in a temporary
  sibling and renames it into place once complete. An existing ``--out`` directory is
  replaced as a whole if it holds nothing but files the command writes (a previous
  run's output); a directory that holds anything else is refused, never emptied;
- :func:`write_atomically` writes one file through a temporary sibling;
- :func:`make_directory` creates a directory or says in one line why it cannot.
"""

import contextlib
import ctypes
import os
import shutil
import tempfile
from pathlib import Path

from wbimp_drake.common.errors import ConfigError

_TMP_MARK = ".wbimp-tmp-"


def output_directory(text, flag="--out"):
    """The Path of an output directory, after checking it can be written.

    Refuses an empty path, an existing entry that is not a directory, and a path
    whose nearest existing directory cannot be written.
    """
    path = _nonempty(text, flag)
    if path.exists() and not path.is_dir():
        raise ConfigError(f"{flag}: {str(path)!r} exists and is not a directory")
    _require_writable(path, flag)
    return path


def output_file(text, flag="--out"):
    """The Path of an output file, after checking it can be written (e.g. a sweep's .h5).

    Refuses an empty path, an existing directory, an existing file that cannot be
    written, and a path whose nearest existing directory cannot be written.
    """
    path = _nonempty(text, flag)
    if path.is_dir():
        raise ConfigError(f"{flag}: {str(path)!r} is a directory, not a file")
    if path.exists() and not os.access(path, os.W_OK):
        raise ConfigError(f"{flag}: {str(path)!r} is not writable")
    _require_writable(path.parent if str(path.parent) else Path("."), flag, what=path)
    return path


def check_replaceable(path, names, command, flag="--out"):
    """Refuses an existing directory that holds anything but files named in ``names``.

    Such a directory is the output of an earlier run of ``command`` and may be
    replaced as a whole; anything else is the user's and is never removed. The
    directory that holds ``path`` must be writable too.
    """
    path = Path(path)
    # The new directory is built beside this one and renamed into place.
    _require_writable(path.absolute().parent, flag, what=path)
    if not path.is_dir():
        return
    for entry in sorted(path.iterdir()):
        if entry.name not in names or entry.is_symlink() or not entry.is_file():
            kind = "a directory" if entry.is_dir() else "an entry"
            raise ConfigError(
                f"{flag}: {str(path)!r} holds {entry.name!r}, {kind} that {command} does not "
                "write; give a new or empty directory, or one that holds a previous output"
            )


@contextlib.contextmanager
def atomic_directory(path, names, command, flag="--out"):
    """Yields a temporary directory that becomes ``path`` once the block completes.

    ``names`` are the files ``command`` writes; an existing ``path`` that holds only
    such files is replaced as a whole (atomically where the OS can exchange two
    directories), any other existing ``path`` is refused before anything is written.
    If the block raises, the temporary directory is removed and ``path`` is as before.
    """
    path = output_directory(path, flag)
    check_replaceable(path, names, command, flag)
    anchor = _existing_ancestor(path.absolute().parent)
    try:
        tmp = Path(tempfile.mkdtemp(dir=anchor, prefix=f".{path.name}{_TMP_MARK}"))
    except OSError as error:
        raise ConfigError(f"{flag}: cannot write in {str(anchor)!r}: {error.strerror}") from None
    try:
        yield tmp
        extra = sorted(set(entry.name for entry in tmp.iterdir()) - set(names))
        assert not extra, f"{command} wrote {extra}, which are not in its list of outputs"
        os.chmod(tmp, 0o777 & ~_umask())  # mkdtemp's 0700 is for the unfinished directory
        _move_into_place(tmp, path, flag)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise


def write_atomically(path, write):
    """Calls write(tmp_path) and renames the result to ``path`` only once complete."""
    path = Path(path)
    handle, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=path.suffix)
    os.close(handle)
    try:
        write(tmp)
        os.chmod(tmp, 0o666 & ~_umask())  # mkstemp's 0600 is for the unfinished file only
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def make_directory(path, flag="--out"):
    """Creates ``path`` (and its parents) or raises a ConfigError saying why not."""
    path = Path(path)
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as error:
        raise ConfigError(f"{flag}: cannot create {str(path)!r}: {error.strerror}") from None
    return path


def _nonempty(text, flag):
    if text is None or not str(text).strip():
        raise ConfigError(f"{flag} must name a path, got {'' if text is None else str(text)!r}")
    return Path(text)


def _existing_ancestor(path):
    path = Path(path)
    while not path.exists() and path != path.parent:
        path = path.parent
    return path


def _require_writable(path, flag, what=None):
    what = path if what is None else what
    target = path if path.exists() else _existing_ancestor(path.absolute().parent)
    if not target.is_dir():
        raise ConfigError(f"{flag}: {str(what)!r}: {str(target)!r} is not a directory")
    if not os.access(target, os.W_OK | os.X_OK):
        raise ConfigError(f"{flag}: {str(what)!r}: {str(target)!r} is not writable")


def _umask():
    umask = os.umask(0)
    os.umask(umask)
    return umask


def _move_into_place(tmp, path, flag):
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        if not path.exists():
            os.rename(tmp, path)
            return
        if _exchange(tmp, path):
            shutil.rmtree(tmp)  # now holds the old contents
            return
        old = Path(tempfile.mkdtemp(dir=path.parent, prefix=f".{path.name}{_TMP_MARK}old-"))
        os.rename(path, old / path.name)
        os.rename(tmp, path)
        shutil.rmtree(old)
    except OSError as error:
        raise ConfigError(f"{flag}: cannot write {str(path)!r}: {error.strerror}") from None


def _exchange(a, b):
    """Swaps two paths in one step (Linux renameat2 RENAME_EXCHANGE); False if unsupported."""
    try:
        renameat2 = ctypes.CDLL(None, use_errno=True).renameat2
    except (AttributeError, OSError):
        return False
    at_fdcwd, rename_exchange = -100, 2
    result = renameat2(at_fdcwd, os.fsencode(a), at_fdcwd, os.fsencode(b), rename_exchange)
    return result == 0
