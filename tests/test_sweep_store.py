"""The sweep file (wbimp_drake/studies/sweep/store.py): one writer, checksums, refusals.

A damaged file is refused in one line and left as it is: 16 bytes overwritten in the
labels, a map chunk, m_adm, the done checksums, the superblock, or anywhere else.
"""

import os
import socket

import h5py
import numpy as np
import pytest

from sweep_files import assert_same_results, write_sweep
from sweep_files import sweep_file  # noqa: F401 (a fixture)
from wbimp_drake import cli
from wbimp_drake.common.errors import ConfigError
from wbimp_drake.studies.sweep import load_sweep_config, plan_sweep, read_sweep, run_sweep, store


@pytest.fixture(scope="module")
def plan(sweep_file):
    return plan_sweep(load_sweep_config(sweep_file))


@pytest.fixture(scope="module")
def finished(sweep_file, tmp_path_factory):
    """The bytes and contents of a finished sweep file."""
    out = tmp_path_factory.mktemp("finished") / "sweep.h5"
    run_sweep(load_sweep_config(sweep_file), out, workers=1, show_progress=False)
    return out.read_bytes(), read_sweep(out)


def test_a_finished_file_holds_a_checksum_per_variant(plan, finished):
    _, data = finished
    assert data["version"] == store.FORMAT_VERSION == 3
    assert data["done"].tolist() == [True] * 4
    for i in range(4):
        arrays = {name: data[name][i] for name in store.RESULT_ARRAYS}
        assert data["map_sha256"][i].decode() == store.results_digest(arrays, 1)
        assert data["scenario_sha256"][i].decode() == store.sha256(plan.scenarios[i])
        assert data["scenarios"][i] == plan.scenarios[i]
    assert data["sweep"] == plan.spec
    arrays = {name: data[name][0].copy() for name in store.RESULT_ARRAYS}
    arrays["max_real_compensated"][3, 2] += 1e-15  # one bit of one value
    assert store.results_digest(arrays, 1) != data["map_sha256"][0].decode()


def test_a_second_writer_fails_at_once_naming_the_holder(sweep_file, tmp_path, capsys):
    out = tmp_path / "sweep.h5"
    with store.SweepLock(out) as lock:
        holder = lock.lock_path.read_text().strip()
        assert holder.startswith(f"pid {os.getpid()} on {socket.gethostname()}, started 20")
        argv = ["sweep", str(sweep_file), "--out", str(out), "--workers", "1"]
        assert cli.main(argv) == 2
        assert capsys.readouterr().err == (
            f"wbimp sweep: error: --out {str(out)!r} is being written by another sweep "
            f"({holder}); wait for it to finish, or choose another --out\n"
        )
        assert not out.exists()
    assert not lock.lock_path.exists()  # released and removed
    assert cli.main(argv) == 0
    assert not lock.lock_path.exists()


def test_a_lock_file_left_by_a_killed_sweep_is_taken_over(sweep_file, tmp_path):
    out = tmp_path / "sweep.h5"
    stale = tmp_path / ".sweep.h5.lock"
    stale.write_text("pid 1 on elsewhere, started long ago\n")
    (tmp_path / ".sweep.h5.wbimp-creating-x1").write_bytes(b"half a file")
    run_sweep(load_sweep_config(sweep_file), out, workers=1, show_progress=False)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["sweep.h5"]


def test_resuming_with_another_specification_is_refused(sweep_file, finished, tmp_path):
    out = tmp_path / "sweep.h5"
    out.write_bytes(finished[0])
    other = load_sweep_config(write_sweep(tmp_path / "other", stiffnesses=[0.5, 1.0, 2.0, 3.0]))
    with pytest.raises(ConfigError, match="holds a different sweep specification"):
        run_sweep(other, out, workers=1, show_progress=False)
    assert out.read_bytes() == finished[0]


def test_a_changed_base_scenario_is_refused_on_resume(finished, tmp_path):
    path = write_sweep(tmp_path / "spec")
    out = tmp_path / "sweep.h5"
    run_sweep(load_sweep_config(path), out, workers=1, show_progress=False)
    before = out.read_bytes()
    base = path.parent / "base.yaml"
    base.write_text(base.read_text().replace("hi: 5.0, n: 7", "hi: 4.0, n: 7"))
    with pytest.raises(ConfigError, match="variant 'variant_0': its scenario file .*base.yaml' changed since the sweep file was started"):
        run_sweep(load_sweep_config(path), out, workers=1, show_progress=False)
    assert out.read_bytes() == before


def write_foreign_hdf5(path):
    with h5py.File(path, "w") as h5:
        h5["x"] = np.arange(3)


def write_version_1(path):
    with h5py.File(path, "w") as h5:
        h5.attrs["format"] = store.FORMAT
        h5.attrs["version"] = 1


@pytest.mark.parametrize(
    "make, message",
    [
        (lambda path: path.write_bytes(b"\x00garbage\xff" * 100), "is not an HDF5 file"),
        (lambda path: path.write_bytes(b""), "is not an HDF5 file"),
        (lambda path: path.write_bytes(b"\x89HDF\r\n\x1a\n" + b"\x00" * 64),
         "cannot read it as HDF5"),
        (write_foreign_hdf5, "not a wbimp sweep file"),
        (write_version_1, "is a sweep file of format version 1; this wbimp reads version 3"),
    ],
    ids=["garbage", "empty", "truncated_hdf5", "foreign_hdf5", "version_1"],
)
def test_a_corrupt_or_foreign_output_is_refused_and_left_alone(sweep_file, tmp_path, make, message):
    out = tmp_path / "out.h5"
    make(out)
    before = out.read_bytes()
    with pytest.raises(ConfigError, match=message) as error:
        run_sweep(load_sweep_config(sweep_file), out, workers=1, show_progress=False)
    assert "\n" not in str(error.value)
    assert out.read_bytes() == before


def data_offsets(path):
    """File offsets of the raw data of each dataset (a chunk's for the maps) and of
    the labels' text (in the global heap)."""
    with h5py.File(path, "r") as h5:
        offsets = {name: h5[name].id.get_offset() for name in
                   ("m_adm", "d_adm", "stiffness", "marginal_tolerance", "map_sha256",
                    "scenario_sha256")}
        offsets["map_chunk"] = h5["max_real_compensated"].id.get_chunk_info(2).byte_offset
        offsets["map_chunk_end"] = offsets["map_chunk"] + 7 * 6 * 8 - 16
    content = open(path, "rb").read()
    offsets["labels"] = content.index(b"variant_2")
    offsets["scenario_text"] = content.index(b"stiffness: [5.0]")
    offsets["superblock"] = 0
    offsets["superblock_addresses"] = 8
    return offsets


def corrupt(content, offset, seed=0):
    noise = np.random.default_rng(seed + offset).bytes(16)
    damaged = content[:offset] + noise + content[offset + 16:]
    assert damaged != content and len(damaged) == len(content)
    return damaged


TARGETS = ["labels", "map_chunk", "map_chunk_end", "m_adm", "d_adm", "stiffness",
           "marginal_tolerance", "map_sha256", "scenario_sha256", "scenario_text", "superblock",
           "superblock_addresses"]


@pytest.mark.parametrize("target", TARGETS)
def test_16_bad_bytes_are_refused_in_one_line_and_the_file_left_alone(
        sweep_file, finished, tmp_path, capsys, target):
    content, _ = finished
    out = tmp_path / "sweep.h5"
    out.write_bytes(content)
    offset = data_offsets(out)[target]
    out.write_bytes(corrupt(content, offset))
    damaged = out.read_bytes()
    assert cli.main(["sweep", str(sweep_file), "--out", str(out), "--workers", "1"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("wbimp sweep: error: --out ") and err.count("\n") == 1, err
    assert "damaged" in err or "cannot read it as HDF5" in err or "not an HDF5 file" in err, err
    assert out.read_bytes() == damaged
    assert sorted(p.name for p in tmp_path.iterdir()) == ["sweep.h5"]


def test_16_bad_bytes_anywhere_are_refused_or_change_nothing(plan, finished, tmp_path):
    """At every 128th offset: either a one-line refusal, or the bytes held nothing the
    sweep reads (HDF5 padding, free space) and the results read back unchanged."""
    content, original = finished
    out = tmp_path / "sweep.h5"
    refused = accepted = 0
    for offset in range(0, len(content) - 16, 128):
        out.write_bytes(corrupt(content, offset, seed=1))
        damaged = out.read_bytes()
        try:
            done = store.check_existing(out, plan)
        except ConfigError as error:
            assert "\n" not in str(error)
            assert out.read_bytes() == damaged
            refused += 1
            continue
        assert done.all(), offset
        assert_same_results(read_sweep(out), original)
        accepted += 1
    print(f"{refused} offsets refused, {accepted} harmless")
    assert refused > 0.5 * (refused + accepted), (refused, accepted)


def test_a_pending_checksum_that_is_damaged_is_refused(sweep_file, plan, tmp_path):
    out = tmp_path / "sweep.h5"
    store.create(out, plan)
    with h5py.File(out, "r+") as h5:
        h5["map_sha256"][1] = b"pending\x01"
    with pytest.raises(ConfigError, match=r"variant 'variant_1': .*; the file is damaged"):
        store.check_existing(out, plan)
    with h5py.File(out, "r+") as h5:
        h5["map_sha256"][1] = store.PENDING
    assert store.check_existing(out, plan).tolist() == [False] * 4


def test_a_file_appearing_during_creation_is_not_overwritten(plan, tmp_path):
    out = tmp_path / "sweep.h5"
    out.write_bytes(b"someone else's")
    with pytest.raises(ConfigError, match="appeared while the sweep was being created"):
        store.create(out, plan)
    assert out.read_bytes() == b"someone else's"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["sweep.h5"]


def test_saved_count_of_a_file_that_cannot_be_read_is_none(tmp_path):
    assert store.saved_count(tmp_path / "missing.h5") is None
    (tmp_path / "bad.h5").write_bytes(b"x" * 100)
    assert store.saved_count(tmp_path / "bad.h5") is None


def test_an_unresolved_point_of_a_done_variant_reads_back_as_unresolved(plan, finished, tmp_path):
    out = tmp_path / "sweep.h5"
    out.write_bytes(finished[0])
    arrays = {name: finished[1][name][2].copy() for name in store.RESULT_ARRAYS}
    arrays["max_real_compensated"][1, 4] = np.nan  # what the validity guard leaves there
    store.write_results(out, plan, [(2, arrays)], n_pending=1, show_progress=False)
    data = read_sweep(out)
    expected = np.zeros(data["max_real_compensated"].shape, dtype=bool)
    expected[2, 1, 4] = True
    np.testing.assert_array_equal(data["unresolved_compensated"], expected)
    assert not data["unresolved_uncompensated"].any()
