"""The scalar-loop linear algebra of the compiled float path (common/small_linalg.py)
against numpy's LAPACK, compiled by numba and as plain Python."""

import numba
import numpy as np
import pytest

from wbimp_drake.common import small_linalg


def random_spd(rng, n):
    B = rng.standard_normal((n, n))
    return B @ B.T / n + 0.5 * np.eye(n)


@pytest.fixture(params=["python", "compiled"])
def compile_(request):
    return (lambda f: f) if request.param == "python" else numba.njit(cache=True)


def test_spd_inverse_and_cholesky(compile_):
    rng = np.random.default_rng(1)
    for n in (1, 3, 10):
        A = random_spd(rng, n)
        L, ok = compile_(small_linalg.cholesky_factor)(A)
        assert ok
        np.testing.assert_allclose(L, np.linalg.cholesky(A), rtol=1e-13, atol=1e-14)
        inverse = compile_(small_linalg.spd_inverse)(A)
        np.testing.assert_allclose(inverse, np.linalg.inv(A), rtol=0,
                                   atol=1e-14 * np.linalg.cond(A) * np.abs(inverse).max())
        b = rng.standard_normal(n)
        np.testing.assert_allclose(compile_(small_linalg.cholesky_solve_factor)(L, b),
                                   np.linalg.solve(A, b), rtol=1e-12, atol=1e-13)


def test_an_indefinite_matrix_has_no_cholesky_factor(compile_):
    assert not compile_(small_linalg.cholesky_factor)(np.diag([1.0, -1e-12, 2.0]))[1]
    with pytest.raises(ValueError, match="not positive definite"):
        compile_(small_linalg.spd_inverse)(np.diag([1.0, 0.0]))


def test_determinant_lu(compile_):
    rng = np.random.default_rng(2)
    for n in (1, 4, 6):
        A = rng.standard_normal((n, n))
        np.testing.assert_allclose(compile_(small_linalg.determinant_lu)(A), np.linalg.det(A),
                                   rtol=1e-13)
    assert compile_(small_linalg.determinant_lu)(np.ones((3, 3))) == pytest.approx(0.0, abs=1e-15)


def test_jacobi_eigh(compile_):
    rng = np.random.default_rng(3)
    for n in (2, 6):
        S = random_spd(rng, n) * rng.uniform(1.0, 100.0)
        w, V = compile_(small_linalg.jacobi_eigh)(S)
        np.testing.assert_allclose(np.sort(w), np.linalg.eigvalsh(S), rtol=1e-13)
        np.testing.assert_allclose(V.T @ V, np.eye(n), rtol=0, atol=1e-14)
        np.testing.assert_allclose(V @ np.diag(w) @ V.T, S, rtol=0, atol=1e-13 * np.abs(S).max())
