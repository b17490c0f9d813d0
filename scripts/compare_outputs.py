"""Compares two output trees of wbimp (``reproduce``, ``run``, ``polemap``, ``sweep``).

Every claims.json must be identical; every other JSON number and every array in
.npz and .h5 files must agree to --tolerance (relative to max(1, |value|)). Timing
fields (wall_time, elapsed...) are skipped. Prints one JSON line and exits 1 on any
difference, so refactorings can prove that behaviour is unchanged:

    python scripts/compare_outputs.py OLD_DIR NEW_DIR [--tolerance 1e-9]
"""

import argparse
import json
import sys
from pathlib import Path

import h5py
import numpy as np

TIMING_KEYS = ("wall_time", "elapsed", "seconds", "real_time_factor")


def _numbers_differ(a, b, tolerance):
    a, b = np.asarray(a), np.asarray(b)
    if a.shape != b.shape:
        return f"shape {a.shape} != {b.shape}"
    if a.dtype.kind in "fc" or b.dtype.kind in "fc":
        a, b = a.astype(complex if "c" in a.dtype.kind + b.dtype.kind else float), b.astype(
            complex if "c" in a.dtype.kind + b.dtype.kind else float
        )
        same_nan = np.isnan(a) & np.isnan(b) if a.dtype.kind == "f" else np.isnan(a) & np.isnan(b)
        scale = np.maximum(1.0, np.abs(a))
        bad = ~same_nan & ~(np.abs(a - b) <= tolerance * scale)
        bad &= ~((a == b))  # equal infinities
        if np.any(bad):
            return f"max difference {np.nanmax(np.abs(a - b)[bad]):.3e}"
        return None
    return None if np.array_equal(a, b) else "values differ"


def _compare_json(a, b, tolerance, path=""):
    if isinstance(a, dict) and isinstance(b, dict):
        problems = []
        for key in sorted(set(a) | set(b)):
            if any(t in key for t in TIMING_KEYS):
                continue
            if key not in a or key not in b:
                problems.append(f"{path}.{key}: only in {'new' if key in b else 'old'}")
                continue
            problems += _compare_json(a[key], b[key], tolerance, f"{path}.{key}")
        return problems
    if isinstance(a, list) and isinstance(b, list) and len(a) == len(b):
        problems = []
        for i, (x, y) in enumerate(zip(a, b)):
            problems += _compare_json(x, y, tolerance, f"{path}[{i}]")
        return problems
    if isinstance(a, (int, float)) and isinstance(b, (int, float)) and not isinstance(a, bool):
        why = _numbers_differ(float(a), float(b), tolerance)
        return [f"{path}: {a} != {b} ({why})"] if why else []
    return [] if a == b else [f"{path}: {a!r} != {b!r}"]


def _h5_arrays(path):
    arrays = {}
    with h5py.File(path, "r") as f:
        f.visititems(lambda name, obj: arrays.__setitem__(name, obj[()]) if isinstance(obj, h5py.Dataset) else None)
    return arrays


def compare_file(old, new, tolerance):
    if old.name == "claims.json":
        a, b = json.loads(old.read_text()), json.loads(new.read_text())
        return [] if a == b else [f"{new}: claims differ"]
    if old.suffix == ".json":
        return [f"{new}{p}" for p in _compare_json(json.loads(old.read_text()), json.loads(new.read_text()), tolerance)]
    if old.suffix in (".npz", ".h5"):
        load = (lambda p: dict(np.load(p, allow_pickle=False))) if old.suffix == ".npz" else _h5_arrays
        a, b = load(old), load(new)
        problems = [f"{new}:{k}: only in one" for k in set(a) ^ set(b)]
        for key in sorted(set(a) & set(b)):
            if any(t in key for t in TIMING_KEYS):
                continue
            why = _numbers_differ(a[key], b[key], tolerance)
            if why:
                problems.append(f"{new}:{key}: {why}")
        return problems
    return []


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("old", type=Path)
    parser.add_argument("new", type=Path)
    parser.add_argument("--tolerance", type=float, default=1e-9)
    args = parser.parse_args(argv)
    problems, compared = [], 0
    for old in sorted(args.old.rglob("*")):
        if old.suffix not in (".json", ".npz", ".h5"):
            continue
        new = args.new / old.relative_to(args.old)
        if not new.exists():
            problems.append(f"{new}: missing")
            continue
        compared += 1
        problems += compare_file(old, new, args.tolerance)
    print(json.dumps({"compared": compared, "differences": len(problems), "first": problems[:20]}))
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main())
