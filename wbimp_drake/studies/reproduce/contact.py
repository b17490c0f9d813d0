"""Beyond the paper: the 3-DOF robot pressing on a wall, its contact stability maps and
three contact simulations that check them (docs/contact.md, sections 3-4).

The robot (K = 1 N/m) presses 0.1 m deep on a wall of stiffness k (d = 1 N s/m), its
reaction fed to the admittance (rest_state: reaction). The maps give the largest real
part over (k, m_adm) and (k, d_adm), with and without compensation, continuous and
sampled at 1 kHz, on a coarse grid. Three kicked runs from the rest state in contact
(analysis/contact_maps.py ``contact_run``) check the maps' verdicts: one sampled where
the sampled and continuous verdicts differ, one continuous unstable, one stable.
A short variant of the wiping run (diagrams/justin_window.yaml over a 1.6 m x 0.55 m
pane in two lanes) checks that the force stays in its band and the pane is wiped.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Protocol

import numpy as np

from wbimp_drake.analysis.contact_maps import ContactMaps, ContactRun
from wbimp_drake.scenario.schema import Scenario
from wbimp_drake.studies.reproduce.claims import IMPLEMENTATION, Claim
from wbimp_drake.studies.reproduce.page import Entry

SECTION = "Beyond the paper: stability in contact (the 3-DOF robot on a wall)"


@dataclasses.dataclass(frozen=True)
class ContactCheck:
    """One kicked run: wall stiffness (N/m), m_adm (kg), d_adm (kg/s), compensation,
    the control period (s, 0 for continuous), and how long it runs (s)."""

    stiffness: float
    m_adm: float
    d_adm: float
    compensation: bool
    period: float
    duration: float


@dataclasses.dataclass(frozen=True)
class ContactStudy:
    """What the section runs."""

    stiffness: tuple = (1.0, 10.0, 100.0, 1e3, 1e4)  # N/m
    m_adm: tuple = (0.01, 0.1, 1.0, 10.0)  # kg, at d_adm = 1
    d_adm: tuple = (0.01, 0.1, 1.0, 10.0)  # kg/s, at m_adm = 1
    period: float = 1e-3  # s, the sampled maps' control period
    wall_depth: float = 0.1  # m: the desired TCP behind the wall
    wall_damping: float = 1.0  # N s/m
    checks: tuple = (
        ContactCheck(1e4, 0.01, 0.1, True, 1e-3, 0.2),  # sampled unstable, continuous stable
        ContactCheck(100.0, 0.01, 0.1, False, 0.0, 5.0),  # continuous, unstable
        ContactCheck(10.0, 1.0, 0.1, True, 0.0, 5.0),  # continuous, stable
    )
    # A run's fitted rate agrees with the map's within this share of it (plus 0.1 1/s).
    rate_tolerance: float = 0.2
    # The wiping run's short variant: justin_window.yaml over a lower pane, two lanes.
    wiping_scenario: str = "justin_window.yaml"
    wiping_overrides: tuple = ("environment.surface.size=[1.6, 0.55]", "environment.wiping.lanes=2",
                               "environment.wiping.speed=0.5", "simulation.duration=8.0")
    wiping_share: float = 0.95  # of the time in the force band, of the pane wiped


class Reproduction(Protocol):
    """What the section reads of the reproduction's Manifest (manifest.py imports this
    module)."""

    contact: ContactStudy


@dataclasses.dataclass
class CheckResult:
    """A check, its run (with the rate its linearization predicts) and the continuous
    loop's rate at the same point (1/s)."""

    check: ContactCheck
    run: ContactRun
    continuous: float


@dataclasses.dataclass
class ContactResult:
    """What the section found."""

    study: ContactStudy
    maps: ContactMaps
    checks: list[CheckResult]

    def unstable_share(self, compensation: bool, sampled: bool) -> float:
        """The share of unstable points over both maps (m_adm and d_adm axes)."""
        values = np.concatenate([self.maps.maps[(axis, compensation, sampled)].ravel()
                                 for axis in ("m_adm", "d_adm")])
        return float(np.mean(values > 0))


def wall_scenario(study: ContactStudy, stiffness: float, m_adm: float = 1.0, d_adm: float = 1.0,
                  compensation: bool = True) -> Scenario:
    """The 3-DOF robot (preset) pressing ``study.wall_depth`` deep on a wall."""
    from wbimp_drake.environment.config import SurfaceConfig

    scenario = Scenario()
    scenario.admittance.mass, scenario.admittance.damping = [m_adm], [d_adm]
    scenario.impedance.compensation = compensation
    scenario.environment.surface = SurfaceConfig(point=[1.0 - study.wall_depth, 0.0, 0.0], normal=[1.0, 0.0, 0.0],
                                                 stiffness=stiffness, damping=study.wall_damping)
    return scenario.validate()


def contact_study(study: ContactStudy) -> ContactResult:
    """The maps and the checks' runs."""
    from wbimp_drake.analysis.contact_maps import compute_contact_maps, contact_run
    from wbimp_drake.analysis.admittance_sweep import AdmittanceSweep

    maps = compute_contact_maps(wall_scenario(study, study.stiffness[0]), np.array(study.stiffness),
                                np.array(study.m_adm), np.array(study.d_adm), period=study.period)
    checks = []
    for check in study.checks:
        scenario = wall_scenario(study, check.stiffness, check.m_adm, check.d_adm, check.compensation)
        sampled = check.period > 0
        run = contact_run(scenario, period=check.period, duration=check.duration,
                          window=0.005 if sampled else 0.5, log_period=5e-4 if sampled else 0.005)
        sweep = AdmittanceSweep(scenario)
        reduced = sweep.pole_filter.reduce(sweep.linearize_at(check.m_adm, check.d_adm, check.compensation))
        checks.append(CheckResult(check=check, run=run, continuous=float(np.linalg.eigvals(reduced).real.max())))
    return ContactResult(study=study, maps=maps, checks=checks)


# --- claims ------------------------------------------------------------------------------


def _claim(**fields: float | str | bool | None) -> Claim:
    return Claim(**fields)


def _agrees(found: CheckResult, tolerance: float) -> bool:
    """The run's rate has the map's sign and lies within 0.1 1/s + tolerance of it."""
    rate, predicted = found.run.decay.growth_rate, found.run.predicted
    return bool(np.sign(rate) == np.sign(predicted) and abs(rate - predicted) <= 0.1 + tolerance * abs(predicted))


def maps_confirmed_by_runs(result: ContactResult) -> Claim:
    """Each check's kicked run grows or decays at the rate its linearization predicts."""
    agreeing = sum(_agrees(found, result.study.rate_tolerance) for found in result.checks)
    return _claim(
        name="contact_maps_confirmed_by_runs",
        text=f"3-DOF robot on a wall: the contact map's verdict (sign and rate within 0.1 1/s + "
             f"{100 * result.study.rate_tolerance:g} %) holds in each of {len(result.checks)} kicked "
             "contact simulations, one where the sampled and the continuous verdicts differ "
             "(beyond the paper)",
        holds=agreeing == len(result.checks) and differing_point(result),
        kind=IMPLEMENTATION, ours=float(agreeing), bound=float(len(result.checks) - 1), sense="above",
        unit="runs")


def differing_point(result: ContactResult) -> bool:
    """The first check is a point where the sampled loop is unstable and the continuous
    one stable (by their linearizations)."""
    first = result.checks[0]
    return bool(first.check.period > 0 and first.run.predicted > 0 > first.continuous)


def compensation_destabilizes_sampled_contact(result: ContactResult) -> Claim:
    """Sampled at 1 kHz, the compensation makes part of the map unstable (through
    M_qr rdd_des, which carries the fed-back reaction F / m_adm); without it none."""
    on, off = result.unstable_share(True, True), result.unstable_share(False, True)
    return _claim(
        name="contact_compensation_effect_sampled",
        text=f"3-DOF robot on a wall, sampled at {1e-3 / result.study.period:g} kHz: the share of the "
             f"contact maps that is unstable with compensation ({100 * on:.1f} %) exceeds the share "
             f"without ({100 * off:.1f} %); continuous, {100 * result.unstable_share(True, False):.1f} % "
             f"and {100 * result.unstable_share(False, False):.1f} % (beyond the paper)",
        holds=on > off, kind=IMPLEMENTATION, ours=on - off, bound=0.0, sense="above",
        unit="share of the map")


CLAIMS = (maps_confirmed_by_runs, compensation_destabilizes_sampled_contact)


def force_in_band(summary: dict[str, float], share: float) -> Claim:
    """The wiping run's contact force lies in environment.force_band for ``share`` of
    the time after the first contact."""
    found = summary.get("force_in_band_share", 0.0)
    return _claim(
        name="wiping_force_in_band",
        text=f"Rollin' Justin wiping a pane wider than its reach: the contact force within its band "
             f"for at least {100 * share:g} % of the time (beyond the paper)",
        holds=found >= share, kind=IMPLEMENTATION, ours=found, bound=share, sense="above",
        unit="share")


def pane_wiped(summary: dict[str, float], share: float) -> Claim:
    """The wiping run wipes ``share`` of the pane (the wiper's radius about the TCP's
    path in contact)."""
    found = summary.get("pane_wiped_share", 0.0)
    return _claim(
        name="wiping_pane_wiped",
        text=f"Rollin' Justin wiping a pane wider than its reach: at least {100 * share:g} % of the "
             "pane wiped, planned in the TCP's Cartesian space only (beyond the paper)",
        holds=found >= share, kind=IMPLEMENTATION, ours=found, bound=share, sense="above",
        unit="share")


# --- the page ----------------------------------------------------------------------------


def caption(result: ContactResult) -> str:
    """The section's caption: the maps' shares and the checks' rates."""
    rows = [f"k = {found.check.stiffness:g} N/m, m_adm = {found.check.m_adm:g}, d_adm = {found.check.d_adm:g}, "
            f"{'with' if found.check.compensation else 'without'} compensation, "
            f"{'sampled' if found.check.period > 0 else 'continuous'}: map {found.run.predicted:+.3g} 1/s, "
            f"run {found.run.decay.growth_rate:+.3g} 1/s" for found in result.checks]
    return ("The 3-DOF robot presses 0.1 m deep on a wall; the reaction is fed to the admittance. "
            "Largest real part over (wall stiffness, m_adm) and (wall stiffness, d_adm), continuous in "
            "colour, the sampled (1 kHz) zero contour dashed. Kicked runs: " + "; ".join(rows) + ".")


def wiping_entries(manifest: Reproduction, out_dir: Path) -> list[Entry]:
    """The wiping run's short variant: its TCP and base figures and its two claims."""
    from wbimp_drake.scenario.overrides import apply_overrides
    from wbimp_drake.studies.reproduce.shipped import scenario_file
    from wbimp_drake.studies.whole_body_run import run_scenario

    study = manifest.contact
    scenario = apply_overrides(scenario_file(study.wiping_scenario), list(study.wiping_overrides))
    summary = run_scenario(scenario, out_dir / "contact" / "wiping", html=False, show_progress=False).summary
    text = ("Rollin' Justin wipes a 1.6 m x 0.55 m pane in two lanes (justin_window.yaml, "
            f"{', '.join(study.wiping_overrides)}): contact force {summary['contact_force_min']:.3g}-"
            f"{summary['contact_force_max']:.3g} N, pane wiped {100 * summary['pane_wiped_share']:.1f} %, "
            f"contact lost {summary['contact_loss_time']:.3g} s, base path {summary['base_path_length']:.2f} m, "
            f"TCP error along the surface up to {1000 * summary['tcp_error_along_surface_max']:.1f} mm.")
    figures = [f"contact/wiping/{name}" for name in ("tcp.png", "base.png")]
    return [Entry(section=SECTION, caption=text, figures=figures,
                  claims=[force_in_band(summary, study.wiping_share), pane_wiped(summary, study.wiping_share)])]


def contact_entries(manifest: Reproduction, out_dir: Path) -> list[Entry]:
    """The section's figure and claims, one page entry."""
    from wbimp_drake.analysis.contact_maps import save_contact_maps

    result = contact_study(manifest.contact)
    _, png = save_contact_maps(result.maps, out_dir / "contact", title="3-DOF robot on a wall")
    return [Entry(section=SECTION, caption=caption(result), figures=[str(png.relative_to(out_dir))],
                  claims=[claim(result) for claim in CLAIMS])]
