"""Small sweep files for the tests of wbimp_drake/studies/sweep/ (3-DOF, 7 x 6 grids)."""

import numpy as np

STIFFNESSES = [0.5, 1.0, 2.0, 5.0]
# A 7 x 6 grid keeps each 3-DOF variant at a few milliseconds.
BASE_SCENARIO = """\
preset: linear3dof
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


def assert_same_results(a, b):
    """Bit for bit: every result array, the labels and the done flags."""
    for name in RESULT_ARRAYS:
        assert np.array_equal(a[name], b[name], equal_nan=True), name
    assert a["labels"] == b["labels"]
    assert np.array_equal(a["done"], b["done"])
