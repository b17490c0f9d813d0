"""How far a parameterization is from instability (docs/architecture.md, section 9).

The loop is broken at the platform's command: the admittance's outputs that the
platform reads (rd_des on the lag platform; r_des, rd_des, rdd_des on the ideal
one). With G the broken loop from the platform's command u to the admittance's
outputs y, the unbroken loop is u = y, and a delay tau in the platform makes it
u = e^(-s tau) y.

- **Delay margin** (``MarginSweep``, on the grid): the smallest delay that puts a
  root on the imaginary axis, from the crossings of analysis/delay_crossings.py,
  where the delay-free loop is stable; NaN where its verdict is unresolved
  (analysis/resolution.py).
- **Bandwidth margin** (analysis/bandwidth_margins.py): the lowest lag-platform
  bandwidth omega_v above which the loop stays stable.
- **Classic margins** at one point (``classic_margins``): python-control's gain
  and phase margins of L = -G for one channel (SISO); for several channels the
  eigenvalue (characteristic) loci of G(j w), which with the same delay on every
  channel give the exact delay margin above.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence

import numpy as np

from pydrake.systems.framework import DiagramBuilder

from wbimp_drake.analysis.admittance_sweep import AdmittanceSweep
from wbimp_drake.analysis.broken_loop import (
    BrokenLoop,
    Cut,
    affine_rows,
    close_loop,
    destinations,
    stacked_over_d,
)
from wbimp_drake.analysis.delay_crossings import crossing_delays, crossings, frequency_grid
from wbimp_drake.analysis.resolution import deciding, max_real_and_uncertainty, unresolved
from wbimp_drake.common.errors import ConfigError
from wbimp_drake.platforms.registry import LINEARIZABLE_KINDS
from wbimp_drake.loop.closed_loop import ClosedLoopSystems
from wbimp_drake.scenario.schema import Scenario


def platform_cuts(builder: DiagramBuilder, systems: ClosedLoopSystems) -> list[Cut]:
    """The admittance outputs the platform reads, cut at the platform only."""
    platform = systems.platform.system
    admittance = systems.admittance
    ports = (admittance.get_r_des_output_port(), admittance.get_rd_des_output_port(),
             admittance.get_rdd_des_output_port())
    cuts = [(port, destinations(builder, port, within=platform)) for port in ports]
    return [(port, found) for port, found in cuts if found]


def margin_scenario(scenario: Scenario) -> Scenario:
    """The scenario's loop without the lag platform's Pade delay: the margin is the delay."""
    if not scenario.platform.registered().traits.linearizable:
        raise ConfigError(
            f"platform.kind {scenario.platform.kind!r}: margins need a linearizable "
            f"platform ({' or '.join(LINEARIZABLE_KINDS)})"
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

    def __init__(self, scenario: Scenario):
        self.scenario = margin_scenario(scenario)
        self.sweep = AdmittanceSweep(self.scenario)
        self.broken = BrokenLoop(self.sweep, platform_cuts)
        self.tolerance = scenario.polemap.marginal_tolerance

    def matrices(self, m_values: Sequence[float], d_values: Sequence[float],
                 compensation: bool) -> list[np.ndarray]:
        """(A, B, C, D) stacked over the grid (m-major), from the affine models."""
        d_values = np.asarray(d_values, dtype=float)
        rows = affine_rows(
            lambda m, d: self.broken.linearize_at(m, d, compensation), m_values,
            (d_values.min(), d_values.max()), self.sweep.loop.controller.uses_admittance_inertia())
        return stacked_over_d(rows, d_values)

    def delay_free_verdict(self, matrices: Sequence[np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
        """(stable, unresolved) per point of the delay-free loop (analysis/resolution.py)."""
        with np.errstate(over="ignore", invalid="ignore"):
            reduced = self.sweep.pole_filter.reduce(close_loop(*matrices))
        value, uncertainty = max_real_and_uncertainty(reduced, deciding(self.tolerance))
        mask = unresolved(value, uncertainty, self.tolerance)
        with np.errstate(invalid="ignore"):
            return (value < -self.tolerance) & ~mask, mask

    def delay_free_stable(self, matrices: Sequence[np.ndarray]) -> np.ndarray:
        """Where the delay-free loop is stable, resolved (delay_free_verdict's first part)."""
        return self.delay_free_verdict(matrices)[0]

    def delay_margins(self, m_values: Sequence[float], d_values: Sequence[float],
                      compensation: bool) -> np.ndarray:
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

    def delay_margin_at(self, m_adm: float, d_adm: float, compensation: bool) -> float:
        """One point from a fresh Linearize (the reference for the grid)."""
        matrices = [x[None] for x in self.broken.linearize_at(m_adm, d_adm, compensation)]
        return float(self._margins(matrices)[0])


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


def classic_margins(margins: MarginSweep, m_adm: float, d_adm: float,
                    compensation: bool) -> ClassicMargins:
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


def loop_gain_margin(margins: MarginSweep, A: np.ndarray, B: np.ndarray, C: np.ndarray,
                     D: np.ndarray, top: float = 1e3) -> float:
    """The smallest factor k > 1 on every channel (u = k y) that destabilizes the loop.

    The structural modes are the poles nearest 0, as in ``pade_stable``: the pole
    filter's subspaces are those of k = 1 and need not stay invariant at other k.
    """
    structural = margins.sweep.pole_filter.structural_basis.shape[1]

    def stable(k: float) -> bool:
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
