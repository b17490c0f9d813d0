"""Scalar helpers for code that runs as double and as AutoDiffXd."""

import numpy as np

from pydrake.autodiffutils import AutoDiffXd, ExtractValue
from pydrake.math import inv


def float_value(scalar):
    """The value of a float or AutoDiffXd scalar, as a float."""
    return scalar.value() if isinstance(scalar, AutoDiffXd) else float(scalar)


def float_values(array):
    """The values of an array of floats or AutoDiffXd, as a float array of its shape."""
    array = np.asarray(array)
    if array.dtype != object:
        return array.astype(float)
    return ExtractValue(array.reshape(-1, 1)).reshape(array.shape)


def inverse(matrix):
    """The inverse of a square matrix of floats or of AutoDiffXd (Eigen's, both)."""
    return inv(matrix)


def saturate(value, limit):
    """Clips each entry of value to [-limit, limit] (limit: one bound or one per entry).

    np.clip's result without its fixed cost, which dominates on a few entries; for
    float and AutoDiffXd entries alike (an entry within its bounds keeps its
    derivatives).
    """
    limit = np.asarray(limit, dtype=float)
    return np.minimum(np.maximum(value, -limit), limit)
