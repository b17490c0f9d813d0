"""The margin study and the admittance recommendation (``wbimp margins``, ``wbimp tune``).

``wbimp margins`` maps, over the scenario's (m_adm, d_adm) grid and without and with
compensation, the delay margin of the platform's command and the lowest stable
lag-platform bandwidth, and gives the classic margins at the scenario's own
admittance (analysis/margins.py; docs/margins.md).

``wbimp tune --delay-margin T`` answers "how light can the base feel and stay
safe": the smallest m_adm on the grid, refined by bisection, for which some d_adm
keeps the compensated loop stable with a delay margin of at least T, and stable
sampled at simulation.control_period, with the d_adm that gives it the largest
margin; on the ideal platform and on the scenario's own.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
from pathlib import Path

import numpy as np

from wbimp_drake.analysis.bandwidth_margins import BandwidthSweep
from wbimp_drake.analysis.margins import ClassicMargins, MarginSweep, classic_margins
from wbimp_drake.analysis.sampled import SampledSweep
from wbimp_drake.common.errors import ConfigError
from wbimp_drake.scenario.schema import Scenario

MARGINS_FILES = ("margins.npz", "margins.png", "bode.png", "nyquist.png")
TUNE_FILES = ("tune.json", "tune.png")


@dataclasses.dataclass
class MarginMaps:
    """Delay margins (s) and lowest stable lag bandwidths (rad/s) on the grid, per mode."""

    m_adm: np.ndarray
    d_adm: np.ndarray
    # {compensation: (N_m, N_d)}; 0: unstable without delay, inf: no crossing
    delay: dict[bool, np.ndarray]
    # {compensation: (N_m, N_d)}; 0: stable down to 0.01 rad/s; may be empty
    bandwidth: dict[bool, np.ndarray]
    platform: str

    def arrays(self) -> dict[str, np.ndarray]:
        arrays = {"m_adm": self.m_adm, "d_adm": self.d_adm}
        for compensation, name in ((False, "uncompensated"), (True, "compensated")):
            arrays[f"delay_margin_{name}"] = self.delay[compensation]
            if self.bandwidth:
                arrays[f"bandwidth_margin_{name}"] = self.bandwidth[compensation]
        return arrays


def compute_margin_maps(scenario: Scenario, *, bandwidth: bool = True) -> tuple[MarginSweep, MarginMaps]:
    """(MarginSweep, MarginMaps) of the scenario's grid (``scenario.polemap``)."""
    m_values = scenario.polemap.m_adm.values()
    d_values = scenario.polemap.d_adm.values()
    margins = MarginSweep(scenario)
    delay = {c: margins.delay_margins(m_values, d_values, c) for c in (False, True)}
    bandwidths = {}
    if bandwidth:
        lag = BandwidthSweep(scenario)
        bandwidths = {c: lag.margins(m_values, d_values, c) for c in (False, True)}
    return margins, MarginMaps(m_values, d_values, delay, bandwidths,
                               scenario.platform.describe())


@dataclasses.dataclass
class Recommendation:
    platform: str
    target: float  # the delay margin asked for (s)
    m_adm: float = float("nan")  # nan: no admittance on the grid reaches the target
    d_adm: float = float("nan")
    delay_margin: float = float("nan")  # inf: no delay destabilizes it
    at_grid_edge: bool = False  # the grid's lightest m_adm already keeps the margin
    d_adm_range: tuple[float, ...] = ()  # the grid's d_adm that keep the margin at the grid row of m_adm
    control_period: float = 0.0  # the loop is also stable sampled at this period (0: not asked)

    def found(self) -> bool:
        return bool(np.isfinite(self.m_adm))

    def line(self) -> str:
        if not self.found():
            sampled = (f" and stability sampled at {self.control_period:g} s"
                       if self.control_period else "")
            return (f"{self.platform}: no admittance on the grid keeps a delay margin of "
                    f"{self.target:g} s{sampled} with compensation")
        margin = (f"{self.delay_margin:.4g} s" if np.isfinite(self.delay_margin)
                  else "unbounded")
        edge = "; the grid's lightest m_adm: lower --m-adm to look further" if (
            self.at_grid_edge) else ""
        low, high = self.d_adm_range
        sampled = f", stable sampled at {self.control_period:g} s" if self.control_period else ""
        return (f"{self.platform}: m_adm = {self.m_adm:.4g}, d_adm = {self.d_adm:.4g} with "
                f"compensation (delay margin {margin}, target {self.target:g} s{sampled}; "
                f"d_adm from {low:.4g} to {high:.4g} on the grid{edge})")


def recommend(margins: MarginSweep, m_values: np.ndarray, d_values: np.ndarray, delay_map: np.ndarray,
              target: float, *, sampled: SampledSweep | None = None, steps: int = 16) -> Recommendation:
    """The smallest m_adm (and its best d_adm) whose compensated delay margin >= target.

    On the grid first; then bisection on m_adm between the first feasible row and
    the one below it, at that d_adm, with fresh per-point margins. With ``sampled``
    (an analysis.sampled.SampledSweep) the loop must also be stable at its control
    period: a light admittance can keep its delay margin and still fail at 1 kHz.
    """
    result = Recommendation(margins.scenario.platform.describe(), float(target))
    feasible = delay_map >= target
    if sampled is not None:
        feasible &= sampled.rates(m_values, d_values, True) < -margins.tolerance
        result.control_period = sampled.period
    rows = np.flatnonzero(feasible.any(axis=1))
    if not rows.size:
        return result
    i = int(rows[0])
    j = int(np.argmax(np.where(feasible[i], delay_map[i], -np.inf)))
    d_adm, hi, margin = float(d_values[j]), float(m_values[i]), float(delay_map[i, j])
    if i > 0:
        lo = float(m_values[i - 1])
        for _ in range(steps):
            mid = float(np.sqrt(lo * hi))
            value = margins.delay_margin_at(mid, d_adm, True)
            if value >= target and (sampled is None or sampled.rate_at(mid, d_adm, True)
                                    < -margins.tolerance):
                hi, margin = mid, value
            else:
                lo = mid
    result.m_adm, result.d_adm, result.delay_margin = hi, d_adm, margin
    result.at_grid_edge = i == 0
    result.d_adm_range = (float(d_values[feasible[i]].min()), float(d_values[feasible[i]].max()))
    return result


def on_platform(scenario: Scenario, kind: str) -> Scenario:
    platform = dataclasses.replace(scenario.platform, kind=kind)
    return dataclasses.replace(scenario, platform=platform)


def save_margins(out_dir: Path, maps: MarginMaps, classic: ClassicMargins, *, title: str = "") -> None:
    """margins.npz, margins.png, bode.png and nyquist.png into out_dir."""
    from wbimp_drake.output.files import write_atomically
    from wbimp_drake.output.margin_plots import plot_bode, plot_margin_maps, plot_nyquist

    arrays = maps.arrays()
    arrays.update(
        classic_method=np.array(classic.method), gain_margin=np.float64(classic.gain_margin),
        phase_margin_deg=np.float64(classic.phase_margin),
        crossover=np.float64(classic.crossover), delay_margin=np.float64(classic.delay_margin),
        frequencies=classic.frequencies, loci=classic.loci)

    def write_npz(tmp: str) -> None:
        with open(tmp, "wb") as stream:
            np.savez(stream, **arrays)

    write_atomically(out_dir / "margins.npz", write_npz)
    write_atomically(out_dir / "margins.png", lambda tmp: plot_margin_maps(maps, tmp, title=title))
    write_atomically(out_dir / "bode.png", lambda tmp: plot_bode(classic, tmp, title=title))
    write_atomically(out_dir / "nyquist.png", lambda tmp: plot_nyquist(classic, tmp, title=title))


def run_margins_command(args: argparse.Namespace) -> int:
    from wbimp_drake.scenario.command_line import map_scenario, map_title
    from wbimp_drake.output.files import atomic_directory, check_replaceable, output_directory

    out = output_directory(args.out)
    check_replaceable(out, MARGINS_FILES, "wbimp margins")
    scenario = map_scenario(args)
    margins, maps = compute_margin_maps(scenario, bandwidth=True)
    admittance = scenario.admittance
    classic = classic_margins(margins, float(admittance.mass[0]), float(admittance.damping[0]),
                              bool(scenario.impedance.compensation))
    with atomic_directory(out, MARGINS_FILES, "wbimp margins") as tmp:
        save_margins(tmp, maps, classic, title=map_title(scenario))
    print(f"wrote {out / 'margins.npz'}, margins.png, bode.png and nyquist.png")
    print(f"at the scenario's admittance ({classic.method}): gain margin "
          f"{classic.gain_margin:.3g}, phase margin {classic.phase_margin:.1f} deg at "
          f"{classic.crossover:.3g} rad/s, delay margin {classic.delay_margin:.4g} s")
    for compensation in (False, True):
        delay = maps.delay[compensation]
        unresolved = int(np.isnan(delay).sum())
        median = np.nanmedian(delay) if unresolved < delay.size else np.nan
        bandwidth = int(np.isnan(maps.bandwidth[compensation]).sum()) if maps.bandwidth else 0
        print(f"{'with' if compensation else 'without'} compensation: delay margin "
              f"median {median:.4g} s, unstable without delay on "
              f"{100 * np.mean(delay == 0):.1f} % of the grid"
              + (f", unresolved (no verdict) on {unresolved} points" if unresolved else "")
              + (f"; lowest stable lag bandwidth unresolved on {bandwidth} points"
                 if bandwidth else ""))
    return 0


def run_tune_command(args: argparse.Namespace) -> int:
    from wbimp_drake.output.files import atomic_directory, check_replaceable, output_directory
    from wbimp_drake.platforms.registry import PlatformConfig
    from wbimp_drake.scenario.command_line import map_scenario

    if not (args.delay_margin > 0 and np.isfinite(args.delay_margin)):
        raise ConfigError(f"--delay-margin must be a number > 0, got {args.delay_margin}")
    out = output_directory(args.out) if args.out else None
    if out is not None:
        check_replaceable(out, TUNE_FILES, "wbimp tune")
    scenario = map_scenario(args)
    reference = PlatformConfig().kind  # the default platform: the paper's rd = rd_des
    kinds = [reference] + ([scenario.platform.kind] if scenario.platform.kind != reference else [])
    results = []
    for kind in kinds:
        margins, maps = compute_margin_maps(on_platform(scenario, kind), bandwidth=False)
        period = scenario.simulation.control_period
        sampled = SampledSweep(margins.sweep, period) if period > 0 else None
        found = recommend(margins, maps.m_adm, maps.d_adm, maps.delay[True], args.delay_margin,
                          sampled=sampled)
        print(found.line())
        results.append((maps, found))
    if out is not None:
        with atomic_directory(out, TUNE_FILES, "wbimp tune") as tmp:
            _save_tune(tmp, results, args.delay_margin)
        print(f"wrote {out / 'tune.json'} and {out / 'tune.png'}")
    return 0


def _save_tune(out_dir, results, target):
    from wbimp_drake.output.files import write_atomically
    from wbimp_drake.output.margin_plots import plot_margin_maps

    summary = [dataclasses.asdict(found) for _, found in results]
    for entry in summary:
        entry.update({k: (v if np.isfinite(v) else "inf" if v > 0 else None)
                      for k, v in entry.items() if isinstance(v, float)})
    write_atomically(out_dir / "tune.json",
                     lambda tmp: Path(tmp).write_text(json.dumps(summary, indent=2) + "\n"))
    maps, found = results[-1]
    markers = {"recommended": (found.m_adm, found.d_adm)} if found.found() else None
    write_atomically(out_dir / "tune.png", lambda tmp: plot_margin_maps(
        maps, tmp, title=f"{found.platform}: delay margin >= {target:g} s", markers=markers,
        target=target))
