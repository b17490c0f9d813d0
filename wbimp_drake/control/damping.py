"""Damping design by double diagonalization (Albu-Schaeffer et al. 2003).

The math: docs/architecture.md, section 7.
"""

import numpy as np
from numba.extending import overload, register_jitable

from wbimp_drake.common.jit_cache import compiled_from

compiled_from(__file__)


def has_cholesky_factor(matrix):
    """Whether the symmetric ``matrix`` is positive definite (LAPACK's Cholesky succeeds)."""
    try:
        np.linalg.cholesky(matrix)
        return True
    except np.linalg.LinAlgError:
        return False


@overload(has_cholesky_factor)
def _has_cholesky_factor_compiled(matrix):
    # numba catches only Exception itself; its cholesky raises only for this reason.
    def implementation(matrix):
        try:
            np.linalg.cholesky(matrix)
            return True
        except Exception:
            return False

    return implementation


@register_jitable
def singularity_damping(inner_values, regularization):
    """What to add to the diagonal of J Mbar^-1 J^T before inverting it.

    Zero away from singularities, so Lambda and the null-space projector are exact
    there; near one (smallest eigenvalue below ``regularization``) the difference, so
    the inverse stays bounded. Compiled by numba on the controller's float path
    (common/jit.py).
    """
    # The common case, cheaply: a Cholesky factor exists iff all eigenvalues > regularization.
    if has_cholesky_factor(inner_values - regularization * np.eye(inner_values.shape[0])):
        return 0.0
    smallest = np.linalg.eigvalsh(0.5 * (inner_values + inner_values.T)).min()
    return max(0.0, regularization - smallest)


def task_inertia(J, Mbar, regularization=0.0):
    """Lambda = (J Mbar^-1 J^T)^-1, damped near singular J so that it stays finite."""
    inner = J @ np.linalg.solve(Mbar, J.T)
    damping = singularity_damping(inner, regularization)
    return np.linalg.inv(inner + damping * np.eye(inner.shape[0]))


def double_diagonalization(Lambda, K):
    """Q and k0 with Lambda = Q Q^T and K = Q diag(k0) Q^T.

    With Lambda = L L^T (Cholesky), L^-1 K L^-T = U diag(k0) U^T, and Q = L U.
    """
    L = np.linalg.cholesky(Lambda)
    L_inv = np.linalg.inv(L)
    k0, U = np.linalg.eigh(L_inv @ K @ L_inv.T)
    return L @ U, k0


def modal_damping(Lambda, K, damping_ratio):
    """D_x = 2 Q diag(xi sqrt(k0)) Q^T: every mode of (Lambda, K) gets damping ratio xi."""
    Q, k0 = double_diagonalization(Lambda, K)
    return 2.0 * Q @ np.diag(damping_ratio * np.sqrt(np.maximum(k0, 0.0))) @ Q.T


@register_jitable
def modal_damping_from_inverse(inner, stiffness, damping_ratio):
    """``modal_damping`` for a diagonal K, from J Mbar^-1 J^T = Lambda^-1 with one eigh.

    The modes of (Lambda, K) are those of S = K^1/2 Lambda^-1 K^1/2 = Z diag(w^2) Z^T,
    and then D_x = 2 xi K^1/2 Z diag(1/w) Z^T K^1/2, which equals 2 Q diag(xi sqrt(k0)) Q^T.
    The control loop uses it: it needs neither Lambda nor a Cholesky factor.

    Args:
        inner: Lambda^-1 (symmetric positive definite).
        stiffness: the diagonal of K (> 0).
    """
    root = np.sqrt(np.asarray(stiffness, dtype=np.float64))
    w2, Z = np.linalg.eigh(root[:, None] * inner * root[None, :])
    modes = Z / np.sqrt(w2)
    return 2.0 * damping_ratio * (root[:, None] * (modes @ Z.T) * root[None, :])


def double_diagonalization_damping(J, Mbar, K, damping_ratio, regularization=0.0):
    """D_x of ``modal_damping`` for the task inertia of J and Mbar."""
    return modal_damping(task_inertia(J, Mbar, regularization), K, damping_ratio)
