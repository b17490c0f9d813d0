"""How far a parameterization is from instability (docs/architecture.md, section 9).

The loop is broken at the platform's command: the admittance's outputs that the
platform reads (rd_des on the lag platform; r_des, rd_des, rdd_des on the ideal
one). With G the broken loop from the platform's command u to the admittance's
outputs y, the unbroken loop is u = y, and a delay tau in the platform makes it
u = e^(-s tau) y.

- **Delay margin, exact** (``crossing_delays``): with the delay-free loop stable, a
  root reaches the imaginary axis at s = j w only where an eigenvalue lambda of
  G(j w) has |lambda| = 1 and e^(-j w tau) lambda = 1, at tau = arg(lambda) / w
  (mod 2 pi / w); the margin is the smallest such tau. G(j w) comes from the modal
  form of A on a log grid of frequencies, the crossings of |lambda| = 1 are refined
  by bisection (all points at once).
- **Delay margin, Pade** (``pade_delay_margin``): the delay replaced by a Pade
  approximant of order N on every channel, the first unstable tau found by a
  scan and bisection on the eigenvalues; it converges to the exact margin as N
  rises (tests/test_margins.py shows the convergence).
- **Bandwidth margin** (``bandwidth_margins``): the lowest lag-platform bandwidth
  omega_v above which the loop stays stable; A is affine in omega_v.
- **Classic margins** at one point (``classic_margins``): python-control's gain
  and phase margins of L = -G for one channel (SISO); for several channels the
  eigenvalue (characteristic) loci of G(j w), which with the same delay on every
  channel give the exact delay margin above.
"""

import dataclasses

import numpy as np

from wbimp_drake.analysis.polemap import AdmittanceSweep
from wbimp_drake.analysis.broken_loop import BrokenLoop, affine_rows, close_loop, destinations
from wbimp_drake.analysis.resolution import max_real_and_uncertainty, unresolved
from wbimp_drake.common.errors import ConfigError

# Frequencies per decade of the crossing search, and bisection steps in log w.
PER_DECADE = 40
BISECTION_STEPS = 36
POINTS_PER_CHUNK = 64


def platform_cuts(builder, systems):
    """The admittance outputs the platform reads, cut at the platform only."""
    platform = systems.platform.system
    admittance = systems.admittance
    ports = (admittance.get_r_des_output_port(), admittance.get_rd_des_output_port(),
             admittance.get_rdd_des_output_port())
    cuts = [(port, destinations(builder, port, within=platform)) for port in ports]
    return [(port, found) for port, found in cuts if found]


def margin_scenario(scenario):
    """The scenario's loop without the lag platform's Pade delay: the margin is the delay."""
    if scenario.platform.kind not in ("ideal", "lag"):
        raise ConfigError(
            f"platform.kind {scenario.platform.kind!r}: margins need a linearizable "
            "platform (ideal or lag)"
        )
    if scenario.platform.observer.is_active():  # the cut would sit outside the observer's loop
        raise ConfigError(
            f"platform.observer.bandwidth is {scenario.platform.observer.bandwidth:g}: margins "
            "break the loop at the platform's command, inside the disturbance observer's loop "
            "(docs/observers.md gives its Pade-delay margins)"
        )
    scenario = dataclasses.replace(
        scenario, platform=dataclasses.replace(
            scenario.platform, lag=dataclasses.replace(scenario.platform.lag, delay=0.0)))
    return scenario


class MarginSweep:
    """The loop broken at the platform's command, over the admittance grid."""

    def __init__(self, scenario):
        self.scenario = margin_scenario(scenario)
        self.sweep = AdmittanceSweep(self.scenario)
        self.broken = BrokenLoop(self.sweep, platform_cuts)
        self.tolerance = scenario.polemap.marginal_tolerance

    def matrices(self, m_values, d_values, compensation):
        """(A, B, C, D) stacked over the grid (m-major), from the affine models."""
        d_values = np.asarray(d_values, dtype=float)
        rows = affine_rows(
            lambda m, d: self.broken.linearize_at(m, d, compensation), m_values,
            (d_values.min(), d_values.max()), self.sweep.loop.controller.uses_admittance_inertia())
        stacks = []
        for k in range(4):
            X0 = np.stack([x0[k] for x0, _ in rows])[:, None]
            X1 = np.stack([x1[k] for _, x1 in rows])[:, None]
            X = X0 + d_values[None, :, None, None] * X1
            stacks.append(X.reshape((-1,) + X.shape[2:]))
        return stacks

    def delay_free_verdict(self, matrices):
        """(stable, unresolved) per point of the delay-free loop (analysis/resolution.py)."""
        with np.errstate(over="ignore", invalid="ignore"):
            reduced = self.sweep.pole_filter.reduce(close_loop(*matrices))
        value, uncertainty = max_real_and_uncertainty(reduced)
        mask = unresolved(value, uncertainty, self.tolerance)
        with np.errstate(invalid="ignore"):
            return (value < -self.tolerance) & ~mask, mask

    def delay_free_stable(self, matrices):
        return self.delay_free_verdict(matrices)[0]

    def delay_margins(self, m_values, d_values, compensation):
        """The delay margin (s) on the grid: 0 where the delay-free loop is unstable, NaN
        where its verdict is unresolved."""
        matrices = self.matrices(m_values, d_values, compensation)
        return self._margins(matrices).reshape(len(m_values), len(d_values))

    def _margins(self, matrices):
        stable, mask = self.delay_free_verdict(matrices)
        margins = np.where(mask, np.nan, 0.0)
        if stable.any():
            margins[stable] = crossing_delays(*(x[stable] for x in matrices))
        return margins

    def delay_margin_at(self, m_adm, d_adm, compensation):
        """One point from a fresh Linearize (the reference for the grid)."""
        matrices = [x[None] for x in self.broken.linearize_at(m_adm, d_adm, compensation)]
        return float(self._margins(matrices)[0])


def _modal(A, B, C):
    """G(s) = C (sI - A)^-1 B in a form that evaluates cheaply at many s, batched.

    A's kernel (the structural modes: null-space positions, an unread r_des) is
    split off first: its eigenvectors come out of ``eig`` nearly parallel. With
    x = K a + U b (K the kernel, U its orthonormal complement), a' = A_ab b + B_a u
    and b' = A_bb b + B_b u, so with A_bb = V diag(lam) V^-1
    G(s) = sum_k (C_b V + C_a A_ab V / s)_k (V^-1 B_b)_k / (s - lam_k) + C_a B_a / s.
    """
    _, singular, vh = np.linalg.svd(A)
    scale = np.maximum(1.0, singular[:, :1])
    rank = int(np.min(np.sum(singular > 1e-9 * scale, axis=-1)))
    U, K = np.swapaxes(vh[:, :rank], 1, 2), np.swapaxes(vh[:, rank:], 1, 2)
    lam, V = np.linalg.eig(U.swapaxes(1, 2) @ A @ U)
    if np.max(np.linalg.cond(V)) > 1e10:
        raise RuntimeError("the broken loop's A is close to defective here; no modal form")
    VinvB = np.linalg.solve(V, (U.swapaxes(1, 2) @ B).astype(complex))
    C_a = C @ K
    return lam, C @ U @ V, C_a @ (K.swapaxes(1, 2) @ A @ U) @ V, VinvB, C_a @ (K.swapaxes(1, 2) @ B)


def _response(modal, D, w):
    """G(j w) for each point: w is (P, W) or (W,); returns (P, W, k, k)."""
    lam, CV, CV_kernel, VinvB, G_kernel = modal
    w = np.broadcast_to(w, (lam.shape[0],) + np.shape(w)[-1:])
    s = (1j * w)[:, :, None, None]
    inverse = 1.0 / (s - lam[:, None, None, :])  # (P, W, 1, n)
    left = (CV[:, None] + CV_kernel[:, None] / s) * inverse  # (P, W, k, n)
    return left @ VinvB[:, None] + G_kernel[:, None] / s + D[:, None]


def _take(modal, index):
    return tuple(x[index] for x in modal)


def frequency_grid(A):
    """Log-spaced frequencies from 1e-3 rad/s to 10 times the fastest pole."""
    top = max(100.0, 10.0 * float(np.abs(np.linalg.eigvals(A)).max()))
    decades = np.log10(top) + 3.0
    return np.geomspace(1e-3, top, int(np.ceil(decades * PER_DECADE)) + 1)


def crossing_delays(A, B, C, D, frequencies=None):
    """The smallest delay tau with a root of det(I - e^(-s tau) G(s)) at s = j w, per point.

    inf where no eigenvalue of G(j w) reaches |lambda| = 1 on the grid's frequencies.
    """
    point, w, phase = crossings(A, B, C, D, frequencies)
    result = np.full(A.shape[0], np.inf)
    np.minimum.at(result, point, phase / w)
    return result


def crossings(A, B, C, D, frequencies=None):
    """Every (point, w, phase) where an eigenvalue of G(j w) has |lambda| = 1.

    phase = arg(lambda) in [0, 2 pi): the delay that closes the loop there eats
    w tau = phase, i.e. the phase margin of that locus for L = -G.
    """
    frequencies = frequency_grid(A) if frequencies is None else frequencies
    modal = _modal(A, B, C)
    found = []  # (point, frequency index, sorted locus, above 1 at the lower end)
    for start in range(0, A.shape[0], POINTS_PER_CHUNK):
        part = np.arange(start, min(start + POINTS_PER_CHUNK, A.shape[0]))
        G = _response(_take(modal, part), D[part], frequencies)
        above = np.sort(np.abs(np.linalg.eigvals(G)), axis=-1) > 1.0
        point, index, locus = np.nonzero(above[:, 1:] != above[:, :-1])
        found.append((part[point], index, locus, above[point, index, locus]))
    point, index, locus, lo_above = (np.concatenate(x) for x in zip(*found))
    sub, D_sub = _take(modal, point), D[point]
    lo, hi = np.log(frequencies[index]), np.log(frequencies[index + 1])
    rows = np.arange(point.size)
    for _ in range(BISECTION_STEPS if point.size else 0):  # all at once, each on its locus
        mid = 0.5 * (lo + hi)
        G = _response(sub, D_sub, np.exp(mid)[:, None])[:, 0]
        same = (np.sort(np.abs(np.linalg.eigvals(G)), axis=-1)[rows, locus] > 1.0) == lo_above
        lo, hi = np.where(same, mid, lo), np.where(same, hi, mid)
    w = np.exp(0.5 * (lo + hi))
    if not point.size:
        return point, w, w
    eigenvalues = np.linalg.eigvals(_response(sub, D_sub, w[:, None])[:, 0])
    nearest = eigenvalues[rows, np.abs(np.abs(eigenvalues) - 1.0).argmin(axis=-1)]
    return point, w, np.mod(np.angle(nearest), 2.0 * np.pi)


def pade_loop(A, B, C, D, delay, order):
    """A of the loop u = Pade_N(delay) y, one approximant per channel (one point)."""
    import control
    import scipy.signal

    num, den = control.pade(delay, order)
    Ap, Bp, Cp, Dp = scipy.signal.tf2ss(num, den)
    k = B.shape[1]
    eye = np.eye(k)
    Ap, Bp, Cp, Dp = np.kron(eye, Ap), np.kron(eye, Bp), np.kron(eye, Cp), np.kron(eye, Dp)
    if np.abs(D).max() > 0:
        raise ValueError("the broken loop must be strictly proper")
    return np.block([[A + B @ Dp @ C, B @ Cp], [Bp @ C, Ap]])


def pade_stable(A, B, C, D, delay, order, structural):
    """Whether the Pade loop has no pole with Re > 0 but its ``structural`` zeros.

    The structural modes stay at s = 0 whatever the delay; they are the poles
    nearest 0, which a delay margin's crossing at j w, w > 0, never is.
    """
    poles = np.linalg.eigvals(pade_loop(A, B, C, D, delay, order))
    deciding = poles[np.argsort(np.abs(poles))[structural:]]
    return bool(deciding.real.max() < 0.0)


def pade_delay_margin(A, B, C, D, order, structural, *, tau_max=10.0, steps=60):
    """Brute force: the first delay at which the order-N Pade loop turns unstable."""
    taus = np.concatenate([[0.0], np.geomspace(1e-4, tau_max, steps)])
    stable = [pade_stable(A, B, C, D, tau, order, structural) if tau else True for tau in taus]
    if all(stable):
        return np.inf
    first = stable.index(False)
    lo, hi = taus[first - 1], taus[first]
    for _ in range(40):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if pade_stable(A, B, C, D, mid, order, structural) else (lo, mid)
    return 0.5 * (lo + hi)


# The bandwidths the lowest stable one is searched among (rad/s), and bisection steps.
BANDWIDTHS = np.geomspace(1e-2, 1e3, 12)
BANDWIDTH_STEPS = 12


def lag_scenario(scenario):
    """The scenario on the lag platform without delay (the bandwidth margin's loop)."""
    platform = dataclasses.replace(scenario.platform, kind="lag", lag=dataclasses.replace(
        scenario.platform.lag, delay=0.0))
    return dataclasses.replace(scenario, platform=platform)


class BandwidthSweep:
    """The lag platform's loop with A(m, d, omega_v) = A(m, d, w1) + (omega_v - w1) A_w."""

    def __init__(self, scenario):
        self.sweep = AdmittanceSweep(lag_scenario(scenario))
        self.tolerance = scenario.polemap.marginal_tolerance
        self._platform = self.sweep.loop.systems.platform.system
        self._platform_context = self._platform.GetMyMutableContextFromRoot(self.sweep.context)

    def set_bandwidth(self, bandwidth):
        self._platform.set_bandwidth(self._platform_context, bandwidth)

    def reduced_models(self, m_values, d_values, compensation, w1=1.0, w2=10.0):
        """(R0, R1, Rw), each (N_m, N_d, r, r): reduced A = R0 + d... at w1, plus a w-slope."""
        d_values = np.asarray(d_values, dtype=float)
        d_range = (d_values.min(), d_values.max())
        stacks = []
        for bandwidth in (w1, w2):
            self.set_bandwidth(bandwidth)
            rows = self.sweep.row_models(m_values, compensation, d_range=d_range)
            B0 = np.stack([b0 for b0, _ in rows])[:, None]
            B1 = np.stack([b1 for _, b1 in rows])[:, None]
            stacks.append(B0 + d_values[None, :, None, None] * B1)
        slope = (stacks[1] - stacks[0]) / (w2 - w1)
        self._check(m_values[-1], d_values[0], compensation, stacks[0][-1, 0] + (40.0 - w1)
                    * slope[-1, 0], 40.0)
        self.set_bandwidth(self.sweep.scenario.platform.lag.bandwidth)
        return stacks[0] - w1 * slope, slope

    def _check(self, m_adm, d_adm, compensation, model, bandwidth):
        self.set_bandwidth(bandwidth)
        fresh = self.sweep.pole_filter.reduce(self.sweep.linearize_at(m_adm, d_adm, compensation))
        error = np.abs(model - fresh).max() / max(1.0, np.abs(fresh).max())
        if error > 1e-9:
            raise RuntimeError(f"the loop is not affine in the lag bandwidth (error {error:.2e})")

    def _stable(self, base, slope, bandwidth):
        """Per point: whether the loop at its own ``bandwidth`` (array) is stable."""
        A = base + bandwidth[..., None, None] * slope
        return np.linalg.eigvals(A).real.max(axis=-1) < -self.tolerance

    def margins(self, m_values, d_values, compensation):
        """The lowest bandwidth (rad/s) above which the loop stays stable, per point.

        0 where every bandwidth down to BANDWIDTHS[0] is stable, inf where even
        BANDWIDTHS[-1] is not.
        """
        base, slope = self.reduced_models(m_values, d_values, compensation)
        scan = np.stack([self._stable(base, slope, np.full(base.shape[:2], w)) for w in BANDWIDTHS],
                        axis=-1)
        # the first scanned bandwidth from which every higher one is stable
        stable_above = np.flip(np.cumprod(np.flip(scan, axis=-1), axis=-1), axis=-1).astype(bool)
        first = np.where(stable_above.any(axis=-1), stable_above.argmax(axis=-1), BANDWIDTHS.size)
        result = np.where(first == BANDWIDTHS.size, np.inf, 0.0)
        inside = (first > 0) & (first < BANDWIDTHS.size)
        base, slope, first = base[inside], slope[inside], first[inside]
        lo, hi = np.log(BANDWIDTHS[first - 1]), np.log(BANDWIDTHS[first])
        for _ in range(BANDWIDTH_STEPS):
            mid = 0.5 * (lo + hi)
            stable = self._stable(base, slope, np.exp(mid))
            lo, hi = np.where(stable, lo, mid), np.where(stable, mid, hi)
        result[inside] = np.exp(hi)
        return result


@dataclasses.dataclass
class ClassicMargins:
    """Gain, phase and delay margins of L = -G (negative feedback) at one admittance.

    ``method``: python-control's ``stability_margins`` for one channel; for several,
    the eigenvalue (characteristic) loci of L(j w): the phase margin of the locus
    that crosses |lambda| = 1 first in delay, and the gain margin as the factor on
    every channel at once that destabilizes the loop (where a locus crosses the
    negative real axis). Loci are not a robustness bound for independent
    perturbations per channel; for the same delay on every channel they are exact.
    """

    method: str
    gain_margin: float  # factor on the loop gain (inf: no gain destabilizes it)
    phase_margin: float  # deg
    crossover: float  # rad/s, where the phase margin is read
    delay_margin: float  # s
    frequencies: np.ndarray
    loci: np.ndarray  # (W, k): eigenvalues of L(j w); k = 1 for one channel


def classic_margins(margins, m_adm, d_adm, compensation):
    """ClassicMargins of a MarginSweep's loop at (m_adm, d_adm)."""
    import control

    A, B, C, D = margins.broken.linearize_at(m_adm, d_adm, compensation)
    if margins.delay_free_verdict([x[None] for x in (A, B, C, D)])[1][0]:
        raise ConfigError(
            f"admittance (mass {m_adm:g}, damping {d_adm:g}): the loop's verdict there is beyond "
            "what double precision resolves (docs/architecture.md, section 4); no margins")
    L = control.ss(A, B, -C, -D)
    frequencies = frequency_grid(A[None])
    response = np.moveaxis(control.frequency_response(L, frequencies).frdata, -1, 0)
    loci = np.linalg.eigvals(response)
    point, w, phase = crossings(A[None], B[None], C[None], D[None])
    first = int(np.argmin(phase / w)) if point.size else None
    stable = bool(margins.delay_free_stable([x[None] for x in (A, B, C, D)])[0])
    delay = (phase[first] / w[first] if first is not None else np.inf) if stable else 0.0
    crossover = float(w[first]) if first is not None else np.nan
    if B.shape[1] == 1:
        # the structural modes neither reach nor leave the channel: the transfer
        # function's minreal cancels them (python-control's state-space one needs slycot)
        with np.errstate(invalid="ignore", divide="ignore"):
            siso = control.tf(L).minreal(tol=1e-7)
            gm, pm, _, _, wgc, _ = control.stability_margins(siso)
        return ClassicMargins("SISO: python-control stability_margins", float(gm), float(pm),
                              float(wgc), float(delay), frequencies, loci)
    pm = float(np.degrees(phase[first])) if first is not None else np.inf
    return ClassicMargins("MIMO: eigenvalue loci", loop_gain_margin(margins, A, B, C, D), pm,
                          crossover, float(delay), frequencies, loci)


def loop_gain_margin(margins, A, B, C, D, top=1e3):
    """The smallest factor k > 1 on every channel (u = k y) that destabilizes the loop.

    The structural modes are the poles nearest 0, as in ``pade_stable``: the pole
    filter's subspaces are those of k = 1 and need not stay invariant at other k.
    """
    structural = margins.sweep.pole_filter.structural_basis.shape[1]

    def stable(k):
        poles = np.linalg.eigvals(close_loop(A, k * B, C, k * D))
        return poles[np.argsort(np.abs(poles))[structural:]].real.max() < -margins.tolerance

    gains = np.geomspace(1.0, top, 61)
    unstable = [k for k in gains[1:] if not stable(k)]
    if not unstable:
        return np.inf
    hi = unstable[0]
    lo = gains[np.searchsorted(gains, hi) - 1]
    for _ in range(40):
        mid = np.sqrt(lo * hi)
        lo, hi = (mid, hi) if stable(mid) else (lo, mid)
    return float(np.sqrt(lo * hi))
