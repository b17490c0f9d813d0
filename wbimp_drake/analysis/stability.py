"""The LinearizeSystem step: closed-loop A at the equilibrium, and what its poles mean (docs/architecture.md, section 4).

The poles of A split exactly, without matching eigenvalues, into

- the platform tracking-error poles: with the ideal platform the error
  e = (r - r_des, rd - rd_des) obeys its own linear ODE e' = A_ee e, so the
  subspace e = 0 is invariant under A and eig(A) = eig(A_ee) + eig(A on e = 0);
- the structural null-space zero modes: position displacements along the null
  space of the task with zero velocity that A maps to zero (Sect. 4.2.2, case
  (ii)), and with the lag platform r_des, which nothing reads; an orthonormal
  basis N of them deflates A to U^T A U on the complement;
- the remaining poles, which decide stability: ``max_real`` is their largest real
  part and the verdict is stable (< -tol), unstable (> tol) or marginal; or
  unresolved, with max_real NaN and a reason, where double precision cannot decide
  it (the validity guard of analysis/resolution.py, the same as the maps').
"""

from __future__ import annotations

import dataclasses

import numpy as np
import scipy.linalg

from pydrake.systems.framework import Context, InputPortSelection, OutputPortSelection
from pydrake.systems.primitives import Linearize

from wbimp_drake.analysis.resolution import deciding, max_real_and_uncertainty, unresolved
from wbimp_drake.common.errors import ConfigError
from wbimp_drake.loop.closed_loop import ClosedLoop

STABLE, UNSTABLE, MARGINAL, UNRESOLVED = "stable", "unstable", "marginal", "unresolved"


@dataclasses.dataclass
class PoleReport:
    """The poles of one closed-loop linearization, sorted into their meaning."""

    A: np.ndarray
    poles: np.ndarray  # all eigenvalues of A
    tracking: np.ndarray  # platform tracking-error poles
    structural: np.ndarray  # structural null-space zero modes (zeros)
    remaining: np.ndarray  # the poles that decide stability
    max_real: float  # NaN where the verdict is unresolved
    verdict: str
    uncertainty: float = 0.0  # of max_real (analysis/resolution.py)
    unresolved_because: str | None = None  # one line, where the verdict is unresolved


@dataclasses.dataclass(frozen=True)
class PoleFilter:
    """The fixed coordinate changes that split A at one configuration.

    ``reduce(A)`` maps any A of the same loop (any admittance parameters) to the
    block whose eigenvalues are the remaining poles, and ``tracking_block(A)`` to
    A_ee. Both are linear in A, which the fast pole maps rely on.
    """

    tracking_rows: np.ndarray  # E: e = E z
    keep: np.ndarray  # V U: orthonormal basis of {e = 0} minus the null-space modes
    structural_basis: np.ndarray  # N

    def reduce(self, A: np.ndarray) -> np.ndarray:
        """The block of A whose eigenvalues are the remaining poles."""
        return self.keep.T @ A @ self.keep

    def tracking_block(self, A: np.ndarray) -> np.ndarray:
        """A_ee, the block of A on the platform's tracking error (empty without one)."""
        if self.tracking_rows.shape[0] == 0:
            return np.zeros((0, 0))
        return self.tracking_rows @ A @ np.linalg.pinv(self.tracking_rows)


def linearize(loop: ClosedLoop, context: Context, tolerance: float = 1e-6) -> np.ndarray:
    """Drake's Linearize of the whole closed loop at ``context``; returns A."""
    try:
        linear = Linearize(
            loop.diagram,
            context,
            input_port_index=InputPortSelection.kNoInput,
            output_port_index=OutputPortSelection.kNoOutput,
            equilibrium_check_tolerance=tolerance,
        )
    except RuntimeError as error:
        if "equilibrium" in str(error):
            raise ConfigError(
                "the closed loop is not at an equilibrium at robot.posture "
                "(is the TCP target reachable and gravity compensated?)"
            ) from None
        raise
    return linear.A()


def _orthonormal_null_space(matrix, rtol=1e-9):
    """Orthonormal basis of the null space, relative to the largest singular value."""
    if matrix.shape[0] == 0:
        return np.eye(matrix.shape[1])
    return scipy.linalg.null_space(matrix, rcond=rtol)


def _kernel(matrix, atol):
    """Orthonormal basis of the vectors that ``matrix`` maps below ``atol`` (absolute)."""
    _, singular_values, vh = np.linalg.svd(matrix)
    rank = int(np.sum(singular_values > atol))
    return vh[rank:].conj().T


def make_pole_filter(loop: ClosedLoop, context: Context, A: np.ndarray, *,
                     rtol: float = 1e-9) -> PoleFilter:
    """Builds the PoleFilter of ``loop`` at ``context`` from one linearization A.

    The platform's declared traits decide the split: one that feeds r_des back
    (the ideal one) has a tracking error that splits off (checked). Where the
    platform does not read r_des (the lag platform), its displacements are
    structural zero modes instead.
    """
    layout = loop.state_layout(context)
    n = layout.size
    nr = layout.num_base
    platform = loop.systems.platform
    with_tracking = platform.traits.feeds_back_r_des
    r_des_unread = not platform.reads("r_des")
    E = np.zeros((2 * nr if with_tracking else 0, n))
    if with_tracking:
        for i in range(nr):
            E[i, layout.q[i]], E[i, layout.r_des[i]] = 1.0, -1.0
            E[nr + i, layout.v[i]], E[nr + i, layout.rd_des[i]] = 1.0, -1.0
        A_ee = E @ A @ np.linalg.pinv(E)
        residual = np.abs(E @ A - A_ee @ E).max()
        if residual > 1e-8 * max(1.0, np.abs(A).max()):
            raise ValueError(
                f"the platform tracking error does not split off (residual {residual:g})"
            )
    V = _orthonormal_null_space(E)

    # Candidates: a displacement of the plant's positions that leaves the task
    # unchanged, with r_des moved along, at rest. Coupled passive joints are free
    # here: A's kernel picks how their mechanism settles.
    J = loop.controller.plant_task_jacobian(loop.controller.GetMyContextFromRoot(context))
    null_q = _orthonormal_null_space(J, rtol)
    S = np.zeros((n, null_q.shape[1]))
    S[layout.q] = null_q
    S[layout.r_des] = null_q[:nr]
    if r_des_unread:
        r_des_alone = np.zeros((n, nr))
        r_des_alone[layout.r_des, np.arange(nr)] = 1.0
        S = np.hstack([S, r_des_alone])
    scale = max(1.0, np.abs(A).max())
    N = S @ _kernel(A @ S / scale, 1e3 * rtol) if S.size else S
    N = scipy.linalg.orth(N) if N.size else N

    N_reduced = V.T @ N
    U = _orthonormal_null_space(N_reduced.T) if N_reduced.size else np.eye(V.shape[1])
    return PoleFilter(tracking_rows=E, keep=V @ U, structural_basis=N)


def classify(max_real: float, tolerance: float) -> str:
    """STABLE below -tolerance, UNSTABLE above tolerance, else MARGINAL."""
    if max_real < -tolerance:
        return STABLE
    if max_real > tolerance:
        return UNSTABLE
    return MARGINAL


def analyze(A: np.ndarray, pole_filter: PoleFilter, tolerance: float = 1e-8) -> PoleReport:
    """Splits the poles of A with ``pole_filter`` and gives the verdict, unresolved
    where double precision cannot decide it."""
    if not np.isfinite(A).all():
        nan = np.full(A.shape[0], np.nan, dtype=complex)
        return PoleReport(A=A, poles=nan, tracking=nan[:0], structural=nan[:0].real,
                          remaining=nan[: pole_filter.keep.shape[1]], max_real=np.nan,
                          verdict=UNRESOLVED, uncertainty=np.nan,
                          unresolved_because="the closed loop's state matrix is not finite")
    reduced = pole_filter.reduce(A)
    value, uncertainty = (float(x[0]) for x in max_real_and_uncertainty(
        reduced[None], deciding(tolerance)))
    because = None
    if unresolved(value, uncertainty, tolerance):
        because = (f"max real part {value:.3g} +/- {uncertainty:.2g} 1/s against the marginal "
                   f"band +/- {tolerance:g}: beyond what double precision resolves")
    return PoleReport(
        A=A,
        poles=np.linalg.eigvals(A),
        tracking=np.linalg.eigvals(pole_filter.tracking_block(A)),
        structural=np.zeros(pole_filter.structural_basis.shape[1]),
        remaining=np.linalg.eigvals(reduced),
        max_real=value if because is None else np.nan,
        verdict=classify(value, tolerance) if because is None else UNRESOLVED,
        uncertainty=uncertainty,
        unresolved_because=because,
    )


def closed_loop_poles(loop: ClosedLoop, context: Context, tolerance: float = 1e-8) -> PoleReport:
    """Linearizes ``loop`` at ``context`` and returns its PoleReport.

    Parameters
    ----------
    loop : ClosedLoop
        A continuous closed loop (``build_closed_loop``).
    context : Context
        Its context at a rest state (``loop.create_context()``).
    tolerance : float
        |max_real| below it is marginal (1/s).

    Returns
    -------
    PoleReport
        The poles, split into the platform's tracking error, the structural zero
        modes and the remaining ones that decide (``max_real``, ``verdict``).

    Examples
    --------
    >>> from wbimp_drake import build_closed_loop, closed_loop_poles, preset
    >>> scenario = preset("linear3dof")
    >>> scenario.admittance.mass, scenario.admittance.damping = [0.1], [0.1]
    >>> scenario.impedance.compensation = False
    >>> loop = build_closed_loop(scenario)
    >>> report = closed_loop_poles(loop, loop.create_context())
    >>> report.verdict, round(report.max_real, 3)  # Sect. 3.5: 0.357 +/- 1.308j
    ('unstable', 0.357)
    """
    A = linearize(loop, context)
    return analyze(A, make_pole_filter(loop, context, A), tolerance)
