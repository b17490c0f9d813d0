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

The perturbations cost three more eigenvalue problems per point. Given the verdict
rule (``decides``), a point is first tried with a bound of every direction's shift:
an eigenvalue moves by at most kappa e to first order under a perturbation of norm
e, kappa = |x| |y| / |y^H x| its condition number from one ``eig`` (left vectors y
the rows of V^-1). Where SAFETY times twice that bound decides the verdict, so do
the perturbations (each of their shifts is below it); the others are perturbed.
"""

from collections.abc import Callable

import numpy as np

# A verdict rule: which points a (value, uncertainty) pair decides (``deciding``).
Decides = Callable[[np.ndarray, np.ndarray], np.ndarray]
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


def _directions(size):
    """DIRECTIONS fixed perturbation directions of unit Frobenius norm, the same on every run."""
    directions = np.random.default_rng(size).standard_normal((DIRECTIONS, size, size))
    return directions / np.linalg.norm(directions, axis=(-2, -1), keepdims=True)


def _largest_shift(M, norms, measure, reference):
    """The largest change of ``measure`` (of a stack's eigenvalues) under the perturbations."""
    shift = np.zeros(M.shape[:-2])
    for direction in _directions(M.shape[-1]):
        perturbed = M + (PERTURBATION * norms)[..., None, None] * direction
        shift = np.maximum(shift, np.abs(measure(np.linalg.eigvals(perturbed)) - reference))
    return shift


def _shift_bound(M, norms, each):
    """(eigenvalues, a first-order bound of the shift of max(each(eigenvalues)) under any
    perturbation of norm PERTURBATION |M|); the bound is inf where V is singular."""
    poles, vectors = np.linalg.eig(M)
    try:
        left = np.linalg.inv(vectors)
    except np.linalg.LinAlgError:
        return poles, np.full(M.shape[:-2], np.inf)
    with np.errstate(over="ignore", invalid="ignore"):
        kappa = np.linalg.norm(vectors, axis=-2) * np.linalg.norm(left, axis=-1)
        moves = np.where(np.isfinite(kappa), kappa, np.inf) * (PERTURBATION * norms)[..., None]
    values = each(poles)
    top = values.argmax(axis=-1)[..., None]
    # each eigenvalue's measure stays within its move: the maximum moves down by at
    # most the top one's move and up to the highest reach of any
    down = np.take_along_axis(moves, top, axis=-1)[..., 0]
    up = (values + moves).max(axis=-1) - np.take_along_axis(values, top, axis=-1)[..., 0]
    return poles, np.maximum(down, up)


def _backward_error(size, norms):
    """The eigensolver's own error bound for a normal matrix: size x roundoff x |A|."""
    return size * np.finfo(float).eps * norms


def finite_matrices(M: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(M with its non-finite matrices zeroed, which of the stack were finite, their norms)."""
    with np.errstate(over="ignore", invalid="ignore"):
        scale = np.abs(M).max(axis=(-2, -1))
        ratio = M / np.where(scale > 0, scale, 1.0)[..., None, None]
        norms = scale * np.sqrt((ratio * ratio).sum(axis=(-2, -1)))
    finite = np.isfinite(M).all(axis=(-2, -1)) & np.isfinite(norms)
    if finite.all():  # the stack itself: eigvals' results depend on its memory layout
        return M, finite, norms
    return np.where(finite[..., None, None], M, 0.0), finite, np.where(finite, norms, 0.0)


def _value_and_uncertainty(M, each, decides):
    """Per matrix: (max of ``each`` over its eigenvalues, the value's uncertainty).

    ``decides(value, uncertainty)``: where that pair gives a verdict; the points it
    decides with the first-order bound skip the perturbations. None perturbs all.
    """
    M, finite, norms = finite_matrices(M)
    backward = _backward_error(M.shape[-1], norms)
    if decides is None:
        value = each(np.linalg.eigvals(M)).max(axis=-1)
        pending = np.ones(value.shape, dtype=bool)
        uncertainty = np.empty(value.shape)
    else:
        poles, bound = _shift_bound(M, norms, each)
        value = each(poles).max(axis=-1)
        uncertainty = np.maximum(SAFETY * 2.0 * bound, backward)
        with np.errstate(invalid="ignore"):
            pending = ~np.asarray(decides(value, uncertainty), dtype=bool) & finite
    if pending.any():
        shift = _largest_shift(M[pending], norms[pending], lambda poles: each(poles).max(axis=-1),
                               value[pending])
        uncertainty[pending] = np.maximum(SAFETY * shift, backward[pending])
    return np.where(finite, value, np.nan), np.where(finite, uncertainty, np.nan)


def max_real_and_uncertainty(R: np.ndarray,
                             decides: Decides | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Per matrix of the stack R: (largest real part of its eigenvalues, its uncertainty).

    Both are NaN for a non-finite matrix; an empty matrix has max_real -inf.
    ``decides``: see _value_and_uncertainty (``deciding(tolerance)`` for a map's rule).
    """
    if R.shape[-1] == 0:
        shape = R.shape[:-2]
        return np.full(shape, -np.inf), np.zeros(shape)
    return _value_and_uncertainty(R, lambda poles: poles.real, decides)


def max_modulus_and_uncertainty(F: np.ndarray,
                                decides: Decides | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Per one-period map of the stack F: (largest |z|, its uncertainty); NaN where not finite."""
    return _value_and_uncertainty(F, np.abs, decides)


def deciding(tolerance: float) -> Decides:
    """The verdict rule of ``unresolved`` as a ``decides`` argument."""
    return lambda value, uncertainty: ~unresolved(value, uncertainty, tolerance)


def unresolved(value: np.ndarray | float, uncertainty: np.ndarray | float,
               tolerance: float) -> np.ndarray:
    """Where neither stable (< -tol), unstable (> tol) nor marginal holds beyond the uncertainty.

    A point is marginal only where its whole uncertainty interval lies in the band.
    """
    with np.errstate(invalid="ignore"):
        decided = (np.abs(value) > tolerance + uncertainty) | (
            np.abs(value) + uncertainty <= tolerance)
    return ~decided | ~np.isfinite(uncertainty)


def guarded(value: np.ndarray, uncertainty: np.ndarray,
            tolerance: float) -> tuple[np.ndarray, np.ndarray]:
    """(value with NaN at the unresolved points, the unresolved mask)."""
    mask = unresolved(value, uncertainty, tolerance)
    return np.where(mask, np.nan, value), mask
