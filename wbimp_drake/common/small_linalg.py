"""Linear algebra on small float matrices as scalar loops, for the compiled float path.

numba compiles ``np.linalg`` (inv, eigh, cholesky, det) into large LAPACK wrappers,
once per array layout: with an empty cache they cost most of a fresh process's start.
These loops compile in a fraction of that time and, for the 3-13 rows of the control
law, run at least as fast. They are ``jitable`` (plain Python when called from
Python) and serve the compiled path only; the AutoDiffXd path keeps numpy's functions.
The factorizations take complex128 matrices too (the complex-step derivatives of
common/complex_step.py): their tests read real parts, and nothing is conjugated.
"""

import numpy as np
from numba.extending import register_jitable

# Sweeps of the cyclic Jacobi method; a symmetric 6x6 matrix converges in 5-8.
JACOBI_SWEEPS = 50


@register_jitable
def cholesky_factor(A: np.ndarray) -> tuple[np.ndarray, bool]:
    """(L, ok): lower triangular L with L L^T = A, ok False if a pivot is not positive."""
    n = A.shape[0]
    L = np.zeros((n, n), A.dtype)
    for j in range(n):
        total = A[j, j]
        for k in range(j):
            total -= L[j, k] * L[j, k]
        if not total.real > 0.0:
            return L, False
        L[j, j] = np.sqrt(total)
        for i in range(j + 1, n):
            total = A[i, j]
            for k in range(j):
                total -= L[i, k] * L[j, k]
            L[i, j] = total / L[j, j]
    return L, True


@register_jitable
def cholesky_solve_factor(L: np.ndarray, b: np.ndarray) -> np.ndarray:
    """x with L L^T x = b (b a vector)."""
    n = b.size
    y = np.empty(n)
    for i in range(n):
        total = b[i]
        for k in range(i):
            total -= L[i, k] * y[k]
        y[i] = total / L[i, i]
    x = np.empty(n)
    for i in range(n - 1, -1, -1):
        total = y[i]
        for k in range(i + 1, n):
            total -= L[k, i] * x[k]
        x[i] = total / L[i, i]
    return x


@register_jitable
def spd_inverse(A: np.ndarray) -> np.ndarray:
    """A^-1 of a symmetric positive definite A, from its Cholesky factor (symmetric)."""
    n = A.shape[0]
    L, ok = cholesky_factor(A)
    if not ok:
        raise ValueError("spd_inverse: the matrix is not positive definite")
    # L^-1 by forward substitution, then A^-1 = L^-T L^-1.
    L_inv = np.zeros((n, n), A.dtype)
    for j in range(n):
        L_inv[j, j] = 1.0 / L[j, j]
        for i in range(j + 1, n):
            total = 0.0
            for k in range(j, i):
                total -= L[i, k] * L_inv[k, j]
            L_inv[i, j] = total / L[i, i]
    result = np.empty((n, n), A.dtype)
    for i in range(n):
        for j in range(i + 1):
            total = 0.0
            for k in range(i, n):
                total += L_inv[k, i] * L_inv[k, j]
            result[i, j] = total
            result[j, i] = total
    return result


@register_jitable
def determinant_lu(A: np.ndarray) -> float:
    """det A by Gaussian elimination with partial pivoting (LAPACK's getrf, as np.linalg.det)."""
    n = A.shape[0]
    a = A.copy()
    result = 1.0
    for k in range(n):
        pivot = k
        for i in range(k + 1, n):
            if abs(a[i, k].real) > abs(a[pivot, k].real):
                pivot = i
        if a[pivot, k] == 0.0:
            return 0.0
        if pivot != k:
            for j in range(n):
                a[k, j], a[pivot, j] = a[pivot, j], a[k, j]
            result = -result
        result *= a[k, k]
        for i in range(k + 1, n):
            factor = a[i, k] / a[k, k]
            for j in range(k + 1, n):
                a[i, j] -= factor * a[k, j]
    return result


@register_jitable
def saturate_real_part(value: np.ndarray, limit: np.ndarray) -> np.ndarray:
    """Each entry of value clipped to [-limit, limit] by its real part: a clipped entry
    is the bound (no derivative), the others keep theirs (complex ``value``)."""
    bound = np.ones(value.size) * limit
    result = value.copy()
    for i in range(value.size):
        if value[i].real > bound[i]:
            result[i] = bound[i]
        elif value[i].real < -bound[i]:
            result[i] = -bound[i]
    return result


@register_jitable
def _rotate(a, V, p, q):
    """One Jacobi rotation zeroing a[p, q] of the symmetric a; V collects the rotations."""
    n = a.shape[0]
    theta = (a[q, q] - a[p, p]) / (2.0 * a[p, q])
    t = 1.0 / (abs(theta) + np.sqrt(theta * theta + 1.0))
    if theta < 0.0:
        t = -t
    c = 1.0 / np.sqrt(t * t + 1.0)
    s = t * c
    for k in range(n):
        a_kp, a_kq = a[k, p], a[k, q]
        a[k, p] = c * a_kp - s * a_kq
        a[k, q] = s * a_kp + c * a_kq
    for k in range(n):
        a_pk, a_qk = a[p, k], a[q, k]
        a[p, k] = c * a_pk - s * a_qk
        a[q, k] = s * a_pk + c * a_qk
    for k in range(n):
        v_kp, v_kq = V[k, p], V[k, q]
        V[k, p] = c * v_kp - s * v_kq
        V[k, q] = s * v_kp + c * v_kq


@register_jitable
def jacobi_eigh(S: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(w, V) with S = V diag(w) V^T for a symmetric S, by cyclic Jacobi rotations.

    Sweeps until every off-diagonal entry is below the rounding of its diagonal
    entries (the eigenvalues then hold to a few ulps relative to |S|). Unsorted.
    """
    n = S.shape[0]
    a = 0.5 * (S + S.T)
    V = np.eye(n)
    for _ in range(JACOBI_SWEEPS):
        rotated = False
        for p in range(n - 1):
            for q in range(p + 1, n):
                small = 1e-18 * (abs(a[p, p]) + abs(a[q, q]))
                if abs(a[p, q]) > small and a[p, q] != 0.0:
                    _rotate(a, V, p, q)
                    rotated = True
                a[p, q] = a[q, p] = 0.0  # what the rotation leaves there, up to rounding
        if not rotated:
            break
    w = np.empty(n)
    for i in range(n):
        w[i] = a[i, i]
    return w, V
