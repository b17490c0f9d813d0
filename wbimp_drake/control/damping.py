"""Damping design by double diagonalization (Albu-Schaeffer et al. 2003), and the
regularization of the task inertia near singular configurations.

Both are ``jitable`` (common/jit.py): one source for the numpy path and numba's
float path, whose eigen-decomposition and Cholesky test are common/jit.py's. They
read float values only: the derivatives of D_x multiply qd, zero at rest, and the
regularization is zero away from singularities. The math: docs/architecture.md,
section 7.
"""

import numpy as np

from wbimp_drake.common.jit import jitable
from wbimp_drake.common.scalars import cast_like, is_positive_definite, symmetric_eigen

from wbimp_drake.common.jit_cache import compiled_from

compiled_from(__file__)


@jitable
def singularity_damping(inner_values: np.ndarray, regularization: float) -> float:
    """What to add to the diagonal of J Mbar^-1 J^T before inverting it.

    Zero away from singularities, so Lambda and the null-space projector are exact
    there; near one (smallest eigenvalue below ``regularization``) the difference, so
    the inverse stays bounded.
    """
    n = inner_values.shape[0]
    # The common case, cheaply: a Cholesky factor exists iff all eigenvalues > regularization.
    if is_positive_definite(inner_values - regularization * np.eye(n)):
        return 0.0
    smallest = symmetric_eigen(0.5 * (inner_values + inner_values.T))[0].min()
    return max(0.0, regularization - smallest)


@jitable
def modal_damping(inner: np.ndarray, stiffness: np.ndarray, damping_ratio: float) -> np.ndarray:
    """D_x = 2 Q diag(xi sqrt(k0)) Q^T of the double diagonalization Lambda = Q Q^T,
    K = Q diag(k0) Q^T, for a diagonal K, from J Mbar^-1 J^T = Lambda^-1 with one
    eigen-decomposition: every mode of (Lambda, K) gets the damping ratio xi.

    The modes of (Lambda, K) are those of S = K^1/2 Lambda^-1 K^1/2 = Z diag(w^2) Z^T,
    and D_x = 2 xi K^1/2 Z diag(1/w) Z^T K^1/2 = 2 xi K^1/2 S^-1/2 K^1/2; it needs
    neither Lambda nor a Cholesky factor.

    Args:
        inner: Lambda^-1 (symmetric positive definite, floats).
        stiffness: the diagonal of K (> 0, floats).
        damping_ratio: xi.
    """
    root = np.sqrt(stiffness)
    w2, Z = symmetric_eigen(root.reshape((-1, 1)) * inner * root.reshape((1, -1)))
    modes = Z / np.sqrt(w2)
    return 2.0 * damping_ratio * (root.reshape((-1, 1)) * (modes @ Z.T) * root.reshape((1, -1)))


# ImpedanceConfig.damping_design's values; ImpedanceLawSetup.damping_design is the index.
# "paper": D_x through the upper body's joints only, the base damped by D_adm alone.
# "whole_body": J^T D_x J over y = (r, q), its base rows added to tau_virt.
# "block": its diagonal blocks J_r^T D_x J_r and J_q^T D_x J_q, without the coupling.
DAMPING_DESIGNS = ("paper", "whole_body", "block")
PAPER, WHOLE_BODY, BLOCK = 0, 1, 2


@jitable
def design_mask(n: int, nr: int, design: int) -> np.ndarray:
    """Which entries of J^T D_x J (n x n over y) the damping design applies: the
    upper-body block ("paper"), everything ("whole_body") or both diagonal blocks
    ("block"), as ones and zeros."""
    mask = np.zeros((n, n))
    mask[nr:, nr:] = 1.0
    if design == WHOLE_BODY:
        mask[:nr, :] = 1.0
        mask[:, :nr] = 1.0
    elif design == BLOCK:
        mask[:nr, :nr] = 1.0
    return mask


@jitable
def damping_over_y(D_x: np.ndarray, J_task: np.ndarray, joint_damping: np.ndarray, nr: int,
                   design: int) -> np.ndarray:
    """The damping matrix over y = (r, q) of a damping design (DAMPING_DESIGNS' index):
    the design's entries of J^T D_x J, plus diag(joint_damping) on q.

    tau_damp = -D yd; its base rows go to the admittance's tau_virt, which adds its own
    -D_adm rd_des. ``D_x`` holds floats (its derivatives multiply yd, zero at rest);
    ``J_task`` and ``joint_damping`` may be AutoDiffXd.
    """
    n = J_task.shape[1]
    full = np.ascontiguousarray(J_task.T) @ cast_like(D_x, J_task) @ J_task
    diagonal = np.concatenate((cast_like(np.zeros(nr), joint_damping), joint_damping))
    return full * design_mask(n, nr, design) + np.diag(diagonal)
