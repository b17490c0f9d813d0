"""The bandwidth margin: the lowest lag-platform bandwidth omega_v above which the
loop stays stable (docs/architecture.md, section 9).

A is affine in omega_v, so two affine models of the reduced A (at w1 and w2) give
A(m, d, omega_v) at every bandwidth; the lowest stable one is found by a scan and
bisection in log omega_v. Each verdict on the way is under the validity guard
(analysis/resolution.py): a margin that rests on an unresolved one is NaN.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence

import numpy as np

from wbimp_drake.analysis.admittance_sweep import AdmittanceSweep
from wbimp_drake.analysis.resolution import deciding, max_real_and_uncertainty, unresolved
from wbimp_drake.scenario.schema import Scenario

# The bandwidths the lowest stable one is searched among (rad/s), and bisection steps.
BANDWIDTHS = np.geomspace(1e-2, 1e3, 12)
BANDWIDTH_STEPS = 12


def lag_scenario(scenario: Scenario) -> Scenario:
    """The scenario on the lag platform without delay (the bandwidth margin's loop)."""
    platform = dataclasses.replace(scenario.platform, kind="lag", lag=dataclasses.replace(
        scenario.platform.lag, delay=0.0))
    return dataclasses.replace(scenario, platform=platform)


class BandwidthSweep:
    """The lag platform's loop with A(m, d, omega_v) = A(m, d, w1) + (omega_v - w1) A_w."""

    def __init__(self, scenario: Scenario):
        self.sweep = AdmittanceSweep(lag_scenario(scenario))
        self.tolerance = scenario.polemap.marginal_tolerance
        self._platform = self.sweep.loop.systems.platform.system
        self._platform_context = self._platform.GetMyMutableContextFromRoot(self.sweep.context)

    def set_bandwidth(self, bandwidth: float) -> None:
        """Sets the lag platform's bandwidth omega_v (rad/s) in the sweep's context."""
        self._platform.set_bandwidth(self._platform_context, bandwidth)

    def reduced_models(self, m_values: Sequence[float], d_values: Sequence[float],
                       compensation: bool, w1: float = 1.0,
                       w2: float = 10.0) -> tuple[np.ndarray, np.ndarray]:
        """(A0, A_w), each (N_m, N_d, r, r): the reduced A = A0 + omega_v A_w on the grid,
        from the row models at bandwidths w1 and w2 (checked at 40 rad/s)."""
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

    def _verdict(self, base, slope, bandwidth):
        """Per point: (resolved stable, unresolved) of the loop at its own ``bandwidth``
        (array), under the validity guard (analysis/resolution.py)."""
        with np.errstate(over="ignore", invalid="ignore"):
            A = base + bandwidth[..., None, None] * slope
        value, uncertainty = max_real_and_uncertainty(A, deciding(self.tolerance))
        mask = unresolved(value, uncertainty, self.tolerance)
        with np.errstate(invalid="ignore"):
            return (value < -self.tolerance) & ~mask, mask

    def margins(self, m_values: Sequence[float], d_values: Sequence[float],
                compensation: bool) -> np.ndarray:
        """The lowest bandwidth (rad/s) above which the loop stays stable, per point.

        0 where every bandwidth down to BANDWIDTHS[0] is stable, inf where even
        BANDWIDTHS[-1] is not; NaN where the scan's verdict at the bracket below the
        answer (or at BANDWIDTHS[-1] for inf) is unresolved. The bisection takes an
        unresolved verdict as not stable: near the answer the loop is marginal, and
        the margin returned is a bandwidth whose verdict is a resolved stable.
        """
        base, slope = self.reduced_models(m_values, d_values, compensation)
        verdicts = [self._verdict(base, slope, np.full(base.shape[:2], w)) for w in BANDWIDTHS]
        scan = np.stack([stable for stable, _ in verdicts], axis=-1)
        doubtful = np.stack([mask for _, mask in verdicts], axis=-1)
        # the first scanned bandwidth from which every higher one is (resolved) stable
        stable_above = np.flip(np.cumprod(np.flip(scan, axis=-1), axis=-1), axis=-1).astype(bool)
        first = np.where(stable_above.any(axis=-1), stable_above.argmax(axis=-1), BANDWIDTHS.size)
        below = np.take_along_axis(doubtful, np.maximum(first - 1, 0)[..., None], axis=-1)[..., 0]
        result = np.where((first > 0) & below, np.nan,
                          np.where(first == BANDWIDTHS.size, np.inf, 0.0))
        inside = (first > 0) & (first < BANDWIDTHS.size) & ~below
        base, slope, first = base[inside], slope[inside], first[inside]
        lo, hi = np.log(BANDWIDTHS[first - 1]), np.log(BANDWIDTHS[first])
        for _ in range(BANDWIDTH_STEPS):
            mid = 0.5 * (lo + hi)
            stable, _ = self._verdict(base, slope, np.exp(mid))
            lo, hi = np.where(stable, lo, mid), np.where(stable, mid, hi)
        result[inside] = np.exp(hi)
        return result
