"""Double diagonalization the textbook way (Albu-Schaeffer et al. 2003), for the tests:
an independent computation of control/damping.py's D_x, through Lambda and its
Cholesky factor."""

import numpy as np


def double_diagonalization(Lambda, K):
    """Q and k0 with Lambda = Q Q^T and K = Q diag(k0) Q^T.

    With Lambda = L L^T (Cholesky), L^-1 K L^-T = U diag(k0) U^T, and Q = L U.
    """
    L = np.linalg.cholesky(Lambda)
    L_inv = np.linalg.inv(L)
    k0, U = np.linalg.eigh(L_inv @ K @ L_inv.T)
    return L @ U, k0


def cholesky_route_damping(Lambda, K, damping_ratio):
    """D_x = 2 Q diag(xi sqrt(k0)) Q^T: every mode of (Lambda, K) gets damping ratio xi."""
    Q, k0 = double_diagonalization(Lambda, K)
    return 2.0 * Q @ np.diag(damping_ratio * np.sqrt(np.maximum(k0, 0.0))) @ Q.T
