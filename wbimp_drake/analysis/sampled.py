"""Sampled-data verdicts: the closed loop as the robot runs it (docs/architecture.md, section 9).

The robot evaluates the controller every T seconds (1 kHz) and holds its outputs
(tau_virt, tau_q) in between. Around the rest state the controller is memoryless,
so the loop splits into

- the continuous part (plant, platform, admittance) with the held outputs u as
  inputs: x' = A x + B u, and the controller's outputs y = C x + D u (D: the
  compensation reads rdd_des, which the admittance computes from the held
  tau_virt). Drake's ``Linearize`` gives all four on the loop broken at the
  controller's output ports (``BrokenLoop``);
- the exact zero-order hold of the continuous part over one period:
  expm([[A, B], [0, 0]] T) = [[Phi, Gamma], [0, I]];
- the controller's update at each sample, u_k = C x_k + D u_{k-1}, since at the
  sample the admittance still sees the previous held value.

The loop on z_k = (x_k, u_{k-1}) is then z_{k+1} = [[Phi + Gamma C, Gamma D], [C, D]] z_k;
with a computation delay of one period (the output computed at t_k is applied at
t_{k+1}, two holds in series) it is, on (x_k, u_{k-1}, u_{k-2}),
[[Phi, Gamma, 0], [C, 0, D], [0, I, 0]]. Stable when every |z| < 1; the rate
ln|z| / T is comparable with the continuous real parts. The structural null-space
modes map to z = 1 and the ideal platform's tracking poles p to exp(p T): both
split off as in ``analysis.stability``, through the same invariant subspaces.

pydrake's ``DiscreteTimeApproximation`` discretizes a whole linear system; the
held loop here needs the continuous part and the controller apart, so the ZOH is
scipy's ``expm`` on a batch of augmented matrices.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence

import numpy as np
import scipy.linalg
from tqdm import tqdm

from wbimp_drake.analysis.admittance_sweep import AdmittanceSweep
from wbimp_drake.analysis.broken_loop import BrokenLoop, affine_rows, stacked_over_d
from wbimp_drake.analysis.resolution import guarded, max_modulus_and_uncertainty, unresolved
from wbimp_drake.analysis.stability import PoleFilter, _orthonormal_null_space
from wbimp_drake.common.errors import ConfigError
from wbimp_drake.scenario.schema import Scenario

# Matrices per batched expm / eigenvalue call (memory stays at a few MB).
CHUNK = 1024
# A fixed subspace must stay invariant to this accuracy (relative) at every point.
INVARIANCE_TOLERANCE = 1e-7
# At most this many squarings in batched_expm: T |A| above 5.4 * 2^MAX_SQUARINGS is
# beyond double precision (the scaling 2^-s itself underflows near s = 1074).
MAX_SQUARINGS = 200


# Higham's (2005) Pade approximants of exp: degree -> (coefficients b_0..b_m, theta_m,
# the largest 1-norm at which degree m is accurate to unit roundoff).
_PADE = {
    3: ((120.0, 60.0, 12.0, 1.0), 1.495585217958292e-2),
    5: ((30240.0, 15120.0, 3360.0, 420.0, 30.0, 1.0), 2.539398330063230e-1),
    7: ((17297280.0, 8648640.0, 1995840.0, 277200.0, 25200.0, 1512.0, 56.0, 1.0),
        9.504178996162932e-1),
    9: ((17643225600.0, 8821612800.0, 2075673600.0, 302702400.0, 30270240.0, 2162160.0,
         110880.0, 3960.0, 90.0, 1.0), 2.097847961257068),
    13: ((64764752532480000.0, 32382376266240000.0, 7771770303897600.0,
          1187353796428800.0, 129060195264000.0, 10559470521600.0, 670442572800.0,
          33522128640.0, 1323241920.0, 40840800.0, 960960.0, 16380.0, 182.0, 1.0),
         5.371920351148152),
}


def batched_expm(M: np.ndarray) -> np.ndarray:
    """exp of each matrix of a stack: Higham's scaling and squaring, each matrix with
    its own Pade degree and scaling.

    scipy.linalg.expm accepts stacks but loops over them one matrix at a time in
    Python; this evaluates the batch in a few stacked products (checked against
    scipy.linalg.expm in tests/test_sampled.py).

    Matrices that are not finite, or too large to scale (MAX_SQUARINGS), and those
    whose powers overflow come out as NaN.
    """
    with np.errstate(over="ignore", invalid="ignore"):
        norms = np.abs(M).sum(axis=-2).max(axis=-1)  # 1-norms
    too_large = ~(norms <= _PADE[13][1] * 2.0 ** MAX_SQUARINGS)
    M = np.where(too_large[..., None, None], 0.0, M)
    norms = np.where(too_large, 0.0, norms)
    degree = np.full(norms.shape, 13)
    for m in (9, 7, 5, 3):
        degree[norms <= _PADE[m][1]] = m
    with np.errstate(divide="ignore"):
        squarings = np.maximum(0, np.ceil(np.log2(norms / _PADE[13][1]))).astype(int)
    E = np.empty_like(M)
    for m in np.unique(degree):
        group = degree == m
        E[group] = _pade(M[group] / (2.0 ** squarings[group])[:, None, None], m)
    with np.errstate(over="ignore", invalid="ignore"):
        for k in range(int(squarings.max(initial=0))):
            more = squarings > k
            E[more] = E[more] @ E[more]
    E[too_large | ~np.isfinite(E).all(axis=(-2, -1))] = np.nan
    return E


def _pade(A, m):
    """The degree-m Pade approximant (V - U)^-1 (V + U) of exp, for a stack A."""
    b = _PADE[m][0]
    eye = np.eye(A.shape[-1])
    A2 = A @ A
    if m == 13:
        A4 = A2 @ A2
        A6 = A4 @ A2
        U = A @ (A6 @ (b[13] * A6 + b[11] * A4 + b[9] * A2) + b[7] * A6 + b[5] * A4
                 + b[3] * A2 + b[1] * eye)
        V = (A6 @ (b[12] * A6 + b[10] * A4 + b[8] * A2) + b[6] * A6 + b[4] * A4 + b[2] * A2
             + b[0] * eye)
    else:
        powers = [eye, A2]
        for _ in range(2, m // 2 + 1):
            powers.append(powers[-1] @ A2)
        U = A @ sum(b[2 * k + 1] * P for k, P in enumerate(powers))
        V = sum(b[2 * k] * P for k, P in enumerate(powers))
    return np.linalg.solve(V - U, V + U)


def zero_order_hold(A: np.ndarray, B: np.ndarray, period: float) -> tuple[np.ndarray, np.ndarray]:
    """(Phi, Gamma) of x' = A x + B u held over ``period``, exactly (batched expm)."""
    n, m = A.shape[-1], B.shape[-1]
    M = np.zeros(A.shape[:-2] + (n + m, n + m))
    M[..., :n, :n] = A * period
    M[..., :n, n:] = B * period
    E = batched_expm(M)
    return E[..., :n, :n], E[..., :n, n:]


def sampled_matrix(Phi: np.ndarray, Gamma: np.ndarray, C: np.ndarray, D: np.ndarray,
                   delay: bool = False, held: np.ndarray | None = None) -> np.ndarray:
    """The held loop's one-period map (batched); see the module docstring.

    ``held``: the inputs that D reads (its nonzero columns; all by default). Only
    they need a state of their own, u_{k-1}[held] (and u_{k-2}[held] with a delay).
    """
    n, m = Phi.shape[-1], Gamma.shape[-1]
    held = np.arange(m) if held is None else np.asarray(held, dtype=int)
    h = held.size
    Dh = D[..., held]
    size = n + (m + h if delay else h)
    F = np.zeros(Phi.shape[:-2] + (size, size))
    if delay:  # z = (x_k, u_{k-1}, u_{k-2}[held])
        F[..., :n, :n], F[..., :n, n : n + m] = Phi, Gamma
        F[..., n : n + m, :n], F[..., n : n + m, n + m :] = C, Dh
        F[..., n + m + np.arange(h), n + held] = 1.0
    else:  # z = (x_k, u_{k-1}[held])
        F[..., :n, :n] = Phi + Gamma @ C
        F[..., :n, n:] = Gamma @ Dh
        F[..., n:, :n], F[..., n:, n:] = C[..., held, :], Dh[..., held, :]
    return F


@dataclasses.dataclass(frozen=True)
class SampledFilter:
    """The continuous pole filter carried to the held loop's augmented state.

    The tracking error e = E x obeys e_{k+1} = exp(A_ee T) e_k (the platform
    enforces it whatever u is held): {e = 0} is invariant under A and B lies in
    it, so the continuous part is restricted to it (x = V y) before the ZOH. A
    structural mode N at rest holds the controller's output W = (I - D)^-1 C N, so
    (N, W, W) has z = 1 and is deflated as in the continuous filter.
    """

    restrict: np.ndarray  # V: x = V y
    keep: np.ndarray  # orthonormal basis of the augmented (y, u) minus the structural modes
    structural: np.ndarray  # the structural modes in augmented (y, u) coordinates
    held: np.ndarray  # the inputs that D reads

    @staticmethod
    def of(pole_filter: PoleFilter, C: np.ndarray, D: np.ndarray,
           delay: bool = False) -> SampledFilter:
        """The filter of the loop broken at the controller, whose outputs are y = C x + D u."""
        E, N = pole_filter.tracking_rows, pole_filter.structural_basis
        V = _orthonormal_null_space(E)
        m = D.shape[0]
        held = np.flatnonzero(np.abs(D).max(axis=0) > 0)
        W = np.linalg.solve(np.eye(m) - D, C @ N)
        parts = [V.T @ N] + ([W, W[held]] if delay else [W[held]])
        N_aug = scipy.linalg.orth(np.vstack(parts)) if N.size else np.zeros((0, 0))
        size = V.shape[1] + (m + held.size if delay else held.size)
        keep = _orthonormal_null_space(N_aug.T) if N.size else np.eye(size)
        return SampledFilter(restrict=V, keep=keep, structural=N_aug, held=held)

    def loop_matrices(self, A: np.ndarray, B: np.ndarray, C: np.ndarray, D: np.ndarray,
                      period: float, delay: bool = False) -> np.ndarray:
        """The one-period maps of a batch of broken-loop (A, B, C, D)."""
        V = self.restrict
        others = np.setdiff1d(np.arange(D.shape[-1]), self.held)
        if others.size and np.abs(D[..., others]).max() > 0:
            raise RuntimeError("the controller reads more held inputs than at the reference point")
        Phi, Gamma = zero_order_hold(V.T @ A @ V, V.T @ B, period)
        return sampled_matrix(Phi, Gamma, C @ V, D, delay, self.held)

    def check(self, F: np.ndarray) -> None:
        """Raises unless the structural modes stay at z = 1 (where F is finite)."""
        N = self.structural
        finite = np.isfinite(F).all(axis=(-2, -1))
        if N.size and finite.any():
            F = F[finite]
            error = np.abs(F @ N - N).max()
            if error > INVARIANCE_TOLERANCE * max(1.0, float(np.abs(F).max())):
                raise RuntimeError(
                    f"the sampled loop's structural modes leave z = 1 (residual {error:.2e})"
                )

    def rates(self, F: np.ndarray, period: float,
              tolerance: float | None = None) -> tuple[np.ndarray, np.ndarray]:
        """(max ln|z| / T of the deciding poles of each one-period map in the batch F,
        its uncertainty); NaN where F is not finite. With the marginal ``tolerance``
        (1/s), the points whose verdict the first-order bound decides skip the
        perturbations (analysis/resolution.py)."""
        with np.errstate(invalid="ignore"):
            F_reduced = self.keep.T @ F @ self.keep

        def as_rate(moduli: np.ndarray, uncertainty: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
            with np.errstate(divide="ignore", invalid="ignore"):
                return np.log(moduli) / period, uncertainty / (moduli * period)

        decides = None if tolerance is None else (
            lambda moduli, uncertainty: ~unresolved(*as_rate(moduli, uncertainty), tolerance))
        return as_rate(*max_modulus_and_uncertainty(F_reduced, decides))


def sampled_rates(filt: SampledFilter, matrices: Sequence[np.ndarray], period: float,
                  delay: bool = False,
                  tolerance: float | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Batched: the held loop's (rate, its uncertainty) for each broken-loop (A, B, C, D)
    in ``matrices``."""
    F = filt.loop_matrices(*matrices, period, delay)
    filt.check(F)
    return filt.rates(F, period, tolerance)


class SampledSweep:
    """Sampled-data rates over the admittance grid, for one AdmittanceSweep.

    Args:
        sweep: the continuous AdmittanceSweep (equilibrium, pole filter).
        period: the control period T (s).
        delay: whether the output computed at a sample is applied one period later.
    """

    def __init__(self, sweep: AdmittanceSweep, period: float, delay: bool = False):
        self.sweep, self.period, self.delay = sweep, float(period), bool(delay)
        self.broken = BrokenLoop(sweep)
        admittance = sweep.scenario.admittance
        _, _, C, D = self.broken.linearize_at(
            float(admittance.mass[0]), float(admittance.damping[0]), True
        )
        self.filter = SampledFilter.of(sweep.pole_filter, C, D, self.delay)

    def rate_at(self, m_adm: float, d_adm: float, compensation: bool) -> float:
        """The rate (ln|z| / T) at one point, from a fresh Linearize (the reference for the grid);
        NaN where double precision does not resolve its verdict."""
        return float(self._guarded(*self._rate_and_uncertainty_at(m_adm, d_adm, compensation)))

    def _guarded(self, rates, uncertainty):
        return guarded(rates, uncertainty, self.sweep.scenario.polemap.marginal_tolerance)[0]

    def _rate_and_uncertainty_at(self, m_adm, d_adm, compensation):
        matrices = [x[None] for x in self.broken.linearize_at(m_adm, d_adm, compensation)]
        rate, uncertainty = sampled_rates(self.filter, matrices, self.period, self.delay,
                                          self.sweep.scenario.polemap.marginal_tolerance)
        return float(rate[0]), float(uncertainty[0])

    def rates_exact(self, m_values: Sequence[float], d_values: Sequence[float], compensation: bool,
                    progress: tqdm | None = None) -> np.ndarray:
        """The grid's rates from a fresh Linearize at every point; NaN where unresolved."""
        result = np.empty((2, len(m_values), len(d_values)))
        for i, m_adm in enumerate(m_values):
            for j, d_adm in enumerate(d_values):
                result[:, i, j] = self._rate_and_uncertainty_at(m_adm, d_adm, compensation)
            if progress is not None:
                progress.update(len(d_values))
        return self._guarded(result[0], result[1])

    def rates(self, m_values: Sequence[float], d_values: Sequence[float], compensation: bool,
              progress: tqdm | None = None) -> np.ndarray:
        """The grid's rates from the affine models and batched expm / eigenvalues; NaN
        where double precision does not resolve the verdict (as in rate_at)."""
        d_values = np.asarray(d_values, dtype=float)
        rows = affine_rows(
            lambda m, d: self.broken.linearize_at(m, d, compensation),
            m_values,
            (d_values.min(), d_values.max()),
            self.sweep.loop.controller.uses_admittance_inertia(),
        )
        result = np.empty((2, len(rows), d_values.size))
        per_chunk = max(1, CHUNK // d_values.size)
        for start in range(0, len(rows), per_chunk):
            chunk = rows[start : start + per_chunk]
            matrices = stacked_over_d(chunk, d_values)
            tolerance = self.sweep.scenario.polemap.marginal_tolerance
            for k, values in enumerate(sampled_rates(self.filter, matrices, self.period,
                                                     self.delay, tolerance)):
                result[k, start : start + len(chunk)] = values.reshape(len(chunk), d_values.size)
            if progress is not None:
                progress.update(len(chunk) * d_values.size)
        return self._guarded(result[0], result[1])


def sampled_maps(sweep: AdmittanceSweep, scenario: Scenario, m_values: np.ndarray,
                 d_values: np.ndarray, *,
                 exact: bool = False) -> tuple[dict[bool, np.ndarray], dict[bool, np.ndarray]]:
    """({compensation: rate map}, {compensation: unresolved mask}) of ``polemap.sampled``
    at simulation.control_period; NaN in a map where its point is unresolved.

    A period at which no point of the grid is resolved is refused.
    """
    period = scenario.simulation.control_period
    if not period > 0:
        raise ConfigError(f"polemap.sampled needs simulation.control_period > 0, got {period}")
    sampled = SampledSweep(sweep, period, delay=scenario.polemap.computation_delay)
    compute = sampled.rates_exact if exact else sampled.rates
    maps = {compensation: compute(m_values, d_values, compensation)
            for compensation in (False, True)}
    unresolved = {compensation: np.isnan(rates) for compensation, rates in maps.items()}
    if all(mask.all() for mask in unresolved.values()):
        raise ConfigError(
            f"simulation.control_period = {period:g} s: polemap.sampled resolves no point of "
            "the grid at this period (exp(A T) of the held loop is beyond double precision)")
    return maps, unresolved
