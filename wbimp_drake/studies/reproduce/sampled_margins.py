"""Beyond the paper: Justin's map sampled at the control rate, its delay
margins on the lag platform with and without compensation, and the recommended
admittance (docs/margins.md).

- **Sampled map**: Justin's pole map (justin.yaml) with ``polemap.sampled`` at
  simulation.control_period (1 kHz), beside the continuous verdicts
  (analysis/sampled.py).
- **Delay margins**: the same grid on the lag platform of ``bandwidth`` rad/s
  without delay, the largest delay of the platform's command for which the loop
  stays stable (the frequency-domain crossing of analysis/margins.py).
- **Recommendation**: the smallest m_adm (with its d_adm) whose compensated loop
  keeps a delay margin of ``target`` s and is stable at 1 kHz (studies/tune.py),
  marked on the margin map.

The grids are coarse (``grid_points``, fewer with manifest.quick): the section
checks verdicts, not the maps' resolution.
"""

from __future__ import annotations

import dataclasses
import typing
from pathlib import Path

import numpy as np

from wbimp_drake.analysis.polemap import PoleMap, compute_polemap
from wbimp_drake.scenario.schema import Scenario
from wbimp_drake.studies.reproduce.claims import REGRESSION, Claim
from wbimp_drake.studies.reproduce.page import Entry
from wbimp_drake.studies.tune import (
    MarginMaps, Recommendation, compute_margin_maps, on_platform, recommend)

SECTION = "Beyond the paper: sampled at 1 kHz, delay margins and the recommended admittance"


@dataclasses.dataclass(frozen=True)
class SampledMargins:
    """What the section runs."""

    scenario: str = "justin.yaml"
    grid_points: int = 21  # per axis, of the scenario's own grid range
    quick_grid_points: int = 5
    bandwidth: float = 20.0  # rad/s, the lag platform of the margins
    # On this lag platform, behind a delay (the platform's Pade delay),
    # Table 3 with compensation is stable at the first and unstable at the second (s).
    # The section linearizes both; the margin must lie between them.
    stable_delay: float = 0.1
    unstable_delay: float = 0.4
    # s, the delay margin the recommendation keeps: above Table 3's (0.209 s), so
    # that the recommendation answers a question Table 3 does not.
    target: float = 0.25


class Reproduction(typing.Protocol):
    """What the section reads of the reproduction's Manifest (manifest.py imports this
    module)."""

    sampled_margins: SampledMargins
    quick: bool


@dataclasses.dataclass
class SampledMarginsResult:
    """What the section found."""

    polemap: PoleMap  # with sampled_rate, on the ideal platform
    maps: MarginMaps  # on the lag platform
    table3: tuple[float, float]  # (m_adm, d_adm) of the scenario's first base axis
    table3_margins: dict[bool, float]  # {compensation: delay margin (s)} at Table 3, fresh Linearize
    recommendation: Recommendation
    recommended_margin: float  # s, the recommendation's margin from a fresh Linearize
    recommended_rate: float  # 1/s, its sampled rate from a fresh discretization
    target: float
    bounds: tuple[float, float]  # (stable_delay, unstable_delay)
    bound_verdicts: dict[float, str]  # {delay: verdict of the Pade-delay lag loop at Table 3, compensated}
    platform: str  # the lag platform's describe()


def _gridded(scenario, n):
    polemap = scenario.polemap
    polemap.m_adm = dataclasses.replace(polemap.m_adm, n=min(polemap.m_adm.n, n))
    polemap.d_adm = dataclasses.replace(polemap.d_adm, n=min(polemap.d_adm.n, n))
    return scenario


def lag_platform(scenario: Scenario, bandwidth: float) -> Scenario:
    """``scenario`` on the lag platform of ``bandwidth`` rad/s, without delay."""
    scenario = on_platform(scenario, "lag")
    scenario.platform.lag = dataclasses.replace(scenario.platform.lag, bandwidth=bandwidth, delay=0.0)
    return scenario


def delay_verdict(scenario: Scenario, bandwidth: float, delay: float) -> str:
    """The verdict of ``scenario`` (compensated) on the lag platform behind ``delay`` s."""
    from wbimp_drake.analysis.stability import closed_loop_poles
    from wbimp_drake.loop.closed_loop import build_closed_loop

    scenario = lag_platform(scenario, bandwidth)
    scenario.platform.lag = dataclasses.replace(scenario.platform.lag, delay=delay)
    scenario.impedance = dataclasses.replace(scenario.impedance, compensation=True)
    loop = build_closed_loop(scenario)
    return closed_loop_poles(loop, loop.create_context()).verdict


def sampled_margins_study(manifest: Reproduction) -> SampledMarginsResult:
    """Runs the sampled map, the margin maps and the recommendation of the manifest."""
    from wbimp_drake.analysis.sampled import SampledSweep
    from wbimp_drake.studies.reproduce.shipped import scenario_file

    study = manifest.sampled_margins
    n = study.quick_grid_points if manifest.quick else study.grid_points
    scenario = _gridded(scenario_file(study.scenario), n)
    scenario.polemap.sampled = True
    polemap = compute_polemap(scenario, show_progress=False)
    lag = lag_platform(scenario, study.bandwidth)
    margins, maps = compute_margin_maps(lag, bandwidth=False)
    table3 = (float(scenario.admittance.mass[0]), float(scenario.admittance.damping[0]))
    sampled = SampledSweep(margins.sweep, scenario.simulation.control_period)
    found = recommend(margins, maps.m_adm, maps.d_adm, maps.delay[True], study.target,
                      sampled=sampled)
    margin, rate = float("nan"), float("nan")
    if found.found():
        margin = margins.delay_margin_at(found.m_adm, found.d_adm, True)
        rate = sampled.rate_at(found.m_adm, found.d_adm, True)
    return SampledMarginsResult(
        polemap=polemap, maps=maps, table3=table3,
        table3_margins={c: margins.delay_margin_at(*table3, c) for c in (False, True)},
        recommendation=found, recommended_margin=margin, recommended_rate=rate,
        target=study.target, bounds=(study.stable_delay, study.unstable_delay),
        bound_verdicts={delay: delay_verdict(scenario, study.bandwidth, delay)
                        for delay in (study.stable_delay, study.unstable_delay)},
        platform=lag.platform.describe(),
    )


def _claim(name, text, holds, ours, unit=""):
    return Claim(name=name, text=text, holds=bool(holds), kind=REGRESSION, ours=ours, unit=unit)


def sampled_agrees_on_compensated_map(result: SampledMarginsResult) -> Claim:
    """Regression check: at 1 kHz no point of the compensated map changes its verdict."""
    differ = int(result.polemap.disagreement(True).sum())
    return _claim("sampled_agrees_on_compensated_map",
                  "Justin with compensation: the map sampled at "
                  f"{result.polemap.control_period:g} s gives the continuous verdict at every "
                  "grid point (regression check)", differ == 0, differ, "grid points")


def table3_delay_margin_between_lag_verdicts(result: SampledMarginsResult) -> Claim:
    """Regression check: the lag loop behind the lower delay is stable, behind the
    higher one unstable, and the compensated margin at Table 3 lies between them."""
    from wbimp_drake.analysis.stability import STABLE, UNSTABLE

    margin = result.table3_margins[True]
    low, high = result.bounds
    verdicts = result.bound_verdicts[low] == STABLE and result.bound_verdicts[high] == UNSTABLE
    return _claim("table3_delay_margin_between_lag_verdicts",
                  f"Table 3 with compensation on the {result.platform}: stable behind a {low:g} s "
                  f"delay, unstable behind {high:g} s, and the delay margin lies between them "
                  "(regression check)", verdicts and low < margin < high, margin, "s")


def recommendation_keeps_the_margin(result: SampledMarginsResult) -> Claim:
    """Regression check: the recommended admittance, checked afresh, keeps the target
    margin and is stable sampled at the control period."""
    found = result.recommendation
    holds = (found.found() and result.recommended_margin >= result.target
             and result.recommended_rate < 0)
    return _claim("recommendation_keeps_the_margin",
                  f"the recommended admittance keeps a delay margin of {result.target:g} s and is "
                  "stable at 1 kHz, from a fresh linearization (regression check)",
                  holds, result.recommended_margin, "s")


CLAIMS = (sampled_agrees_on_compensated_map, table3_delay_margin_between_lag_verdicts,
          recommendation_keeps_the_margin)


def _seconds(value):
    if value == 0:
        return "0 (unstable without delay)"
    return f"{value:.3f} s" if np.isfinite(value) else "unbounded"


def _caption(result):
    polemap, found = result.polemap, result.recommendation
    rates = polemap.sampled_rate
    recommended = "no admittance on the grid keeps it"
    if found.found():
        edge = " (the grid's lightest m_adm)" if found.at_grid_edge else ""
        recommended = (f"m_adm = {found.m_adm:.3g} kg{edge}, d_adm = {found.d_adm:.3g} kg/s, "
                       f"delay margin {_seconds(result.recommended_margin)}")
    delay = result.maps.delay
    bounds = " and ".join(f"{verdict} behind {delay_s:g} s"
                          for delay_s, verdict in result.bound_verdicts.items())
    return (
        f"Top: Justin's pole map ({len(polemap.m_adm)} x {len(polemap.d_adm)}, ideal platform), "
        f"continuous, crossed where the loop sampled at {polemap.control_period:g} s (zero-order "
        f"hold) decides otherwise: {int(polemap.disagreement(False).sum())} points without "
        f"compensation, {int(polemap.disagreement(True).sum())} with; sampled, unstable on "
        f"{100 * np.mean(rates[False] > polemap.tolerance):.0f} % of the map without "
        f"compensation and {100 * np.mean(rates[True] > polemap.tolerance):.0f} % with. "
        f"Bottom: delay margins of the platform's command on the {result.platform} "
        "(frequency-domain crossing; dark red: unstable without delay, grey: no delay "
        f"destabilizes). Unstable without delay on {100 * np.mean(delay[False] == 0):.0f} % of "
        f"the map without compensation, {100 * np.mean(delay[True] == 0):.0f} % with. At "
        f"Table 3 the margin is {_seconds(result.table3_margins[True])} with compensation and "
        f"{_seconds(result.table3_margins[False])} without; the platform's own Pade delay "
        f"gives, with compensation, {bounds}. The star: the lightest admittance "
        f"that keeps {result.target:g} s and is stable at 1 kHz: {recommended}."
    )


def sampled_margins_entries(manifest: Reproduction, out_dir: Path) -> list[Entry]:
    """The section's two figures and claims, one page entry."""
    from wbimp_drake.output.files import make_directory, write_atomically
    from wbimp_drake.output.margin_plots import plot_margin_maps
    from wbimp_drake.output.plots import plot_polemap

    result = sampled_margins_study(manifest)
    folder = make_directory(out_dir / "sampled_margins")
    markers = {"Table 3": result.table3}
    if result.recommendation.found():
        markers["recommended"] = (result.recommendation.m_adm, result.recommendation.d_adm)
    polemap_png, margins_png = folder / "polemap_sampled.png", folder / "delay_margins.png"
    write_atomically(polemap_png, lambda tmp: plot_polemap(
        result.polemap, tmp, title="Justin, sampled at 1 kHz", markers={"Table 3": result.table3}))
    write_atomically(margins_png, lambda tmp: plot_margin_maps(
        result.maps, tmp, title=f"Justin's delay margins, {result.platform}", markers=markers,
        target=result.target))
    return [Entry(
        section=SECTION, caption=_caption(result),
        figures=[str(path.relative_to(out_dir)) for path in (polemap_png, margins_png)],
        claims=[claim(result) for claim in CLAIMS],
    )]
