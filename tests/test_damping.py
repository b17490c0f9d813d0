"""Double diagonalization (Albu-Schaeffer et al. 2003; docs/architecture.md, section 7)
and the task inertia's regularization, against closed forms.

Lambda = Q Q^T, K = Q diag(k0) Q^T and D_x = 2 Q diag(xi sqrt(k0)) Q^T: in the modal
coordinates z = Q^T x the mass-spring-damper Lambda x'' + D_x x' + K x = 0 splits into
z_i'' + 2 xi w_i z_i' + w_i^2 z_i = 0 with w_i = sqrt(k0_i), so every pole has damping
ratio xi. control/damping.py computes D_x from Lambda^-1 in one eigen-decomposition;
tests/cholesky_damping.py the textbook way, from Lambda's Cholesky factor. Both
paths of each function are checked: the numpy one and numba's.
"""

import numba
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from cholesky_damping import cholesky_route_damping, double_diagonalization
from wbimp_drake.control.damping import modal_damping, singularity_damping

COMPILED_MODAL_DAMPING = numba.njit(cache=True)(modal_damping)
COMPILED_SINGULARITY_DAMPING = numba.njit(cache=True)(singularity_damping)


def random_spd(rng, n, scale=1.0):
    """A well-conditioned random symmetric positive definite matrix."""
    B = rng.standard_normal((n, n))
    return scale * (B @ B.T / n + 0.2 * np.eye(n))


def poles(Lambda, D, K):
    """Eigenvalues of Lambda x'' + D x' + K x = 0 (companion form)."""
    n = Lambda.shape[0]
    A = np.block(
        [[np.zeros((n, n)), np.eye(n)], [-np.linalg.solve(Lambda, K), -np.linalg.solve(Lambda, D)]]
    )
    return np.linalg.eigvals(A)


sizes = st.integers(min_value=1, max_value=6)
seeds = st.integers(min_value=0, max_value=2**32 - 1)
scales = st.sampled_from([1e-2, 1.0, 30.0])


@given(n=sizes, seed=seeds, mass_scale=scales, stiffness_scale=st.sampled_from([1.0, 100.0, 1000.0]))
def test_q_diagonalizes_both_matrices(n, seed, mass_scale, stiffness_scale):
    rng = np.random.default_rng(seed)
    Lambda, K = random_spd(rng, n, mass_scale), random_spd(rng, n, stiffness_scale)
    Q, k0 = double_diagonalization(Lambda, K)
    assert Q.shape == (n, n) and k0.shape == (n,)
    np.testing.assert_allclose(Q @ Q.T, Lambda, rtol=0, atol=1e-10 * np.abs(Lambda).max())
    np.testing.assert_allclose(Q @ np.diag(k0) @ Q.T, K, rtol=0, atol=1e-10 * np.abs(K).max())
    assert np.all(k0 > 0)


@settings(deadline=None)
@given(n=sizes, seed=seeds, xi=st.floats(min_value=0.05, max_value=0.95))
def test_every_mode_has_the_damping_ratio(n, seed, xi):
    rng = np.random.default_rng(seed)
    Lambda = random_spd(rng, n)
    stiffness = rng.uniform(1.0, 1000.0, n)
    K = np.diag(stiffness)
    Q, k0 = double_diagonalization(Lambda, K)
    for D in (modal_damping(np.linalg.inv(Lambda), stiffness, xi),
              COMPILED_MODAL_DAMPING(np.linalg.inv(Lambda), stiffness, xi)):
        np.testing.assert_allclose(D, D.T, atol=1e-10 * np.abs(D).max())
        # Q^T (Lambda^-1 D) Q^-T = diag(2 xi sqrt(k0)): D_x is diagonal in the same modes.
        modal = Q.T @ np.linalg.solve(Lambda, D) @ np.linalg.inv(Q.T)
        np.testing.assert_allclose(modal, np.diag(2 * xi * np.sqrt(k0)),
                                   atol=1e-8 * np.sqrt(k0.max()))
        s = poles(Lambda, D, K)
        assert s.size == 2 * n
        np.testing.assert_allclose(-s.real / np.abs(s), xi, rtol=0, atol=1e-8)
        # ... and the natural frequencies are sqrt(k0), each twice (a conjugate pair).
        np.testing.assert_allclose(np.sort(np.abs(s)), np.repeat(np.sort(np.sqrt(k0)), 2),
                                   rtol=1e-8)


@pytest.mark.parametrize("function", [modal_damping, COMPILED_MODAL_DAMPING])
@pytest.mark.parametrize("m, k, xi", [(1.0, 1.0, 0.7), (7.5, 1000.0, 0.7), (0.02, 100.0, 0.3), (150.0, 5.0, 1.0)])
def test_one_dimensional_closed_form(function, m, k, xi):
    D = function(np.array([[1.0 / m]]), np.array([k]), xi)
    np.testing.assert_allclose(D, [[2 * xi * np.sqrt(k * m)]], rtol=1e-12)
    Q, k0 = double_diagonalization(np.array([[m]]), np.array([[k]]))
    np.testing.assert_allclose(Q @ Q.T, [[m]], rtol=1e-12)
    np.testing.assert_allclose(k0, [k / m], rtol=1e-12)


@pytest.mark.parametrize("function", [modal_damping, COMPILED_MODAL_DAMPING])
@pytest.mark.parametrize(
    "masses, stiffness",
    [
        ([7.5, 7.5, 2.5], [1000.0, 1000.0, 100.0]),
        ([0.3, 2.0, 5.0, 1.0, 0.1, 0.7], [1000.0, 1000.0, 1000.0, 100.0, 100.0, 100.0]),
        ([1.0, 1.0, 1.0], [50.0, 50.0, 50.0]),  # repeated k0: any basis of the eigenspace
    ],
)
def test_diagonal_closed_form(function, masses, stiffness):
    xi = 0.7
    D = function(np.diag(1.0 / np.array(masses)), np.array(stiffness), xi)
    expected = np.diag(2 * xi * np.sqrt(np.multiply(stiffness, masses)))
    np.testing.assert_allclose(D, expected, rtol=1e-12, atol=1e-12 * expected.max())


@settings(deadline=None)
@given(n=sizes, seed=seeds, mass_scale=scales, xi=st.floats(min_value=0.05, max_value=1.0))
def test_one_eigen_decomposition_equals_the_cholesky_route(n, seed, mass_scale, xi):
    """The controller's D_x from Lambda^-1 and diagonal K is the Q-based one."""
    rng = np.random.default_rng(seed)
    Lambda = random_spd(rng, n, mass_scale)
    stiffness = rng.uniform(1.0, 1000.0, n)
    expected = cholesky_route_damping(Lambda, np.diag(stiffness), xi)
    for function in (modal_damping, COMPILED_MODAL_DAMPING):
        D = function(np.linalg.inv(Lambda), stiffness, xi)
        np.testing.assert_allclose(D, expected, rtol=0, atol=1e-9 * np.abs(expected).max())


@pytest.mark.parametrize("function", [singularity_damping, COMPILED_SINGULARITY_DAMPING])
def test_regularization_of_a_redundant_task(function):
    """J Mbar^-1 J^T for a 1-D task of the 3-DOF robot (J = [1, 1, 1], Mbar below) is
    1/2 + 1 = 1.5: a regularization below it adds nothing, one above lifts it there."""
    J = np.ones((1, 3))
    Mbar = np.array([[2.0, 0, 0], [0, 2.0, 1.0], [0, 1.0, 1.0]])
    inner = J @ np.linalg.solve(Mbar, J.T)
    np.testing.assert_allclose(inner, [[1.5]], rtol=1e-14)
    assert function(inner, 0.5) == 0.0
    assert function(inner, 2.0) == pytest.approx(0.5, rel=1e-14)


@pytest.mark.parametrize("function", [singularity_damping, COMPILED_SINGULARITY_DAMPING])
def test_regularization_keeps_a_singular_task_finite(function):
    """A rank-deficient J Mbar^-1 J^T gets its smallest eigenvalue lifted to the
    regularization: its inverse, Lambda, and D_x are then finite."""
    rng = np.random.default_rng(20)
    for _ in range(5):
        B = rng.standard_normal((6, 5))
        inner = B @ B.T  # rank 5
        assert np.linalg.eigvalsh(inner).min() < 1e-12
        damping = function(inner, 1e-6)
        assert damping == pytest.approx(1e-6 - np.linalg.eigvalsh(inner).min(), rel=1e-6)
        regularized = inner + damping * np.eye(6)
        assert np.linalg.eigvalsh(regularized).min() == pytest.approx(1e-6, rel=1e-6)
        D = modal_damping(regularized, rng.uniform(10, 100, 6), 0.7)
        assert np.all(np.isfinite(D))
        # Well away from singular: no regularization at all.
        assert function(inner + np.eye(6), 1e-6) == 0.0
