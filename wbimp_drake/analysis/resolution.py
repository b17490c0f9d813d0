"""Whether double precision resolves a verdict: the numerical validity guard of every map.

A state matrix is known only to about its own rounding: Linearize and the fast
path's affine models both give A to a relative accuracy near 1e-15, and the
eigenvalues of a badly scaled loop (an admittance far faster than the plant, a
stiffness far above the rest) move by orders more than that under such an error.
The guard measures it: each matrix is perturbed by PERTURBATION of its own norm
along a few fixed directions, and SAFETY times the largest shift of the deciding eigenvalue
is the point's uncertainty, and never less than the eigensolver's backward error
(size x roundoff x |A|). A verdict stands where the value clears the marginal band
by more than its uncertainty; elsewhere the point is unresolved and carries no
number (NaN, with a mask beside it). Non-finite matrices (1/m_adm overflowing)
are unresolved too. docs/architecture.md, section 4, states the rule.
"""

import numpy as np

# Relative size of the perturbation that stands for the matrix's own error: about
# 500 roundoffs, above what Linearize and the affine models were measured to give.
PERTURBATION = 1e-13
# The shift under a few perturbation directions estimates the worst one only to a
# factor (one direction was measured to fall short by 10 to 1000 times at
# m_adm = 1e-12, and with a factor of 10 points at K = 1e12 passed whose fast and
# exact values differ in sign): the uncertainty is SAFETY times the largest of
# DIRECTIONS shifts.
DIRECTIONS = 3
SAFETY = 100.0
# polemap.marginal_tolerance above this (1/s, a time constant of 1000 s) would call
# plainly unstable loops marginal or stable.
MAX_MARGINAL_TOLERANCE = 1e-3


def _directions(size):
    """DIRECTIONS fixed perturbation directions of unit Frobenius norm, the same on every run."""
    directions = np.random.default_rng(size).standard_normal((DIRECTIONS, size, size))
    return directions / np.linalg.norm(directions, axis=(-2, -1), keepdims=True)


def _largest_shift(M, norms, measure):
    """The largest change of ``measure`` (of a stack's eigenvalues) under the perturbations."""
    reference = measure(np.linalg.eigvals(M))
    shift = np.zeros(M.shape[:-2])
    for direction in _directions(M.shape[-1]):
        perturbed = M + (PERTURBATION * norms)[..., None, None] * direction
        shift = np.maximum(shift, np.abs(measure(np.linalg.eigvals(perturbed)) - reference))
    return reference, shift


def _backward_error(size, norms):
    """The eigensolver's own error bound for a normal matrix: size x roundoff x |A|."""
    return size * np.finfo(float).eps * norms


def finite_matrices(M):
    """(M with its non-finite matrices zeroed, which of the stack were finite, their norms)."""
    with np.errstate(over="ignore", invalid="ignore"):
        scale = np.abs(M).max(axis=(-2, -1))
        ratio = M / np.where(scale > 0, scale, 1.0)[..., None, None]
        norms = scale * np.sqrt((ratio * ratio).sum(axis=(-2, -1)))
    finite = np.isfinite(M).all(axis=(-2, -1)) & np.isfinite(norms)
    if finite.all():  # the stack itself: eigvals' results depend on its memory layout
        return M, finite, norms
    return np.where(finite[..., None, None], M, 0.0), finite, np.where(finite, norms, 0.0)


def max_real_and_uncertainty(R):
    """Per matrix of the stack R: (largest real part of its eigenvalues, its uncertainty).

    Both are NaN for a non-finite matrix; an empty matrix has max_real -inf.
    """
    if R.shape[-1] == 0:
        shape = R.shape[:-2]
        return np.full(shape, -np.inf), np.zeros(shape)
    R, finite, norms = finite_matrices(R)
    max_real, shift = _largest_shift(R, norms, lambda poles: poles.real.max(axis=-1))
    uncertainty = np.maximum(SAFETY * shift, _backward_error(R.shape[-1], norms))
    return np.where(finite, max_real, np.nan), np.where(finite, uncertainty, np.nan)


def max_modulus_and_uncertainty(F):
    """Per one-period map of the stack F: (largest |z|, its uncertainty); NaN where not finite."""
    F, finite, norms = finite_matrices(F)
    modulus, shift = _largest_shift(F, norms, lambda poles: np.abs(poles).max(axis=-1))
    uncertainty = np.maximum(SAFETY * shift, _backward_error(F.shape[-1], norms))
    return np.where(finite, modulus, np.nan), np.where(finite, uncertainty, np.nan)


def unresolved(value, uncertainty, tolerance):
    """Where neither stable (< -tol), unstable (> tol) nor marginal holds beyond the uncertainty.

    A point is marginal only where its whole uncertainty interval lies in the band.
    """
    with np.errstate(invalid="ignore"):
        decided = (np.abs(value) > tolerance + uncertainty) | (
            np.abs(value) + uncertainty <= tolerance)
    return ~decided | ~np.isfinite(uncertainty)


def guarded(value, uncertainty, tolerance):
    """(value with NaN at the unresolved points, the unresolved mask)."""
    mask = unresolved(value, uncertainty, tolerance)
    return np.where(mask, np.nan, value), mask
