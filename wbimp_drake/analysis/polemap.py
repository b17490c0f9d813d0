"""Stability maps over the admittance parameters (Fig. 4), with and without compensation.

At a fixed configuration the closed-loop A is affine in d_adm, and in (1/m_adm,
d_adm/m_adm) when the controller does not itself use M_adm: the admittance rows are
(tau_virt - d rd)/m, and rdd enters the rest only linearly (docs/architecture.md, section 4). The fast path
linearizes a handful of times (three per compensation mode, or one per m_adm value
and two for the d_adm slope when the controller's damping design or null-space
projection uses Mbar of eq. (20)), checks the affine model against fresh
linearizations, and solves the grid's eigenvalue problems in batches. The exact
path calls Drake's Linearize at every grid point. On both, a point whose verdict
double precision cannot resolve (analysis/resolution.py) is unresolved: NaN in the
map, True in its mask; on the fast path so is a grid corner where a fresh
Linearize disagrees with the affine model's verdict.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from pathlib import Path

import numpy as np
from tqdm import tqdm

from wbimp_drake.analysis.admittance_sweep import AdmittanceSweep
from wbimp_drake.loop.closed_loop import build_closed_loop
from wbimp_drake.analysis.resolution import deciding, guarded, max_real_and_uncertainty
from wbimp_drake.output.files import make_directory, write_atomically
from wbimp_drake.scenario.schema import Scenario

# Matrices per batched eigenvalue call: bounds memory at a few MB for any grid.
EIGENVALUE_CHUNK = 2048


@dataclasses.dataclass
class PoleMap:
    """max_real of the remaining closed-loop poles on an (m_adm, d_adm) grid.

    NaN where the point is unresolved (``unresolved[compensated]`` True there).
    """

    m_adm: np.ndarray  # (N_m,)
    d_adm: np.ndarray  # (N_d,)
    max_real_uncompensated: np.ndarray  # (N_m, N_d)
    max_real_compensated: np.ndarray  # (N_m, N_d)
    stiffness: np.ndarray
    tolerance: float
    # polemap.sampled: {compensated: ln|z| / T} of the loop sampled at control_period
    sampled_rate: dict[bool, np.ndarray] | None = None
    control_period: float = 0.0
    # {compensated: (N_m, N_d) bool}: no verdict there (analysis/resolution.py)
    unresolved: dict[bool, np.ndarray] | None = None
    sampled_unresolved: dict[bool, np.ndarray] | None = None

    def max_real(self, compensated: bool) -> np.ndarray:
        return self.max_real_compensated if compensated else self.max_real_uncompensated

    def unresolved_mask(self, compensated: bool, sampled: bool = False) -> np.ndarray:
        """Where the continuous (or, ``sampled``, the sampled) map has no verdict."""
        masks = self.sampled_unresolved if sampled else self.unresolved
        if masks is None:
            return ~np.isfinite(self.max_real(compensated))
        return masks[compensated]

    def disagreement(self, compensated: bool) -> np.ndarray:
        """Where the sampled verdict (unstable or not) and the continuous one, both resolved, differ."""
        if self.sampled_rate is None:
            return np.zeros(self.max_real(compensated).shape, dtype=bool)
        unstable = self.max_real(compensated) > self.tolerance
        resolved = ~(self.unresolved_mask(compensated)
                     | self.unresolved_mask(compensated, sampled=True))
        return resolved & (unstable != (self.sampled_rate[compensated] > self.tolerance))

    def unstable_share(self, compensated: bool) -> float:
        """The fraction of the grid whose max_real exceeds the marginal tolerance."""
        return float(np.mean(self.max_real(compensated) > self.tolerance))

    def marginal_share(self, compensated: bool) -> float:
        """The fraction of the grid resolved as marginal: |max_real| within the tolerance."""
        with np.errstate(invalid="ignore"):
            return float(np.mean(np.abs(self.max_real(compensated)) <= self.tolerance))

    def unresolved_count(self, compensated: bool, sampled: bool = False) -> int:
        return int(self.unresolved_mask(compensated, sampled).sum())

    def arrays(self) -> dict[str, np.ndarray]:
        arrays = {
            "m_adm": self.m_adm,
            "d_adm": self.d_adm,
            "max_real_uncompensated": self.max_real_uncompensated,
            "max_real_compensated": self.max_real_compensated,
            "stiffness": self.stiffness,
            "marginal_tolerance": np.float64(self.tolerance),
            "unresolved_uncompensated": self.unresolved_mask(False),
            "unresolved_compensated": self.unresolved_mask(True),
        }
        if self.sampled_rate is not None:
            arrays.update(sampled_rate_uncompensated=self.sampled_rate[False],
                          sampled_rate_compensated=self.sampled_rate[True],
                          sampled_unresolved_uncompensated=self.unresolved_mask(False, True),
                          sampled_unresolved_compensated=self.unresolved_mask(True, True),
                          control_period=np.float64(self.control_period))
        return arrays


def _grid_points(m_values, d_values):
    m_grid, d_grid = np.meshgrid(m_values, d_values, indexing="ij")
    return m_grid.ravel(), d_grid.ravel()


def max_real_fast(sweep: AdmittanceSweep, m_values: np.ndarray, d_values: np.ndarray, compensation: bool,
                  progress: tqdm | None = None) -> tuple[np.ndarray, np.ndarray]:
    """(max_real, its uncertainty) on the grid from the affine models and batched
    eigenvalues; the corners whose verdict a fresh Linearize contradicts get an
    infinite uncertainty."""
    d_values = np.asarray(d_values, dtype=float)
    exact = {}  # the row models' own linearizations, which some corners are
    rows = sweep.row_models(m_values, compensation, progress, (d_values.min(), d_values.max()),
                            exact)
    result = np.empty((len(m_values), d_values.size))
    uncertainty = np.empty_like(result)
    rows_per_chunk = max(1, EIGENVALUE_CHUNK // d_values.size)
    decides = deciding(sweep.scenario.polemap.marginal_tolerance)
    for start in range(0, len(rows), rows_per_chunk):
        chunk = rows[start : start + rows_per_chunk]
        B0 = np.stack([b0 for b0, _ in chunk])[:, None]
        B1 = np.stack([b1 for _, b1 in chunk])[:, None]
        with np.errstate(over="ignore", invalid="ignore"):
            stack = B0 + d_values[None, :, None, None] * B1
        part = slice(start, start + len(chunk))
        result[part], uncertainty[part] = max_real_and_uncertainty(stack, decides)
        if progress is not None:
            progress.update(len(chunk) * d_values.size)
    _check_corners(sweep, m_values, d_values, compensation, result, uncertainty, exact)
    return result, uncertainty


def _check_corners(sweep, m_values, d_values, compensation, result, uncertainty, linearized):
    """Where the grid reaches farthest from the affine models' own points, a fresh
    Linearize (or the one there that ``linearized`` holds by (m, d)) must give the
    same value within both uncertainties and the tolerance."""
    tolerance = sweep.scenario.polemap.marginal_tolerance
    for i in {0, len(m_values) - 1}:
        for j in {0, len(d_values) - 1}:
            exact, exact_uncertainty = _max_real_at(sweep, m_values[i], d_values[j], compensation,
                                                    linearized.get((m_values[i], d_values[j])))
            apart = abs(float(result[i, j]) - exact)
            if not apart <= tolerance + uncertainty[i, j] + exact_uncertainty:
                uncertainty[i, j] = np.inf


def _max_real_at(sweep, m_adm, d_adm, compensation, A=None):
    if A is None:
        A = sweep.linearize_at(m_adm, d_adm, compensation)
    A = sweep.pole_filter.reduce(A)
    value, uncertainty = max_real_and_uncertainty(
        A[None], deciding(sweep.scenario.polemap.marginal_tolerance))
    return float(value[0]), float(uncertainty[0])


def max_real_exact(sweep: AdmittanceSweep, m_values: np.ndarray, d_values: np.ndarray, compensation: bool,
                   progress: tqdm | None = None) -> tuple[np.ndarray, np.ndarray]:
    """(max_real, its uncertainty) on the grid from a Drake Linearize at every point."""
    m_flat, d_flat = _grid_points(m_values, d_values)
    result, uncertainty = np.empty(m_flat.size), np.empty(m_flat.size)
    for k, (m_adm, d_adm) in enumerate(zip(m_flat, d_flat)):
        result[k], uncertainty[k] = _max_real_at(sweep, m_adm, d_adm, compensation)
        if progress is not None:
            progress.update(1)
    shape = (len(m_values), len(d_values))
    return result.reshape(shape), uncertainty.reshape(shape)


def compute_polemap(scenario: Scenario, *, exact: bool = False, show_progress: bool = True) -> PoleMap:
    """Both maps of Fig. 4 for the scenario's grid (``scenario.polemap``).

    Parameters
    ----------
    scenario : Scenario
        A whole-body scenario on a linearizable platform.
    exact : bool
        Call ``Linearize`` at every grid point instead of the affine fast path.
    show_progress : bool
        A progress bar on a terminal.

    Returns
    -------
    PoleMap
        The largest real part of the remaining poles over (m_adm, d_adm), with and
        without compensation, with each point's uncertainty (docs/architecture.md,
        section 4).

    Examples
    --------
    >>> from wbimp_drake import compute_polemap, preset
    >>> scenario = preset("linear3dof")
    >>> scenario.polemap.m_adm.lo = scenario.polemap.m_adm.hi = 0.1
    >>> scenario.polemap.d_adm.lo = scenario.polemap.d_adm.hi = 0.1
    >>> scenario.polemap.m_adm.n = scenario.polemap.d_adm.n = 1
    >>> polemap = compute_polemap(scenario, show_progress=False)
    >>> round(float(polemap.max_real(False)[0, 0]), 3)  # Sect. 3.5: 0.357 +/- 1.308j
    0.357
    >>> bool(polemap.max_real(True)[0, 0] < 0)
    True
    """
    m_values = scenario.polemap.m_adm.values()
    d_values = scenario.polemap.d_adm.values()
    sweep = AdmittanceSweep(scenario)
    maps = _guarded_maps(sweep, m_values, d_values, scenario.polemap.marginal_tolerance,
                         exact=exact, show_progress=show_progress)
    sampled = sampled_unresolved = None
    if scenario.polemap.sampled:  # the same fast affine path, through an exact ZOH
        from wbimp_drake.analysis.sampled import sampled_maps

        sampled, sampled_unresolved = sampled_maps(sweep, scenario, m_values, d_values,
                                                   exact=exact)
    return PoleMap(
        m_adm=m_values,
        d_adm=d_values,
        max_real_uncompensated=maps[False][0],
        max_real_compensated=maps[True][0],
        unresolved={compensation: mask for compensation, (_, mask) in maps.items()},
        sampled_unresolved=sampled_unresolved,
        stiffness=np.asarray(scenario.impedance.stiffness, dtype=float).squeeze(),
        tolerance=scenario.polemap.marginal_tolerance,
        sampled_rate=sampled,
        control_period=scenario.simulation.control_period if sampled else 0.0,
    )


def _guarded_maps(sweep, m_values, d_values, tolerance, *, exact, show_progress):
    """{compensation: guarded (max_real, unresolved mask)}, one progress bar over both maps."""
    compute = max_real_exact if exact else max_real_fast
    with tqdm(total=2 * m_values.size * d_values.size, desc="pole map" + (" (exact)" if exact else ""),
              unit="pt", disable=None if show_progress else True, leave=False) as progress:
        return {compensation: guarded(*compute(sweep, m_values, d_values, compensation, progress), tolerance)
                for compensation in (False, True)}


# Largest N_m x N_d of one map (--max-points of wbimp polemap and wbimp sweep).
MAX_GRID_POINTS = 4_000_000


def check_grid_size(scenario: Scenario, max_points: int | None = None, *, variants: int = 1) -> None:
    """Refuses a grid above ``max_points`` (--max-points; None: MAX_GRID_POINTS) with a
    memory estimate.

    The estimate: the result arrays (both maps, float64, of ``variants`` scenarios)
    and one batched eigenvalue call of max_real_fast, whose chunk holds
    max(1, EIGENVALUE_CHUNK // N_d) rows of N_d state matrices (the stack and one
    temporary of it) plus their complex eigenvalues. The loop is built only to
    count its states when the grid is refused.
    """
    from wbimp_drake.common.errors import ConfigError
    from wbimp_drake.common.validation import require_count

    max_points = MAX_GRID_POINTS if max_points is None else max_points
    require_count(max_points, "--max-points")
    n_m, n_d = scenario.polemap.m_adm.n, scenario.polemap.d_adm.n
    if n_m * n_d <= max_points:
        return

    def size(n: float) -> str:
        for unit in ("B", "KiB", "MiB", "GiB"):
            if n < 1024 or unit == "GiB":
                return f"{n:.0f} {unit}" if unit == "B" else f"{n:.1f} {unit}"
            n /= 1024

    n_states = build_closed_loop(scenario).diagram.CreateDefaultContext().num_continuous_states()
    matrices = min(n_m, max(1, EIGENVALUE_CHUNK // n_d)) * n_d
    chunk = matrices * (2 * n_states * n_states * 8 + n_states * 16)
    results = 2 * variants * n_m * n_d * 8
    raise ConfigError(
        f"polemap grid m_adm.n x d_adm.n = {n_m} x {n_d}: {n_m * n_d:,} points are above the "
        f"maximum of {max_points:,} per map (--max-points); estimated memory: result arrays "
        f"{size(results)}{f' for {variants} variants' if variants > 1 else ''}, one batched "
        f"eigenvalue chunk {size(chunk)} ({n_states} states)"
    )


def save_polemap(polemap: PoleMap, out_dir: str | Path, *, title: str = "",
                 markers: Mapping[str, tuple[float, float]] | None = None) -> tuple[Path, Path]:
    """Writes ``polemap.npz`` and ``polemap.png`` into out_dir, each all or nothing."""
    from wbimp_drake.output.plots import plot_polemap

    out_dir = make_directory(out_dir)

    def write_npz(tmp: str) -> None:
        with open(tmp, "wb") as stream:
            np.savez(stream, **polemap.arrays())

    write_atomically(out_dir / "polemap.npz", write_npz)
    write_atomically(
        out_dir / "polemap.png",
        lambda tmp: plot_polemap(polemap, tmp, title=title, markers=markers),
    )
    return out_dir / "polemap.npz", out_dir / "polemap.png"
