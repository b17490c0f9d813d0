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


def times_sparse(A, S):
    """A @ S for a float matrix S of few nonzeros per column (robot/couplings.py's S).

    For AutoDiffXd entries only the products with S's nonzeros are formed (the dense
    product's other terms add exact zeros): for Justin's 21 x 20 S a twentieth of the
    work, which Linearize repeats at every evaluation of the controller.
    """
    A = np.asarray(A)
    if A.dtype != object:
        return A @ S
    product = np.empty((A.shape[0], S.shape[1]), dtype=object)
    for j in range(S.shape[1]):
        column = 0.0 * A[:, 0]
        for k in np.flatnonzero(S[:, j]):
            column = column + A[:, k] * S[k, j]
        product[:, j] = column
    return product


def congruence(M, S):
    """S^T M S for a float S of few nonzeros per column, as S^T (M S) by times_sparse."""
    M = np.asarray(M)
    if M.dtype != object:
        return S.T @ M @ S
    return times_sparse(times_sparse(M, S).T, S).T
