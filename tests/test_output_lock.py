"""One writer per output (wbimp_drake/output/lock.py): a second one refused naming the
holder, planted links refused and left alone, the lock file removed on release."""

import fcntl
import os

import pytest

from wbimp_drake.common.errors import ConfigError
from wbimp_drake.output.lock import OutputLock


def test_the_holder_writes_its_line_and_removes_the_file(tmp_path):
    out = tmp_path / "out"
    with OutputLock(out, writer="wbimp run") as lock:
        assert lock.lock_path == tmp_path / ".out.lock"
        assert lock.lock_path.read_text().startswith(f"pid {os.getpid()} on ")
    assert os.listdir(tmp_path) == []


def test_a_second_writer_is_refused_naming_the_holder(tmp_path):
    out = tmp_path / "out"
    with open(tmp_path / ".out.lock", "w") as other:
        other.write("pid 7 on elsewhere, started then\n")
        other.flush()
        fcntl.flock(other, fcntl.LOCK_EX | fcntl.LOCK_NB)
        with pytest.raises(ConfigError, match=r"^--out '.*out' is being written by another "
                           r"wbimp run \(pid 7 on elsewhere, started then\); wait"):
            with OutputLock(out, writer="wbimp run"):
                pass
    assert (tmp_path / ".out.lock").read_text() == "pid 7 on elsewhere, started then\n"


def test_joining_shares_the_lock_of_this_process_and_nothing_else_does(tmp_path):
    out = tmp_path / "out"
    with OutputLock(out) as outer:
        with OutputLock(out, joining=True):
            assert outer.lock_path.exists()
        assert outer.lock_path.exists()  # the outer holder still has it
        with pytest.raises(ConfigError, match="is being written by another"):
            with OutputLock(out):
                pass
    assert not outer.lock_path.exists()


@pytest.mark.parametrize("plant, message", [
    (lambda lock, target: lock.symlink_to(target), "is a symbolic link; refusing"),
    (lambda lock, target: os.link(target, lock), "has other links; refusing"),
    (lambda lock, target: os.mkfifo(lock), "is not a regular file; refusing"),
])
def test_a_planted_lock_file_is_refused_and_its_target_kept(tmp_path, plant, message):
    target = tmp_path / "precious.txt"
    target.write_text("precious")
    plant(tmp_path / ".o.h5.lock", target)
    with pytest.raises(ConfigError, match=message):
        with OutputLock(tmp_path / "o.h5"):
            pass
    assert target.read_text() == "precious"
    assert os.path.lexists(tmp_path / ".o.h5.lock")  # the user's, left for them to remove
