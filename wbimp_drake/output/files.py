"""Output files and directories: checked before any work, written all or nothing.

Every command writes through these helpers:

- :func:`output_directory` / :func:`output_file` check an ``--out`` path before any
  work (not empty, not the wrong kind of entry, in a writable directory), so a bad
  path is a one-line ConfigError instead of a traceback after the simulation;
- :func:`atomic_directory` builds a command's output directory in a temporary
  sibling and renames it into place once complete, under the output's lock
  (:mod:`wbimp_drake.output.lock`: a second writer is refused). An existing
  ``--out`` directory is replaced as a whole if it holds nothing but files the
  command writes (a previous run's output); a directory that holds anything else
  is refused, never emptied, also when the other entry appears while the command
  writes: the exchange is undone and the entry named;
- :func:`write_atomically` writes one file through a temporary sibling;
- :func:`make_directory` creates a directory or says in one line why it cannot.

An ``--out`` that is a symbolic link is followed: the command writes (and locks)
the directory or file it points to, and refuses a link to nothing. An OS error at
any write (a full disk, a read-only or unwritable folder, a name too long) is a
one-line ConfigError naming the path; the previous output is left as it was.
"""

import contextlib
import ctypes
import errno
import os
import shutil
import stat
import tempfile
from collections.abc import Callable, Collection, Iterator
from pathlib import Path

from wbimp_drake.common.errors import ConfigError
from wbimp_drake.output.lock import OutputLock

_TMP_MARK = ".wbimp-tmp-"


def output_directory(text: str | os.PathLike | None, flag: str = "--out") -> Path:
    """The Path of an output directory, after checking it can be written.

    Refuses an empty path, an existing entry that is not a directory, and a path
    whose nearest existing directory cannot be written.
    """
    path = _followed(_nonempty(text, flag), flag)
    if _exists(path, flag) and not path.is_dir():
        raise ConfigError(f"{flag}: {str(path)!r} exists and is not a directory")
    _require_writable(path, flag)
    return path


def output_file(text: str | os.PathLike | None, flag: str = "--out") -> Path:
    """The Path of an output file, after checking it can be written (e.g. a sweep's .h5).

    Refuses an empty path, an existing directory, an existing file that cannot be
    written, and a path whose nearest existing directory cannot be written.
    """
    path = _followed(_nonempty(text, flag), flag)
    if _exists(path, flag) and path.is_dir():
        raise ConfigError(f"{flag}: {str(path)!r} is a directory, not a file")
    if path.exists() and not os.access(path, os.W_OK):
        raise ConfigError(f"{flag}: {str(path)!r} is not writable")
    _require_writable(path.parent if str(path.parent) else Path("."), flag, what=path)
    return path


def check_replaceable(path: str | os.PathLike, names: Collection[str], command: str,
                      flag: str = "--out") -> None:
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
def atomic_directory(path: str | os.PathLike, names: Collection[str], command: str,
                     flag: str = "--out") -> Iterator[Path]:
    """Yields a temporary directory that becomes ``path`` once the block completes.

    ``names`` are the files ``command`` writes; an existing ``path`` that holds only
    such files is replaced as a whole (atomically where the OS can exchange two
    directories), any other existing ``path`` is refused before anything is written,
    and one that gains another entry meanwhile is left as it is, the entry named.
    If the block raises, the temporary directory is removed and ``path`` is as before.
    The output's lock is held throughout; temporary directories of earlier runs
    killed on the way (they hold nothing but ``names``) are removed.
    """
    path = output_directory(path, flag)
    check_replaceable(path, names, command, flag)
    with output_lock(path, command, flag, joining=True):
        anchor = path.absolute().parent
        _remove_stale_temporaries(path, names)
        try:
            tmp = Path(tempfile.mkdtemp(dir=anchor, prefix=f".{path.name}{_TMP_MARK}"))
        except OSError as error:
            raise ConfigError(f"{flag}: cannot write in {str(anchor)!r}: "
                              f"{_reason(error)}") from None
        try:
            yield tmp
            extra = sorted(set(entry.name for entry in tmp.iterdir()) - set(names))
            assert not extra, f"{command} wrote {extra}, which are not in its list of outputs"
            os.chmod(tmp, 0o777 & ~_umask())  # mkdtemp's 0700 is for the unfinished directory
            _move_into_place(tmp, path, names, flag)
        except ConfigError as error:
            shutil.rmtree(tmp, ignore_errors=True)
            # A write inside the block names its temporary path: name the output's.
            raise ConfigError(str(error).replace(str(tmp), str(path))) from None
        except OSError as error:
            shutil.rmtree(tmp, ignore_errors=True)
            raise ConfigError(f"{flag}: cannot write {str(path)!r}: {_reason(error)}") from None
        except BaseException:
            shutil.rmtree(tmp, ignore_errors=True)
            raise


@contextlib.contextmanager
def output_lock(path: str | os.PathLike, command: str, flag: str = "--out",
                joining: bool = False) -> Iterator[None]:
    """Holds the OutputLock of ``path``; ``joining`` shares one this process holds.

    The lock file lives beside ``path``, in folders ``parent_folders`` makes.
    """
    with parent_folders(path, flag), OutputLock(path, writer=command, flag=flag, joining=joining):
        yield


@contextlib.contextmanager
def parent_folders(path: str | os.PathLike, flag: str = "--out") -> Iterator[None]:
    """Creates the missing folders above ``path``; removes them again (they are then
    empty) if the block fails before ``path`` exists."""
    folder = Path(path).absolute().parent
    created = [p for p in [folder, *folder.parents] if not p.exists()]
    make_directory(folder, flag)
    try:
        yield
    except BaseException:
        if not os.path.lexists(path):
            for directory in created:  # deepest first
                try:
                    directory.rmdir()
                except OSError:
                    break
        raise


def write_atomically(path: str | os.PathLike, write: Callable[[str], object]) -> None:
    """Calls write(tmp_path) and renames the result to ``path`` only once complete.

    An OS error (a full disk, say) is a one-line ConfigError naming ``path``."""
    path = Path(path)
    try:
        handle, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.",
                                       suffix=path.suffix)
    except OSError as error:
        raise ConfigError(f"cannot write {str(path)!r}: {_reason(error)}") from None
    os.close(handle)
    try:
        write(tmp)
        os.chmod(tmp, 0o666 & ~_umask())  # mkstemp's 0600 is for the unfinished file only
        os.replace(tmp, path)
    except OSError as error:
        Path(tmp).unlink(missing_ok=True)
        raise ConfigError(f"cannot write {str(path)!r}: {_reason(error)}") from None
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def make_directory(path: str | os.PathLike, flag: str = "--out") -> Path:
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


def _followed(path, flag):
    """The target of a symbolic link ``path`` (the path itself if it is none)."""
    try:
        if not path.is_symlink():
            return path
        target = Path(os.path.realpath(path))
    except OSError as error:
        raise ConfigError(f"{flag}: {str(path)!r}: {_reason(error)}") from None
    if not _exists(target, flag):
        raise ConfigError(f"{flag}: {str(path)!r} is a symbolic link to {str(target)!r}, which "
                          "does not exist; create it, or give another path")
    return target


def _exists(path, flag):
    try:
        return path.exists()
    except OSError as error:  # a name too long, a loop of links, ...
        raise ConfigError(f"{flag}: {str(path)!r}: {_reason(error)}") from None


def _reason(error):
    """An OSError in a few words (h5py's and matplotlib's carry no strerror)."""
    if error.strerror:
        return error.strerror
    text = str(error).strip()
    return text.splitlines()[0] if text else type(error).__name__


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


def _move_into_place(tmp, path, names, flag):
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        if not path.exists():
            os.rename(tmp, path)  # fails if a directory with entries appeared meanwhile
            return
        if _exchange(tmp, path):
            # tmp now holds the old contents: undo the exchange if they are not ours.
            foreign = _foreign_entry(tmp, names)
            if foreign is not None:
                _exchange(tmp, path)
                _refuse_foreign(path, foreign, flag)
            try:
                _remove_output(tmp, names, path, flag)
            except PermissionError:  # its folder refuses the first removal: put it back
                _exchange(tmp, path)
                raise
            return
        old = Path(tempfile.mkdtemp(dir=path.parent, prefix=f".{path.name}{_TMP_MARK}old-"))
        os.rename(path, old / path.name)
        foreign = _foreign_entry(old / path.name, names)
        if foreign is not None:
            os.rename(old / path.name, path)
            old.rmdir()
            _refuse_foreign(path, foreign, flag)
        os.rename(tmp, path)
        _remove_output(old / path.name, names, path, flag)
        old.rmdir()
    except OSError as error:
        raise ConfigError(f"{flag}: cannot write {str(path)!r}: {_reason(error)}") from None


def _foreign_entry(directory, names):
    """The first entry of ``directory`` that is not an output file named in ``names``."""
    for entry in sorted(os.scandir(directory), key=lambda e: e.name):
        if entry.name not in names or not entry.is_file(follow_symlinks=False):
            return entry.name
    return None


def _refuse_foreign(path, name, flag):
    raise ConfigError(f"{flag}: {name!r} appeared in {str(path)!r} while the command wrote "
                      "its output; nothing was replaced (move it away and run again)")


def _remove_output(directory, names, path, flag):
    """Removes a replaced output: its own files only, then the folder if that is empty."""
    for name in names:
        candidate = Path(directory) / name
        if candidate.is_file() and not candidate.is_symlink():
            candidate.unlink()
    try:
        os.rmdir(directory)
    except OSError as error:
        if error.errno not in (errno.ENOTEMPTY, errno.EEXIST):
            raise
        raise ConfigError(f"{flag}: wrote {str(path)!r}; {_foreign_entry(directory, names)!r} "
                          f"appeared in the output it replaced and is kept in "
                          f"{str(directory)!r}") from None


def _is_output_file(entry, names):
    """An output file named in ``names``, or write_atomically's temporary of one."""
    ours = entry.name in names or any(entry.name.startswith(f".{name}.") for name in names)
    return ours and stat.S_ISREG(entry.stat(follow_symlinks=False).st_mode)


def _remove_stale_temporaries(path, names):
    """Removes the temporary directories of ``path`` left by a killed command.

    The caller holds the output's lock, so no other command is writing them; only a
    directory that holds nothing but regular files named in ``names`` (or their
    temporaries) is removed; the fallback move's ``old-`` folder, which may hold the
    previous output, is kept.
    """
    prefix = f".{path.name}{_TMP_MARK}"
    try:
        for entry in Path(path).absolute().parent.iterdir():
            if not entry.name.startswith(prefix) or entry.is_symlink() or not entry.is_dir():
                continue
            contents = list(os.scandir(entry))
            if all(_is_output_file(item, names) for item in contents):
                for item in contents:
                    os.unlink(item.path)
                entry.rmdir()
    except OSError:
        pass  # a courtesy: what cannot be removed now is tried again by the next run


def _exchange(a, b):
    """Swaps two paths in one step (Linux renameat2 RENAME_EXCHANGE); False if unsupported."""
    try:
        renameat2 = ctypes.CDLL(None, use_errno=True).renameat2
    except (AttributeError, OSError):
        return False
    at_fdcwd, rename_exchange = -100, 2
    result = renameat2(at_fdcwd, os.fsencode(a), at_fdcwd, os.fsencode(b), rename_exchange)
    return result == 0
