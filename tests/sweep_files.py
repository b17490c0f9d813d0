"""Small sweep files for the tests of wbimp_drake/studies/sweep/ (3-DOF, 7 x 6 grids)."""

import json

import numpy as np
import pytest

STIFFNESSES = [0.5, 1.0, 2.0, 5.0]
# A 7 x 6 grid keeps each 3-DOF variant at a few milliseconds.
BASE_SCENARIO = """\
extends: linear3dof
polemap:
  m_adm: {lo: 0.05, hi: 5.0, n: 7, log: true}
  d_adm: {lo: 0.05, hi: 5.0, n: 6, log: true}
"""
SWEEP = """\
description: "test sweep"
scenario: base.yaml
variants:
{variants}
"""
RESULT_ARRAYS = ("max_real_uncompensated", "max_real_compensated", "m_adm", "d_adm", "stiffness",
                 "marginal_tolerance")


def write_sweep(directory, stiffnesses=STIFFNESSES, extra=()):
    """A sweep over the TCP stiffness (one variant per value) on the 3-DOF robot."""
    directory.mkdir(parents=True, exist_ok=True)
    (directory / "base.yaml").write_text(BASE_SCENARIO)
    others = "".join(f", {entry!r}" for entry in extra)
    variants = "\n".join(f'  - ["impedance.stiffness=[{k}]"{others}]' for k in stiffnesses)
    path = directory / "sweep.yaml"
    path.write_text(SWEEP.format(variants=variants))
    return path


# Variants that compute the same in threes and twos: the model error is inactive
# (every scale 0) in all but the last two, so its seed and draw draw nothing; the
# last two differ only in an active error's seed.
DUPLICATES = [
    ["impedance.stiffness=[1.0]", "impedance.model_error.seed=0"],
    ["impedance.stiffness=[1.0]", "impedance.model_error.seed=1"],
    ["impedance.stiffness=[2.0]", "impedance.model_error.seed=2"],
    ["impedance.stiffness=[1.0]", "impedance.model_error.draw=fixed"],
    ["impedance.stiffness=[2.0]"],
    ["impedance.model_error.mass_scale=0.3", "impedance.model_error.seed=0"],
    ["impedance.model_error.mass_scale=0.3", "impedance.model_error.seed=1"],
]
# Per variant of DUPLICATES, the first that computes the same.
DUPLICATES_COMPUTED_AS = [0, 0, 2, 0, 2, 5, 6]


def write_variants(directory, variants):
    """A sweep of the given variants (lists of overrides) on the 3-DOF robot."""
    directory.mkdir(parents=True, exist_ok=True)
    (directory / "base.yaml").write_text(BASE_SCENARIO)
    lines = "\n".join(f"  - {json.dumps(variant)}" for variant in variants)
    path = directory / "sweep.yaml"
    path.write_text(SWEEP.format(variants=lines))
    return path


def assert_same_results(a, b):
    """Bit for bit: every result array, the labels and the done flags."""
    for name in RESULT_ARRAYS:
        assert np.array_equal(a[name], b[name], equal_nan=True), name
    assert a["labels"] == b["labels"]
    assert np.array_equal(a["done"], b["done"])


@pytest.fixture(scope="module")
def sweep_file(tmp_path_factory):
    """The 4-variant stiffness sweep file (import this fixture into a test module)."""
    return write_sweep(tmp_path_factory.mktemp("spec"))


@pytest.fixture(scope="module")
def duplicates_file(tmp_path_factory):
    """The sweep of DUPLICATES (import this fixture into a test module)."""
    return write_variants(tmp_path_factory.mktemp("duplicates"), DUPLICATES)


@pytest.fixture(scope="module")
def duplicates_in_one_go(duplicates_file, tmp_path_factory):
    """read_sweep of the DUPLICATES sweep computed in this process in one call."""
    from wbimp_drake.studies.sweep import load_sweep_config, read_sweep, run_sweep

    out = tmp_path_factory.mktemp("duplicates_in_one_go") / "sweep.h5"
    run_sweep(load_sweep_config(duplicates_file), out, workers=1, show_progress=False)
    return read_sweep(out)


@pytest.fixture(scope="module")
def in_process(sweep_file, tmp_path_factory):
    """read_sweep of the sweep computed in this process, the reference of the others."""
    from wbimp_drake.studies.sweep import load_sweep_config, read_sweep, run_sweep

    out = tmp_path_factory.mktemp("in_process") / "sweep.h5"
    result = run_sweep(load_sweep_config(sweep_file), out, workers=1, show_progress=False)
    assert result.backend == "in-process"
    return read_sweep(out)
