"""Bad inputs around the files a command reads and writes: changed sweep inputs, a
moved sweep folder, foreign entries appearing in --out, planted lock files, --out as
a symbolic link, a second writer, a Dask cluster without workers or scheduler, and
OS errors (a full disk, a name too long, an unwritable folder).

Each refusal is one line on stderr, exit 2, no traceback, and leaves what was there
(the previous output, the user's files) as it was.
"""

import contextlib
import errno
import fcntl
import os
import shutil
import subprocess
import sys
import threading
from pathlib import Path

import numpy as np
import pytest

from sweep_files import BASE_SCENARIO, assert_same_results, write_sweep
from sweep_files import in_process, sweep_file  # noqa: F401 (fixtures)
from wbimp_drake import cli
from wbimp_drake.common.errors import ConfigError
from wbimp_drake.output.files import atomic_directory
from wbimp_drake.studies.sweep import backends, load_sweep_config, read_sweep, run_sweep

MODEL = Path(__file__).resolve().parents[1] / "models" / "linear3dof" / "linear3dof.urdf"
POLEMAP = ["polemap", "--m-adm", "0.1:1:3", "--d-adm", "0.1:1:3"]
NAMES = ("a.txt", "b.txt")


def one_line_error(capsys, argv, contains):
    code = cli.main(argv)
    err = capsys.readouterr().err
    assert code == 2, err
    assert err.count("\n") == 1 and "Traceback" not in err, err
    assert contains in err, err
    return err


def model_sweep(directory):
    """The 4-variant sweep on a copy of the 3-DOF model, its scenario extending a parent."""
    write_sweep(directory)
    (directory / "robot.urdf").write_bytes(MODEL.read_bytes())
    (directory / "parent.yaml").write_text(BASE_SCENARIO + "robot:\n  model: robot.urdf\n")
    (directory / "base.yaml").write_text("extends: parent.yaml\n")
    return directory / "sweep.yaml"


def interrupted_after(count, monkeypatch):
    """Makes the in-process backend raise Ctrl+C after ``count`` variants."""
    compute = backends.compute_variant
    calls = []

    def counted(scenario_yaml, exact=False):
        if len(calls) == count:
            raise KeyboardInterrupt
        calls.append(1)
        return compute(scenario_yaml, exact)

    monkeypatch.setattr(backends, "compute_variant", counted)


@pytest.mark.parametrize("edited, role", [("robot.urdf", "model"), ("parent.yaml", "extends")])
def test_a_resume_whose_model_or_parent_changed_is_refused_naming_it(
        tmp_path, capsys, monkeypatch, edited, role):
    sweep = model_sweep(tmp_path / "spec")
    out = tmp_path / "sweep.h5"
    interrupted_after(2, monkeypatch)
    with pytest.raises(KeyboardInterrupt):
        run_sweep(load_sweep_config(sweep), out, workers=1, show_progress=False)
    monkeypatch.undo()
    before = out.read_bytes()
    path = sweep.parent / edited
    original = path.read_text()
    changed = original.replace('<mass value="1.0"/>', '<mass value="3.0"/>', 1)
    changed = changed.replace("hi: 5.0, n: 7", "hi: 4.0, n: 7")
    assert changed != original
    path.write_text(changed)
    one_line_error(capsys, ["sweep", str(sweep), "--out", str(out), "--workers", "1"],
                   f"its {role} file {str(path.resolve())!r} changed since the sweep file "
                   "was started")
    assert out.read_bytes() == before
    path.write_text(original)  # the same content again: the resume goes on
    assert cli.main(["sweep", str(sweep), "--out", str(out), "--workers", "1"]) == 0
    assert "2 variants computed now, 2 already done" in capsys.readouterr().out


def test_a_sweep_whose_folder_moved_resumes(tmp_path, capsys, monkeypatch, in_process):
    sweep = write_sweep(tmp_path / "a")
    interrupted_after(2, monkeypatch)
    with pytest.raises(KeyboardInterrupt):
        run_sweep(load_sweep_config(sweep), sweep.parent / "sweep.h5", workers=1,
                  show_progress=False)
    monkeypatch.undo()
    moved = tmp_path / "b"
    shutil.move(sweep.parent, moved)
    code = cli.main(["sweep", str(moved / "sweep.yaml"), "--out", str(moved / "sweep.h5"),
                     "--workers", "1"])
    captured = capsys.readouterr()
    assert code == 0, captured.err
    assert "2 variants computed now, 2 already done" in captured.out
    assert_same_results(read_sweep(moved / "sweep.h5"), in_process)


def test_a_foreign_file_appearing_during_the_write_phase_is_kept(tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    for name in NAMES:
        (out / name).write_text("previous")
    with pytest.raises(ConfigError, match=r"'notes.txt' appeared in .* nothing was replaced"):
        with atomic_directory(out, NAMES, "wbimp test") as tmp:
            for name in NAMES:
                (tmp / name).write_text("new")
            (out / "notes.txt").write_text("mine")  # the user, meanwhile
    assert sorted(os.listdir(out)) == ["a.txt", "b.txt", "notes.txt"]
    assert (out / "notes.txt").read_text() == "mine"
    assert (out / "a.txt").read_text() == "previous"
    assert sorted(os.listdir(tmp_path)) == ["out"]


def test_polemap_keeps_a_file_added_to_out_while_it_writes(tmp_path, capsys, monkeypatch):
    from wbimp_drake.studies import polemap_run

    out = tmp_path / "out"
    assert cli.main([*POLEMAP, "--out", str(out)]) == 0
    previous = (out / "polemap.npz").read_bytes()
    save = polemap_run.save_polemap

    def save_while_the_user_writes(result, directory, **kwargs):
        save(result, directory, **kwargs)
        (out / "notes.txt").write_text("mine")

    monkeypatch.setattr(polemap_run, "save_polemap", save_while_the_user_writes)
    one_line_error(capsys, [*POLEMAP, "--out", str(out)], "'notes.txt' appeared in")
    assert (out / "notes.txt").read_text() == "mine"
    assert (out / "polemap.npz").read_bytes() == previous


def test_a_symlinked_lock_file_is_refused_and_its_target_kept(sweep_file, tmp_path, capsys):
    precious = tmp_path / "precious.txt"
    precious.write_text("precious")
    (tmp_path / ".o.h5.lock").symlink_to(precious)
    one_line_error(capsys, ["sweep", str(sweep_file), "--out", str(tmp_path / "o.h5"),
                            "--workers", "1"], "is a symbolic link; refusing to write through it")
    assert precious.read_text() == "precious"
    assert not (tmp_path / "o.h5").exists()


def test_an_out_that_is_a_symbolic_link_is_followed(tmp_path, capsys):
    target = tmp_path / "target"
    target.mkdir()
    link = tmp_path / "l"
    link.symlink_to(target)
    assert cli.main([*POLEMAP, "--out", str(link)]) == 0, capsys.readouterr().err
    assert link.is_symlink() and link.resolve() == target
    assert sorted(os.listdir(target)) == ["polemap.npz", "polemap.png"]
    assert sorted(os.listdir(tmp_path)) == ["l", "target"]


def test_an_out_that_is_a_link_to_nothing_is_refused(tmp_path, capsys):
    link = tmp_path / "l"
    link.symlink_to(tmp_path / "nothing")
    one_line_error(capsys, [*POLEMAP, "--out", str(link)], "is a symbolic link to")
    assert sorted(os.listdir(tmp_path)) == ["l"]


def test_a_second_run_into_one_out_is_refused(tmp_path, capsys):
    out = tmp_path / "out"
    with open(tmp_path / ".out.lock", "w") as lock:  # another run's, in another process
        lock.write("pid 1 on elsewhere, started now\n")
        lock.flush()
        fcntl.flock(lock, fcntl.LOCK_EX | fcntl.LOCK_NB)
        one_line_error(capsys, ["run", "diagrams/linear3dof_push.yaml", "--no-html", "--out",
                                str(out)], "is being written by another wbimp run (pid 1 on")
    assert not out.exists()


@pytest.fixture
def quiet_dask_profiler():
    """An in-process Dask worker without its statistical profiler: the profiler's
    thread walking the frames of a thread inside pydrake crashed the process
    (a segfault in a Context's copy, about 1 run in 4; none in 5 without it)."""
    import dask
    import distributed  # noqa: F401 (its config defaults first, then the override)

    with dask.config.set({"distributed.worker.profile.enabled": False}):
        yield


def sweep_in_thread(argv, seconds):
    """cli.main(argv) on a thread: (exit code or None if still running after seconds)."""
    outcome = {}
    thread = threading.Thread(target=lambda: outcome.update(code=cli.main(argv)), daemon=True)
    thread.start()
    thread.join(seconds)
    return outcome.get("code")


def test_a_dask_sweep_without_workers_stops_and_resumes(sweep_file, tmp_path, capsys,
                                                        in_process, quiet_dask_profiler):
    import distributed

    out = tmp_path / "o.h5"
    with distributed.LocalCluster(n_workers=0, threads_per_worker=2, processes=False,
                                  dashboard_address=None) as cluster:
        argv = ["sweep", str(sweep_file), "--out", str(out), "--dask", cluster.scheduler_address,
                "--dask-timeout", "1"]
        assert sweep_in_thread(argv, 60) == 2
        err = capsys.readouterr().err
        lines = err.splitlines()
        assert len(lines) == 2 and "Traceback" not in err, err
        assert lines[0].startswith("wbimp sweep: the scheduler at ") and (
            "has no worker; waiting up to 1 s (--dask-timeout) for one" in lines[0])
        assert lines[1].endswith(f"for 1 s (--dask-timeout); 0 of 4 variants are saved in "
                                 f"{str(out)!r}, resume with the same command once the cluster "
                                 "has a worker"), err
        cluster.scale(1)
        cluster.wait_for_workers(1)
        assert sweep_in_thread(argv, 60) == 0
    assert_same_results(read_sweep(out), in_process)


_COMPUTE, _RELEASE = backends.compute_variant, threading.Event()


def _first_variant_now(scenario_yaml, exact=False):
    """compute_variant, the variants after the first held back until _RELEASE (module
    level: the in-process Dask worker gets it by reference)."""
    if "stiffness: [0.5]" not in scenario_yaml:
        _RELEASE.wait(30)
    return _COMPUTE(scenario_yaml, exact)


def test_a_lost_dask_scheduler_stops_with_what_is_saved(sweep_file, tmp_path, capsys,
                                                        monkeypatch, in_process,
                                                        quiet_dask_profiler):
    import distributed

    monkeypatch.setattr(backends, "compute_variant", _first_variant_now)
    out = tmp_path / "o.h5"
    cluster = distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=False,
                                       dashboard_address=None)
    argv = ["sweep", str(sweep_file), "--out", str(out), "--dask", cluster.scheduler_address,
            "--dask-timeout", "2"]
    outcome = {}
    thread = threading.Thread(target=lambda: outcome.update(code=cli.main(argv)), daemon=True)
    thread.start()
    from wbimp_drake.studies.sweep import saved_count

    for _ in range(600):
        if out.exists() and (saved_count(out) or (0,))[0] == 1:
            break
        thread.join(0.05)
    cluster.sync(cluster.scheduler.close)
    _RELEASE.set()
    thread.join(60)
    cluster.close()
    err = capsys.readouterr().err
    assert outcome.get("code") == 2, err
    assert err.count("\n") == 1 and "Traceback" not in err, err
    assert "--dask: lost the scheduler at" in err and "1 of 4 variants are saved in" in err, err
    monkeypatch.undo()
    assert cli.main(["sweep", str(sweep_file), "--out", str(out), "--workers", "1"]) == 0
    assert_same_results(read_sweep(out), in_process)


@contextlib.contextmanager
def small_disk(folder, size):
    """``folder`` on a tmpfs of ``size`` (e.g. "1m"), and a function that fills it (None
    where mount is refused)."""
    folder.mkdir()
    mounted = os.geteuid() == 0 and subprocess.run(
        ["mount", "-t", "tmpfs", "-o", f"size={size}", "tmpfs", str(folder)],
        capture_output=True).returncode == 0

    def fill(room=0):
        """Fills the file system, then frees ``room`` bytes."""
        try:
            with open(folder / "filler", "wb") as stream:
                while True:
                    stream.write(b"\0" * 4096)
                    stream.flush()
        except OSError as error:
            assert error.errno == errno.ENOSPC
        os.truncate(folder / "filler", max(0, os.path.getsize(folder / "filler") - room))

    try:
        yield folder, (fill if mounted else None)
    finally:
        if mounted:
            subprocess.run(["umount", str(folder)], check=True)


@pytest.fixture
def full_disk(tmp_path):
    """A folder on a 1 MB tmpfs, and a function that fills it (None where mount is refused)."""
    with small_disk(tmp_path / "small", "1m") as disk:
        yield disk


@pytest.mark.parametrize("room, where", [(0, "cannot write the lock file"),
                                         (16384, "cannot write '")])
def test_a_full_disk_in_polemap_is_one_line_and_keeps_the_previous_output(
        full_disk, capsys, monkeypatch, room, where):
    folder, fill = full_disk
    out = folder / "out"
    assert cli.main([*POLEMAP, "--out", str(out)]) == 0
    previous = {name: (out / name).read_bytes() for name in os.listdir(out)}
    if fill is not None:
        fill(room)
    else:  # no tmpfs here: the disk fills up at the map's first write
        def no_space(*args, **kwargs):
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

        monkeypatch.setattr(np, "savez", no_space)
    err = one_line_error(capsys, [*POLEMAP, "--out", str(out)], "No space left on device")
    assert (where if fill else "cannot write ") in err and str(folder) in err, err
    assert {name: (out / name).read_bytes() for name in os.listdir(out)} == previous
    assert sorted(os.listdir(folder)) == sorted(["out", *(["filler"] if fill else [])])


def test_a_full_disk_at_the_sweep_file_creation_is_one_line(sweep_file, full_disk, capsys,
                                                            monkeypatch):
    import h5py

    folder, fill = full_disk
    if fill is not None:
        fill(16384)  # room for the lock file, not for the sweep file
    else:  # no tmpfs here: the disk fills up as the file is created
        def no_space(*args, **kwargs):
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

        monkeypatch.setattr(h5py, "File", no_space)
    out = folder / "o.h5"
    one_line_error(capsys, ["sweep", str(sweep_file), "--out", str(out), "--workers", "1"],
                   f"--out {str(out)!r}: cannot create it: No space left on device")
    assert sorted(os.listdir(folder)) == (["filler"] if fill else [])


def test_a_full_disk_at_the_lock_write_is_one_line(sweep_file, tmp_path, capsys, monkeypatch):
    from wbimp_drake.output import lock

    def no_space(fd, data):
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    monkeypatch.setattr(lock.os, "write", no_space)
    one_line_error(capsys, ["sweep", str(sweep_file), "--out", str(tmp_path / "o.h5"),
                            "--workers", "1"],
                   f"cannot write the lock file {str(tmp_path / '.o.h5.lock')!r}: No space left")
    assert os.listdir(tmp_path) == []


def test_a_name_too_long_is_one_line(tmp_path, capsys):
    out = tmp_path / ("x" * 300)
    one_line_error(capsys, [*POLEMAP, "--out", str(out)], "File name too long")
    one_line_error(capsys, ["sweep", "diagrams/sweep_linear3dof_stiffness.yaml", "--out",
                            str(out / "o.h5")], "File name too long")
    assert os.listdir(tmp_path) == []


def test_a_read_only_file_system_is_one_line(full_disk, capsys, monkeypatch):
    folder, fill = full_disk
    out = folder / "out"
    assert cli.main([*POLEMAP, "--out", str(out)]) == 0
    previous = {name: (out / name).read_bytes() for name in os.listdir(out)}
    if fill is not None:
        subprocess.run(["mount", "-o", "remount,ro", str(folder)], check=True)
    else:  # no tmpfs here: the folder turns read-only at the first write
        def read_only(*args, **kwargs):
            raise OSError(errno.EROFS, os.strerror(errno.EROFS))

        monkeypatch.setattr("tempfile.mkdtemp", read_only)
    err = one_line_error(capsys, [*POLEMAP, "--out", str(out)], str(out))
    assert "is not writable" in err or "Read-only file system" in err, err
    assert {name: (out / name).read_bytes() for name in os.listdir(out)} == previous


def test_a_full_disk_in_a_run_with_html_is_one_line_and_keeps_the_previous_output(
        tmp_path, capsys, monkeypatch):
    """wbimp run with its Meshcat recording, end to end: the disk has room for the lock
    file and the small files, not for the whole run's output."""
    with small_disk(tmp_path / "disk", "8m") as (folder, fill):
        out = folder / "out"
        argv = ["run", "diagrams/linear3dof_push.yaml", "--set", "simulation.duration=2",
                "--out", str(out)]
        assert cli.main(argv) == 0
        capsys.readouterr()
        previous = {name: (out / name).read_bytes() for name in os.listdir(out)}
        assert "recording.html" in previous
        if fill is not None:
            fill(256 * 1024)
        else:  # no tmpfs here: the disk fills up at the run's first write
            def no_space(*args, **kwargs):
                raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

            monkeypatch.setattr(np, "savez", no_space)
        err = one_line_error(capsys, argv, "No space left on device")
        assert f"cannot write '{folder}" in err, err
        assert {name: (out / name).read_bytes() for name in os.listdir(out)} == previous
        assert sorted(os.listdir(folder)) == sorted(["out", *(["filler"] if fill else [])])


# Root without the capabilities that let it write where the permissions say no.
WITHOUT_DAC_OVERRIDE = ["setpriv", "--bounding-set=-dac_override,-dac_read_search",
                        "--inh-caps=-dac_override,-dac_read_search"]


# The command line with the --out permission check taken out: the permission then
# fails at the write itself (a folder that turns read-only after the check).
WITHOUT_THE_CHECK = ("import sys; from wbimp_drake.output import files; "
                     "files._require_writable = lambda *args, **kwargs: None; "
                     "from wbimp_drake import cli; sys.exit(cli.main(sys.argv[1:]))")


@pytest.mark.parametrize("checked", [True, False], ids=["checked", "at-the-write"])
@pytest.mark.parametrize("locked", ["parent", "out"])
def test_a_folder_without_write_permission_is_one_line_and_keeps_the_previous_output(
        tmp_path, locked, checked):
    """EACCES for real: the command runs as a user the folder's permissions refuse (as
    root, through setpriv without CAP_DAC_OVERRIDE), with the previous output inside."""
    parent = tmp_path / "parent"
    out = parent / "out"
    assert cli.main([*POLEMAP, "--out", str(out)]) == 0
    previous = {name: (out / name).read_bytes() for name in os.listdir(out)}
    inode = out.stat().st_ino
    folder = parent if locked == "parent" else out
    folder.chmod(0o555)
    command = ["-m", "wbimp_drake.cli"] if checked else ["-c", WITHOUT_THE_CHECK]
    try:
        result = subprocess.run(
            [*WITHOUT_DAC_OVERRIDE, sys.executable, *command, *POLEMAP, "--out", str(out)],
            capture_output=True, text=True, timeout=600, cwd=Path(__file__).resolve().parents[1])
    finally:
        folder.chmod(0o755)
    err = result.stderr
    assert result.returncode == 2, err
    assert err.count("\n") == 1 and "Traceback" not in err, err
    assert str(folder) in err, err
    assert ("not writable" if checked else "Permission denied") in err, err
    assert {name: (out / name).read_bytes() for name in os.listdir(out)} == previous
    assert out.stat().st_ino == inode  # the previous folder itself, not a new one
    assert sorted(os.listdir(parent)) == ["out"]
