"""The sweep's HDF5 file: exclusive creation, one writer at a time, checksums.

Layout (format version :data:`FORMAT_VERSION`):

- ``max_real_uncompensated``, ``max_real_compensated``: (n_variants, N_m, N_d),
  one chunk per variant, NaN until computed;
- ``m_adm`` (n_variants, N_m), ``d_adm`` (n_variants, N_d): the grid axes;
- ``stiffness`` (n_variants, n_K; NaN-padded), ``marginal_tolerance`` (n_variants,);
- ``labels``, ``scenarios`` (the resolved scenario YAML of each variant);
- ``scenario_sha256``: the SHA-256 of each variant's scenario text;
- ``inputs``: per variant, the files it reads and their SHA-256 (JSON of
  ``inputs.InputFile`` fields), so a resume whose inputs changed is refused;
- ``map_sha256``: the SHA-256 of each variant's results (:func:`results_digest`),
  or ``pending`` until the variant is done: a variant is done when, and only when,
  its results match this checksum;
- attributes ``format``, ``version``, ``sweep`` (the specification as YAML) and
  ``sweep_sha256``.

The file and all its chunks are allocated when it is created, in a temporary
sibling hard-linked into place only if nothing is there yet. While a sweep runs it
holds an exclusive lock (:func:`SweepLock`) on a sibling lock file. A finished
variant's results are written and flushed before its checksum is, so a killed sweep
leaves a file whose done variants are complete. On resume every stored text, grid
and checksum is compared with the plan, read-only, before anything is written; the
texts are compared with their input paths replaced (``inputs.portable``), so a sweep
whose folder moved resumes, and the inputs by their contents.
"""

import contextlib
import dataclasses
import gc
import hashlib
import json
import os
import re
import sys
import tempfile
import types
import typing
from pathlib import Path

import numpy as np
from tqdm import tqdm

from wbimp_drake.common.errors import ConfigError
from wbimp_drake.output.lock import OutputLock
from wbimp_drake.studies.sweep.inputs import InputFile, first_change, portable
from wbimp_drake.studies.sweep.plan import SweepPlan, sha256

FORMAT = "wbimp-sweep"
FORMAT_VERSION = 3
MAP_ARRAYS = ("max_real_uncompensated", "max_real_compensated")
# Results of a variant, in the order of its checksum.
RESULT_ARRAYS = MAP_ARRAYS + ("m_adm", "d_adm", "stiffness", "marginal_tolerance")
PENDING = b"pending"
_CREATING = ".wbimp-creating-"


def SweepLock(path: str | Path) -> OutputLock:
    """The sweep file's OutputLock (wbimp_drake/output/lock.py), for the whole sweep."""
    return OutputLock(path, writer="sweep")


def remove_stale_creations(path: str | Path) -> None:
    """Removes the temporary files of a killed creation of ``path``; the caller holds
    its lock, so nobody else can be writing them."""
    prefix = f".{Path(path).name}{_CREATING}"
    for stale in Path(path).absolute().parent.iterdir():
        if stale.name.startswith(prefix):
            stale.unlink(missing_ok=True)


def results_digest(arrays: dict[str, np.ndarray], stiffness_size: int) -> str:
    """SHA-256 of a variant's results: RESULT_ARRAYS as little-endian float64 bytes."""
    digest = hashlib.sha256()
    for values in _stored_results(arrays, stiffness_size).values():
        digest.update(np.ascontiguousarray(values, dtype="<f8").tobytes())
    return digest.hexdigest()


def _stored_results(arrays, stiffness_size):
    """The arrays as the file stores them (stiffness NaN-padded)."""
    stiffness = np.full(stiffness_size, np.nan)
    values = np.atleast_1d(arrays["stiffness"])
    stiffness[: values.size] = values
    stored = {name: np.asarray(arrays[name], dtype=float) for name in RESULT_ARRAYS}
    stored["stiffness"] = stiffness
    return stored


def create(path: Path, plan: SweepPlan) -> None:
    """Creates the sweep file with every chunk allocated (NaN), all or nothing.

    The caller holds the SweepLock and has removed the temporary files of a killed
    creation (:func:`remove_stale_creations`). The file is linked into place only if
    ``path`` does not exist. An OS error (a full disk) is a one-line ConfigError.
    """
    path = Path(path)
    with _quiet_failed_hdf5_ids():
        try:
            _create(path, plan)
        except OSError as error:
            reason = os_reason(error)
            error.__traceback__ = None  # its frames hold the failed ids: free them here
        else:
            return
    raise ConfigError(f"--out {str(path)!r}: cannot create it: {reason}")


@contextlib.contextmanager
def _quiet_failed_hdf5_ids():
    """After a failed write (a full disk), each HDF5 id h5py frees fails to close again,
    and its destructor prints the traceback (through sys.excepthook, then
    sys.unraisablehook); the OSError already says why."""
    hooks = sys.excepthook, sys.unraisablehook

    def failed_release(error: BaseException) -> bool:
        return isinstance(error, RuntimeError) and "ref count" in str(error)

    def excepthook(kind: type[BaseException], error: BaseException,
                   traceback: types.TracebackType | None) -> None:
        if not failed_release(error):
            hooks[0](kind, error, traceback)

    def unraisablehook(unraisable: typing.Any) -> None:
        if not failed_release(unraisable.exc_value):
            hooks[1](unraisable)

    sys.excepthook, sys.unraisablehook = excepthook, unraisablehook
    try:
        yield
    finally:
        gc.collect()
        sys.excepthook, sys.unraisablehook = hooks


def os_reason(error: OSError) -> str:
    """An OSError in a few words; h5py's carry the errno inside a long text."""
    found = re.search(r"errno = (\d+)", str(error))
    if found:
        return os.strerror(int(found.group(1)))
    return first_line(error.strerror) if error.strerror else first_line(error)


def _create(path, plan):
    import h5py

    handle, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}{_CREATING}")
    os.close(handle)
    try:
        # v108: no superblock consistency flags, so a killed writer leaves a file that
        # opens again; checksummed metadata; dense attribute storage for long specs.
        with h5py.File(tmp, "w", libver=("v108", "v108")) as h5:
            _layout(h5, plan, h5py)
        os.chmod(tmp, 0o666 & ~_umask())
        try:
            os.link(tmp, path)
        except FileExistsError:
            raise ConfigError(f"--out {str(path)!r} appeared while the sweep was being "
                              "created; run the command again") from None
    finally:
        Path(tmp).unlink(missing_ok=True)


def _layout(h5, plan, h5py):
    n = len(plan.labels)
    n_m, n_d = plan.shape
    h5.attrs["format"] = FORMAT
    h5.attrs["version"] = FORMAT_VERSION
    h5.attrs["sweep"] = plan.spec
    h5.attrs["sweep_sha256"] = sha256(plan.spec)
    strings = h5py.string_dtype()
    h5.create_dataset("labels", data=np.array(plan.labels, dtype=object), dtype=strings)
    h5.create_dataset("scenarios", data=np.array(plan.scenarios, dtype=object), dtype=strings)
    h5.create_dataset("scenario_sha256", data=np.array([sha256(s) for s in plan.scenarios],
                                                       dtype="S64"))
    h5.create_dataset("inputs", dtype=strings, data=np.array(
        [json.dumps([dataclasses.astuple(f) for f in files]) for files in plan.inputs],
        dtype=object))
    h5.create_dataset("map_sha256", data=np.full(n, PENDING, dtype="S64"))
    dcpl = h5py.h5p.create(h5py.h5p.DATASET_CREATE)
    dcpl.set_alloc_time(h5py.h5d.ALLOC_TIME_EARLY)
    for name in MAP_ARRAYS:
        h5.create_dataset(name, shape=(n, n_m, n_d), dtype="f8", chunks=(1, n_m, n_d),
                          fillvalue=np.nan, dcpl=dcpl)
    h5.create_dataset("m_adm", shape=(n, n_m), dtype="f8", fillvalue=np.nan)
    h5.create_dataset("d_adm", shape=(n, n_d), dtype="f8", fillvalue=np.nan)
    h5.create_dataset("stiffness", shape=(n, plan.stiffness_size), dtype="f8", fillvalue=np.nan)
    h5.create_dataset("marginal_tolerance", shape=(n,), dtype="f8", fillvalue=np.nan)


def _umask():
    umask = os.umask(0)
    os.umask(umask)
    return umask


def write_results(path: str | Path, plan: SweepPlan, results: typing.Iterable[tuple[int, dict]],
                  n_pending: int, show_progress: bool) -> None:
    """Stores each (index, arrays) as it arrives: results, flush, checksum, flush."""
    import h5py

    if n_pending == 0:
        return  # the file stays as it is
    try:
        h5 = h5py.File(path, "r+")
    except OSError as error:
        raise ConfigError(f"--out {str(path)!r}: cannot open it for writing "
                          f"({first_line(error)})") from None
    n = len(plan.labels)
    with h5, tqdm(total=n, initial=n - n_pending, desc="sweep", unit="variant",
                  disable=None if show_progress else True) as progress:
        for index, arrays in results:
            for name, values in _stored_results(arrays, plan.stiffness_size).items():
                h5[name][index] = values
            h5.flush()
            h5["map_sha256"][index] = results_digest(arrays, plan.stiffness_size).encode()
            h5.flush()
            progress.update(1)


def first_line(error: BaseException | str) -> str:
    text = str(error).strip()
    return text.splitlines()[0] if text else type(error).__name__


def text(value: bytes | str) -> str:
    return value.decode() if isinstance(value, bytes) else str(value)


def read_sweep(path: str | Path) -> dict:
    """The arrays of a sweep file, by dataset name (texts as lists of str).

    ``done`` (n_variants,) marks the variants whose results are stored, and
    ``unresolved_uncompensated`` / ``unresolved_compensated`` (as in polemap.npz) the
    points of a done variant that have no verdict: NaN in its stored map
    (analysis/resolution.py).
    """
    import h5py

    with h5py.File(path, "r") as h5:
        data = {name: h5[name][()] for name in h5}
        data["sweep"] = text(h5.attrs["sweep"])
        data["version"] = int(h5.attrs["version"])
    data["labels"] = [text(s) for s in data["labels"]]
    data["scenarios"] = [text(s) for s in data["scenarios"]]
    data["inputs"] = [stored_inputs(s) for s in data["inputs"]]
    data["done"] = data["map_sha256"] != PENDING
    for name in MAP_ARRAYS:
        unresolved = "unresolved_" + name[len("max_real_"):]
        data[unresolved] = np.isnan(data[name]) & data["done"][:, None, None]
    return data


def saved_count(path: str | Path) -> tuple[int, int] | None:
    """(variants done, variants) of a sweep file, or None if it cannot be read."""
    import h5py

    try:
        with h5py.File(path, "r") as h5:
            checksums = h5["map_sha256"][:]
        return int((checksums != PENDING).sum()), checksums.size
    except Exception:  # noqa: BLE001 (only a courtesy line after Ctrl+C depends on it)
        return None


def check_existing(path: str | Path, plan: SweepPlan) -> np.ndarray:
    """The done mask of an existing sweep file of this same sweep; reads only.

    Anything else (another file, another sweep, a variant that now resolves
    differently, a damaged file) is a one-line ConfigError.
    """
    import h5py

    where = f"--out {str(path)!r}"
    if not h5py.is_hdf5(path):
        raise ConfigError(f"{where} exists and is not an HDF5 file; refusing to overwrite it "
                          "(remove it or choose another --out)")
    try:
        h5 = h5py.File(path, "r")
    except Exception as error:  # noqa: BLE001 (h5py raises many kinds on a damaged file)
        raise ConfigError(f"{where}: cannot read it as HDF5 ({first_line(error)}); "
                          "refusing to overwrite it") from None
    try:
        with h5:
            return _check_contents(h5, plan, where)
    except ConfigError:
        raise
    except Exception as error:  # noqa: BLE001 (whatever a damaged file makes h5py raise)
        raise ConfigError(f"{where} is damaged: reading it fails ({type(error).__name__}: "
                          f"{first_line(error)}); remove it or choose another --out") from None


def _check_contents(h5, plan, where):
    damaged = "; the file is damaged (remove it or choose another --out)"
    if h5.attrs.get("format") != FORMAT:
        raise ConfigError(f"{where} is an HDF5 file but not a wbimp sweep file; refusing "
                          "to overwrite it (remove it or choose another --out)")
    version = h5.attrs.get("version")
    if version != FORMAT_VERSION:
        raise ConfigError(f"{where} is a sweep file of format version {version}; this wbimp "
                          f"reads version {FORMAT_VERSION}")
    spec = text(h5.attrs.get("sweep", ""))
    if text(h5.attrs.get("sweep_sha256", "")) != sha256(spec):
        raise ConfigError(f"{where}: its sweep specification does not match its checksum"
                          + damaged)
    n = len(plan.labels)
    if "inputs" not in h5 or h5["inputs"].shape != (n,):
        raise ConfigError(f"{where}: dataset 'inputs' is missing or not of shape {(n,)}"
                          + damaged)
    inputs = [_inputs_of(h5, index, damaged, where) for index in range(n)]
    if portable(spec, inputs[0]) != portable(plan.spec, plan.inputs[0]):
        raise ConfigError(f"{where} holds a different sweep specification; resume it with the "
                          "sweep file it was started with, or choose another --out")
    expected = {name: (n, *plan.shape) for name in MAP_ARRAYS}
    expected.update(labels=(n,), scenarios=(n,), scenario_sha256=(n,), map_sha256=(n,),
                    m_adm=(n, plan.shape[0]), d_adm=(n, plan.shape[1]),
                    stiffness=(n, plan.stiffness_size), marginal_tolerance=(n,))
    for name, shape in expected.items():
        if name not in h5 or h5[name].shape != shape:
            raise ConfigError(f"{where}: dataset {name!r} is missing or not of shape {shape}"
                              + damaged)
    checksums = h5["map_sha256"][:]
    for index in range(n):
        _check_variant(h5, plan, index, (checksums[index], inputs[index]), f"{where}: variant "
                       f"{plan.labels[index]!r}", damaged)
    return checksums != PENDING


def stored_inputs(value: bytes | str) -> list[InputFile]:
    """The InputFile list of one entry of the ``inputs`` dataset."""
    return [InputFile(*map(str, fields)) for fields in json.loads(text(value))]


def _inputs_of(h5, index, damaged, where):
    try:
        files = stored_inputs(h5["inputs"][index])
    except (ValueError, TypeError):
        raise ConfigError(f"{where}: the inputs of variant {index} do not read" + damaged) from None
    return files


def _check_variant(h5, plan, index, stored, where, damaged):
    """Refuses a variant whose label, inputs, scenario, grid or results differ from the plan."""
    checksum, inputs = stored
    if text(h5["labels"][index]) != plan.labels[index]:
        raise ConfigError(f"{where}: the file's label for it is "
                          f"{text(h5['labels'][index])!r}" + damaged)
    scenario = text(h5["scenarios"][index])
    if bytes(h5["scenario_sha256"][index]) != sha256(scenario).encode():
        raise ConfigError(f"{where}: its stored scenario does not match its checksum" + damaged)
    change = first_change(inputs, plan.inputs[index])
    if change:
        raise ConfigError(f"{where}: {change}; restore it, or choose another --out")
    if portable(scenario, inputs) != portable(plan.scenarios[index], plan.inputs[index]):
        raise ConfigError(
            f"{where} now resolves to another scenario than when the file was started (the "
            "scenario file, a file it extends or wbimp's defaults changed); choose another --out"
        )
    if checksum == PENDING:
        return
    m_values, d_values = plan.grids[index]
    if not (np.array_equal(h5["m_adm"][index], m_values)
            and np.array_equal(h5["d_adm"][index], d_values)):
        raise ConfigError(f"{where}: its stored grid differs from its scenario's" + damaged)
    stored = {name: h5[name][index] for name in RESULT_ARRAYS}
    if results_digest(stored, plan.stiffness_size).encode() != bytes(checksum):
        raise ConfigError(f"{where}: its results do not match their checksum" + damaged)
