"""wbimp_drake.common.small_linalg: the scalar-loop linear algebra against numpy."""

import numpy as np
import pytest
from numpy.testing import assert_allclose

from wbimp_drake.common.small_linalg import (
    cholesky_factor,
    cholesky_solve_factor,
    determinant_lu,
    inverse_square_root,
    jacobi_eigh,
    spd_inverse,
)


def _spd(n, seed):
    rng = np.random.default_rng(seed)
    X = rng.standard_normal((n, n))
    return X @ X.T + n * np.eye(n)


@pytest.mark.parametrize("n, seed", [(1, 0), (3, 1), (6, 2), (13, 3)])
def test_cholesky_and_solve_against_numpy(n, seed):
    A = _spd(n, seed)
    L, ok = cholesky_factor(A)
    assert ok
    assert_allclose(L, np.linalg.cholesky(A), rtol=1e-12, atol=1e-12)
    b = np.arange(1.0, n + 1)
    assert_allclose(cholesky_solve_factor(L, b), np.linalg.solve(A, b), rtol=1e-11, atol=1e-12)
    inverse = spd_inverse(A)
    assert_allclose(inverse, np.linalg.inv(A), rtol=1e-11, atol=1e-13)
    assert_allclose(inverse, inverse.T, rtol=0, atol=0)


def test_cholesky_reports_a_matrix_that_is_not_positive_definite():
    _, ok = cholesky_factor(np.array([[1.0, 2.0], [2.0, 1.0]]))
    assert not ok


@pytest.mark.parametrize("n, seed", [(2, 4), (5, 5), (8, 6)])
def test_determinant_against_numpy(n, seed):
    A = np.random.default_rng(seed).standard_normal((n, n))
    assert_allclose(determinant_lu(A), np.linalg.det(A), rtol=1e-12, atol=0)


def test_determinant_by_hand():
    assert determinant_lu(np.array([[0.0, 2.0], [3.0, 0.0]])) == -6.0  # one row swap
    assert determinant_lu(np.array([[1.0, 2.0], [2.0, 4.0]])) == 0.0


@pytest.mark.parametrize("n, seed", [(3, 7), (6, 8), (13, 9)])
def test_jacobi_eigh_and_inverse_square_root_against_numpy(n, seed):
    S = _spd(n, seed)
    w, V = jacobi_eigh(S)
    assert_allclose(np.sort(w), np.linalg.eigvalsh(S), rtol=1e-12, atol=0)
    assert_allclose(V @ np.diag(w) @ V.T, S, rtol=0, atol=1e-11 * np.abs(S).max())
    assert_allclose(V.T @ V, np.eye(n), rtol=0, atol=1e-13)
    R = inverse_square_root(S)
    assert_allclose(R @ S @ R, np.eye(n), rtol=0, atol=1e-11)


def test_jacobi_of_a_diagonal_matrix_is_itself():
    w, V = jacobi_eigh(np.diag([3.0, -1.0, 2.0]))
    assert_allclose(w, [3.0, -1.0, 2.0], rtol=0, atol=0)
    assert_allclose(V, np.eye(3), rtol=0, atol=0)


def test_spd_inverse_refuses_an_indefinite_matrix():
    with pytest.raises(ValueError, match=r"^spd_inverse: the matrix is not positive definite$"):
        spd_inverse(np.array([[1.0, 0.0], [0.0, -1.0]]))
