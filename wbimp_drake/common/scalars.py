"""Scalar helpers for code that runs as double and as AutoDiffXd.

Each function here is what numpy (or Eigen) does, for float arrays and object arrays
of AutoDiffXd alike; common/jit.py gives the compiled float path its own
implementation of each (scalar loops of common/small_linalg.py where numba's LAPACK
wrappers would cost its cold start).
"""

import numpy as np

from pydrake.autodiffutils import AutoDiffXd, ExtractValue
from pydrake.math import inv


def float_value(scalar: float | AutoDiffXd) -> float:
    """The value of a float or AutoDiffXd scalar, as a float (the real part of a
    complex one in compiled code, common/jit.py): what comparisons in the law read."""
    return scalar.value() if isinstance(scalar, AutoDiffXd) else float(scalar)


def float_values(array: np.ndarray) -> np.ndarray:
    """The values of an array of floats or AutoDiffXd, as a float array of its shape."""
    array = np.asarray(array)
    if array.dtype != object:
        return array.astype(float)
    return ExtractValue(array.reshape(-1, 1)).reshape(array.shape)


def zeros(shape: int | tuple[int, ...], like: np.ndarray) -> np.ndarray:
    """Zeros of ``shape`` that mix with the entries of ``like``: float zeros here (they
    combine with floats and AutoDiffXd alike), ``like``'s dtype in compiled code, where
    the complex-step derivatives (common/complex_step.py) need one dtype per variable."""
    return np.zeros(shape)


def cast_like(values: np.ndarray, like: np.ndarray) -> np.ndarray:
    """``values`` (floats) in ``like``'s scalar type where a product needs one: here
    as they are (numpy mixes floats with AutoDiffXd); complex in compiled code with a
    complex ``like``, as numba's matrix products want equal dtypes."""
    return values


def inverse(matrix: np.ndarray) -> np.ndarray:
    """The inverse of a square matrix of floats or of AutoDiffXd (Eigen's, both)."""
    return inv(matrix)


def spd_inverse(matrix: np.ndarray) -> np.ndarray:
    """The inverse of a symmetric positive definite matrix, for any scalar type."""
    return inv(matrix)


def determinant(matrix: np.ndarray) -> object:
    """Determinant of a symmetric positive definite matrix, for any scalar type
    (Gaussian elimination without pivoting for AutoDiffXd)."""
    if matrix.dtype != object:
        return np.linalg.det(matrix)
    a = np.array(matrix, dtype=object)
    result = 1.0
    for k in range(a.shape[0]):
        result = result * a[k, k]
        a[k + 1 :, k + 1 :] = a[k + 1 :, k + 1 :] - np.outer(a[k + 1 :, k], a[k, k + 1 :]) / a[k, k]
    return result


def symmetric_eigen(matrix: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(w, V) with matrix = V diag(w) V^T for a symmetric float matrix (any order of w)."""
    return np.linalg.eigh(matrix)


def is_positive_definite(matrix: np.ndarray) -> bool:
    """Whether the symmetric float ``matrix`` is positive definite (a Cholesky factor exists)."""
    try:
        np.linalg.cholesky(matrix)
        return True
    except np.linalg.LinAlgError:
        return False


def saturate(value: np.ndarray, limit: object) -> np.ndarray:
    """Clips each entry of value to [-limit, limit] (limit: one bound or one per entry).

    np.clip's result without its fixed cost, which dominates on a few entries; for
    float and AutoDiffXd entries alike (an entry within its bounds keeps its
    derivatives).
    """
    limit = np.asarray(limit, dtype=float)
    return np.minimum(np.maximum(value, -limit), limit)


def times_sparse(A: np.ndarray, S: np.ndarray) -> np.ndarray:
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


def congruence(M: np.ndarray, S: np.ndarray) -> np.ndarray:
    """S^T M S for a float S of few nonzeros per column, as S^T (M S) by times_sparse."""
    M = np.asarray(M)
    if M.dtype != object:
        return S.T @ M @ S
    return times_sparse(times_sparse(M, S).T, S).T
