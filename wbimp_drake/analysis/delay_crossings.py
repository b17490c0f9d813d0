"""The delay margin of a broken loop (A, B, C, D): exact crossings and Pade loops
(docs/architecture.md, section 9).

With G the broken loop from the platform's command u to the admittance's outputs y
and the delay-free loop u = y stable, a delay tau (u = e^(-s tau) y) puts a root on
the imaginary axis at s = j w only where an eigenvalue lambda of G(j w) has
|lambda| = 1 and e^(-j w tau) lambda = 1, at tau = arg(lambda) / w (mod 2 pi / w).

- **Exact** (``crossing_delays``): the margin is the smallest such tau. G(j w)
  comes from the modal form of A on a log grid of frequencies, the crossings of
  |lambda| = 1 are refined by bisection (all points at once).
- **Pade** (``pade_delay_margin``): the delay replaced by a Pade approximant of
  order N on every channel, the first unstable tau found by a scan and bisection on
  the eigenvalues; it converges to the exact margin as N rises (tests/test_margins.py
  shows the convergence).
"""

import numpy as np

# Frequencies per decade of the crossing search, and bisection steps in log w.
PER_DECADE = 40
BISECTION_STEPS = 36
POINTS_PER_CHUNK = 64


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


def frequency_grid(A: np.ndarray) -> np.ndarray:
    """Log-spaced frequencies from 1e-3 rad/s to 10 times the fastest pole."""
    top = max(100.0, 10.0 * float(np.abs(np.linalg.eigvals(A)).max()))
    decades = np.log10(top) + 3.0
    return np.geomspace(1e-3, top, int(np.ceil(decades * PER_DECADE)) + 1)


def crossing_delays(A: np.ndarray, B: np.ndarray, C: np.ndarray, D: np.ndarray,
                    frequencies: np.ndarray | None = None) -> np.ndarray:
    """The smallest delay tau with a root of det(I - e^(-s tau) G(s)) at s = j w, per point.

    inf where no eigenvalue of G(j w) reaches |lambda| = 1 on the grid's frequencies.
    """
    point, w, phase = crossings(A, B, C, D, frequencies)
    result = np.full(A.shape[0], np.inf)
    np.minimum.at(result, point, phase / w)
    return result


def crossings(A: np.ndarray, B: np.ndarray, C: np.ndarray, D: np.ndarray,
              frequencies: np.ndarray | None = None,
              ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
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


def pade_loop(A: np.ndarray, B: np.ndarray, C: np.ndarray, D: np.ndarray, delay: float,
              order: int) -> np.ndarray:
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


def pade_stable(A: np.ndarray, B: np.ndarray, C: np.ndarray, D: np.ndarray, delay: float,
                order: int, structural: int) -> bool:
    """Whether the Pade loop has no pole with Re > 0 but its ``structural`` zeros.

    The structural modes stay at s = 0 whatever the delay; they are the poles
    nearest 0, which a delay margin's crossing at j w, w > 0, never is.
    """
    poles = np.linalg.eigvals(pade_loop(A, B, C, D, delay, order))
    deciding = poles[np.argsort(np.abs(poles))[structural:]]
    return bool(deciding.real.max() < 0.0)


def pade_delay_margin(A: np.ndarray, B: np.ndarray, C: np.ndarray, D: np.ndarray, order: int,
                      structural: int, *, tau_max: float = 10.0, steps: int = 60) -> float:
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
