"""Output directories and files: checked first, written as a whole or not at all."""

import os

import pytest

from wbimp_drake.common.errors import ConfigError
from wbimp_drake.output.files import (
    atomic_directory,
    make_directory,
    output_directory,
    output_file,
    write_atomically,
)

NAMES = ("a.txt", "b.txt")


def test_a_new_directory_appears_only_once_complete(tmp_path):
    out = tmp_path / "deep" / "out"
    with atomic_directory(out, NAMES, "test") as tmp:
        (tmp / "a.txt").write_text("1")
        assert not out.exists()
    assert sorted(os.listdir(out)) == ["a.txt"]
    assert sorted(os.listdir(out.parent)) == ["out"]  # no temporary sibling left


def test_a_previous_output_is_replaced_as_a_whole(tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    (out / "a.txt").write_text("old")
    (out / "b.txt").write_text("old")
    with atomic_directory(out, NAMES, "test") as tmp:
        (tmp / "a.txt").write_text("new")
    assert sorted(os.listdir(out)) == ["a.txt"]  # the old b.txt went with the old run
    assert (out / "a.txt").read_text() == "new"
    assert sorted(os.listdir(tmp_path)) == ["out"]


def test_an_interrupted_block_leaves_the_old_output_untouched(tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    (out / "a.txt").write_text("old")
    with pytest.raises(KeyboardInterrupt):
        with atomic_directory(out, NAMES, "test") as tmp:
            (tmp / "a.txt").write_text("half")
            raise KeyboardInterrupt
    assert (out / "a.txt").read_text() == "old"
    assert sorted(os.listdir(tmp_path)) == ["out"]


def test_a_directory_with_other_entries_is_refused(tmp_path):
    out = tmp_path / "out"
    (out / "sub").mkdir(parents=True)
    with pytest.raises(ConfigError, match=r"holds 'sub', a directory that test does not write"):
        with atomic_directory(out, NAMES, "test"):
            pass
    assert os.listdir(out) == ["sub"]


@pytest.mark.parametrize("text, message", [
    ("", r"--out must name a path, got ''"),
    ("  ", r"--out must name a path, got '  '"),
])
def test_empty_paths_are_refused(text, message):
    with pytest.raises(ConfigError, match=message):
        output_directory(text)
    with pytest.raises(ConfigError, match=message):
        output_file(text)


def test_output_file_refuses_a_directory_and_a_file_under_a_file(tmp_path):
    with pytest.raises(ConfigError, match=r"is a directory, not a file"):
        output_file(tmp_path)
    (tmp_path / "f").write_text("x")
    with pytest.raises(ConfigError, match=r"is not a directory"):
        output_file(tmp_path / "f" / "x.h5")
    assert output_file(tmp_path / "new" / "x.h5") == tmp_path / "new" / "x.h5"


def test_make_directory_says_why_not(tmp_path):
    (tmp_path / "f").write_text("x")
    with pytest.raises(ConfigError, match=r"--out: cannot create .*: (File exists|Not a directory)"):
        make_directory(tmp_path / "f" / "d")


def test_an_interrupted_write_leaves_no_partial_file(tmp_path):
    target = tmp_path / "polemap.npz"

    def write(tmp):
        with open(tmp, "wb") as stream:
            stream.write(b"half")
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        write_atomically(target, write)
    assert list(tmp_path.iterdir()) == []


def test_temporaries_of_a_killed_command_are_removed_and_nothing_else(tmp_path):
    out = tmp_path / "out"
    killed = tmp_path / ".out.wbimp-tmp-k1ll3d"  # a SIGKILL while writing
    killed.mkdir()
    (killed / "a.txt").write_text("half")
    (killed / ".b.txt.x7y8z9.txt").write_text("half")  # write_atomically's temporary
    moving = tmp_path / ".out.wbimp-tmp-old-m0v1ng"  # killed while moving: the old output
    (moving / "out").mkdir(parents=True)
    (moving / "out" / "a.txt").write_text("previous")
    users = tmp_path / ".out.wbimp-tmp-notes"  # not ours after all: a file we never write
    users.mkdir()
    (users / "notes.txt").write_text("mine")
    with atomic_directory(out, NAMES, "test") as tmp:
        (tmp / "a.txt").write_text("new")
    assert sorted(os.listdir(tmp_path)) == sorted(["out", moving.name, users.name])
    assert (moving / "out" / "a.txt").read_text() == "previous"
    assert (users / "notes.txt").read_text() == "mine"
