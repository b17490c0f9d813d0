"""Beyond the paper: D_x over the whole body (impedance.damping_design), against the paper's.

The paper applies the double diagonalization's D_x through the upper body's joints
only (D_qq = J_q^T D_x J_q of eq. (22)) and damps the base by D_adm, so at Table 3's
admittance Justin's TCP modes get far less than the design's xi. The "whole_body"
design applies J^T D_x J over (r, q), its base rows through tau_virt
(control/damping.py; docs/architecture.md, section 7). This section compares the two
on Justin at Table 3's gains:

- **TCP modes**: the pairs that carry most of their kinetic energy at the TCP
  (analysis/modes.py) at Table 3's admittance, with compensation, and the least
  damped one's zeta against xi.
- **Pole maps**: the compensated and uncompensated maps of both designs on a coarse
  grid (``grid_points`` per axis) of justin.yaml's range.
- **E1**: the 0.3 m trajectory with compensation, both designs, and the TCP error
  after the trajectory (its RMS), which the oscillation of the TCP modes sets.
"""

from __future__ import annotations

import copy
import dataclasses
from pathlib import Path
from typing import Protocol

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure

from wbimp_drake.analysis.modes import Mode, tcp_modes
from wbimp_drake.analysis.polemap import PoleMap
from wbimp_drake.scenario.schema import Scenario
from wbimp_drake.studies.reproduce.claims import IMPLEMENTATION, REGRESSION, Claim
from wbimp_drake.studies.reproduce.experiments import run_metrics
from wbimp_drake.studies.reproduce.page import Entry

SECTION = "Beyond the paper: the double diagonalization's D_x over the whole body"
DESIGNS = ("paper", "whole_body")


@dataclasses.dataclass(frozen=True)
class DampingDesignStudy:
    """What the section runs."""

    scenario: str = "justin.yaml"
    e1_scenario: str = "justin_e1.yaml"
    grid_points: int = 11  # per axis, over the scenario's grid range
    quick_grid_points: int = 5
    e1_after: float = 2.0  # s simulated after E1's trajectory
    # The least damped TCP mode of the whole-body design lies within xi +/- this: the
    # design sets D_x for xi exactly; D_adm and the joint damping add to it.
    zeta_tolerance: float = 0.15


class Reproduction(Protocol):
    """What the section reads of the reproduction's Manifest (manifest.py imports this
    module)."""

    damping_design: DampingDesignStudy
    quick: bool

    def sized(self, scenario: Scenario) -> Scenario: ...


@dataclasses.dataclass
class DesignResult:
    """One design's numbers."""

    modes: list[Mode]  # at Table 3's admittance, with compensation
    polemap: PoleMap | None
    e1_time: np.ndarray  # s
    e1_error: np.ndarray  # |p_WT - p_des| (m)
    e1_metrics: dict  # studies/reproduce/experiments.py's run_metrics


@dataclasses.dataclass
class DampingDesignResult:
    """What the section found, by design."""

    designs: dict[str, DesignResult]
    xi: float
    table3: tuple[float, float]  # (m_adm, d_adm) of the first base axis
    tolerance: float


def designed(scenario: Scenario, design: str) -> Scenario:
    """A copy of ``scenario`` with impedance.damping_design = ``design``."""
    scenario = copy.deepcopy(scenario)
    scenario.impedance.damping_design = design
    scenario.validate()
    return scenario


def table3_modes(scenario: Scenario) -> list[Mode]:
    """[Mode] of ``scenario``'s loop at its own admittance, with compensation."""
    from wbimp_drake.analysis.modes import sweep_modes
    from wbimp_drake.analysis.admittance_sweep import AdmittanceSweep

    sweep = AdmittanceSweep(scenario)
    return sweep_modes(sweep, float(scenario.admittance.mass[0]),
                       float(scenario.admittance.damping[0]), True)


def least_damped_tcp_mode(modes: list[Mode]) -> Mode:
    """The TCP mode (analysis/modes.py, by kinetic-energy share) of the smallest zeta."""
    return min(tcp_modes(modes), key=lambda mode: mode.zeta)


def coarse_map(scenario: Scenario, points: int) -> PoleMap:
    """``scenario``'s pole map on ``points`` per axis of its own grid range."""
    from wbimp_drake.analysis.polemap import compute_polemap

    scenario = copy.deepcopy(scenario)
    polemap = scenario.polemap
    polemap.m_adm = dataclasses.replace(polemap.m_adm, n=min(polemap.m_adm.n, points))
    polemap.d_adm = dataclasses.replace(polemap.d_adm, n=min(polemap.d_adm.n, points))
    return compute_polemap(scenario, show_progress=False)


def e1_run(scenario: Scenario, after: float) -> tuple[np.ndarray, np.ndarray, dict]:
    """(time, TCP error, run_metrics) of E1 with compensation, ``after`` s beyond its
    trajectory."""
    from wbimp_drake.analysis.energy import analyze_run
    from wbimp_drake.loop.simulation import simulate

    scenario = copy.deepcopy(scenario)
    motion = scenario.tcp_motion
    scenario.simulation.duration = motion.start + motion.duration + after
    log = simulate(scenario)
    analysis = analyze_run(scenario, log)
    return analysis.time, analysis.tcp_error, run_metrics(scenario, log, analysis)


def damping_design_study(manifest: Reproduction, *, maps: bool = True, e1: bool = True,
                         designs: tuple[str, ...] = DESIGNS) -> DampingDesignResult:
    """Each design's TCP modes, coarse pole map (``maps``) and E1 run (``e1``).
    ``designs``: impedance.damping_design values; the claims read "paper" and
    "whole_body" (a test passes the paper's design as both to break them)."""
    from wbimp_drake.studies.reproduce.shipped import scenario_file

    study = manifest.damping_design
    points = study.quick_grid_points if manifest.quick else study.grid_points
    base, e1_base = scenario_file(study.scenario), manifest.sized(scenario_file(study.e1_scenario))
    found = {}
    for label, design in zip(DESIGNS, designs):
        scenario = designed(base, design)
        time, error, metrics = (e1_run(designed(e1_base, design), study.e1_after) if e1
                                else (np.zeros(0), np.zeros(0), {}))
        found[label] = DesignResult(modes=table3_modes(scenario),
                                    polemap=coarse_map(scenario, points) if maps else None,
                                    e1_time=time, e1_error=error, e1_metrics=metrics)
    return DampingDesignResult(
        designs=found, xi=float(base.impedance.damping_ratio),
        table3=(float(base.admittance.mass[0]), float(base.admittance.damping[0])),
        tolerance=study.zeta_tolerance)


# --- claims ------------------------------------------------------------------------


def _claim(**fields: float | str | bool | None) -> Claim:
    return Claim(**fields)


def whole_body_tcp_modes_at_design(result: DampingDesignResult) -> Claim:
    """With the whole-body design the least damped TCP mode has zeta within xi +/- tol."""
    mode = least_damped_tcp_mode(result.designs["whole_body"].modes)
    return _claim(
        name="whole_body_damping_tcp_modes_at_design",
        text=f"whole-body damping design, Table 3 with compensation: the least damped TCP "
             f"mode ({_pole(mode.pole)}) has zeta within the design's xi = {result.xi:g} "
             f"+/- {result.tolerance:g} (beyond the paper)",
        holds=abs(mode.zeta - result.xi) <= result.tolerance, kind=IMPLEMENTATION,
        paper=result.xi, ours=mode.zeta, tolerance=result.tolerance, unit="damping ratio")


def paper_tcp_modes_below_design(result: DampingDesignResult) -> Claim:
    """Regression: with the paper's design the least damped TCP mode is far below xi."""
    mode = least_damped_tcp_mode(result.designs["paper"].modes)
    bound = result.xi - result.tolerance
    return _claim(
        name="paper_damping_tcp_modes_below_design",
        text=f"the paper's damping design, Table 3 with compensation: the least damped TCP "
             f"mode ({_pole(mode.pole)}) has zeta below xi - {result.tolerance:g} "
             "(regression check)",
        holds=mode.zeta < bound, kind=REGRESSION, ours=mode.zeta, bound=bound, sense="below",
        unit="damping ratio")


def whole_body_map_stable_with_compensation(result: DampingDesignResult) -> Claim:
    """With the whole-body design the compensation keeps the whole coarse map stable."""
    polemap = result.designs["whole_body"].polemap
    worst = float(np.nanmax(polemap.max_real(True)))
    unresolved = polemap.unresolved_count(True)
    return _claim(
        name="whole_body_damping_map_stable_with_compensation",
        text=f"whole-body damping design: with compensation every point of the "
             f"{polemap.m_adm.size} x {polemap.d_adm.size} map is stable (largest real part; "
             f"{unresolved} unresolved points) (beyond the paper)",
        holds=worst < 0 and unresolved == 0, kind=IMPLEMENTATION, ours=worst, bound=0.0,
        sense="below", unit="1/s")


def whole_body_e1_oscillation(result: DampingDesignResult) -> Claim:
    """E1 with compensation: the TCP error after the trajectory (RMS) is smaller with
    the whole-body design than with the paper's."""
    ratio = (result.designs["whole_body"].e1_metrics["after_rms"]
             / result.designs["paper"].e1_metrics["after_rms"])
    return _claim(
        name="whole_body_damping_e1_oscillation",
        text="E1 with compensation: the TCP error's RMS after the trajectory with the "
             "whole-body damping design over the paper's design (beyond the paper)",
        holds=ratio < 1.0, kind=IMPLEMENTATION, ours=ratio, bound=1.0, sense="below",
        unit="ratio, whole-body to paper's")


CLAIMS = (whole_body_tcp_modes_at_design, paper_tcp_modes_below_design,
          whole_body_map_stable_with_compensation, whole_body_e1_oscillation)


# --- the page --------------------------------------------------------------------------


def _pole(pole: complex) -> str:
    return f"{pole.real:.2f} +/- {abs(pole.imag):.2f}j"


def _modes_line(label: str, modes: list[Mode]) -> str:
    found = sorted(tcp_modes(modes), key=lambda mode: mode.omega)
    zetas = ", ".join(f"{mode.zeta:.2f}" for mode in found)
    return f"{label}: TCP modes' zeta {zetas} (by |s|)"


def caption(result: DampingDesignResult) -> str:
    """The section's caption, its numbers from ``result``."""
    paper, whole = result.designs["paper"], result.designs["whole_body"]
    lines = [_modes_line("paper's design", paper.modes), _modes_line("whole-body design", whole.modes)]
    text = (
        "Left: the poles of Justin's loop at Table 3's admittance with compensation, for the "
        "paper's damping design (D_x through the upper body's joints only, the base damped by "
        "D_adm) and the whole-body design (J^T D_x J over base and upper body, its base rows "
        f"in tau_virt); filled: TCP modes (analysis/modes.py); dashed: zeta = xi = {result.xi:g}. "
        + "; ".join(lines) + ". The whole-body design lifts the least damped TCP mode from "
        f"zeta {least_damped_tcp_mode(paper.modes).zeta:.2f} to "
        f"{least_damped_tcp_mode(whole.modes).zeta:.2f}; D_adm and the joint damping, which "
        "are not projected into the null space, damp the TCP beyond D_x, so its modes lie "
        "at or above xi rather than on it.")
    if paper.polemap is not None:
        text += (" Middle: the largest real part of the compensated map of each design "
                 f"({whole.polemap.m_adm.size} x {whole.polemap.d_adm.size} points); largest "
                 f"over the map {np.nanmax(paper.polemap.max_real(True)):.3f} 1/s (paper's) "
                 f"and {np.nanmax(whole.polemap.max_real(True)):.3f} 1/s (whole-body); "
                 "without compensation the unstable share is "
                 f"{100 * paper.polemap.unstable_share(False):.0f} % and "
                 f"{100 * whole.polemap.unstable_share(False):.0f} %.")
    if paper.e1_metrics:
        p, w = paper.e1_metrics, whole.e1_metrics
        text += (" Right: E1 with compensation. After the trajectory the TCP error's RMS is "
                 f"{1e3 * p['after_rms']:.2f} mm (paper's) and {1e3 * w['after_rms']:.2f} mm "
                 "(whole-body); during it the whole-body design lags more (largest error "
                 f"{1e3 * p['tcp_error_max']:.1f} against {1e3 * w['tcp_error_max']:.1f} mm): "
                 "it damps the TCP's velocity itself, and tcp_des carries no desired velocity "
                 f"to damp against. At the end (t = {paper.e1_time[-1]:.1f} s) the error is "
                 f"{1e3 * paper.e1_error[-1]:.2f} mm (paper's) and {1e3 * whole.e1_error[-1]:.2f} "
                 "mm (whole-body): it rings less but creeps back over the last fraction of a "
                 "millimetre more slowly.")
    return text


def _plot(result: DampingDesignResult, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    with_maps = result.designs["paper"].polemap is not None
    with_e1 = bool(result.designs["paper"].e1_metrics)
    count = 1 + 2 * with_maps + with_e1
    figure, axes = plt.subplots(1, count, figsize=(4.6 * count, 4.2), layout="constrained")
    axes = np.atleast_1d(axes)
    _plot_poles(axes[0], result)
    if with_maps:
        _plot_maps(figure, axes[1:3], result)
    if with_e1:
        e1 = axes[-1]
        for label, found in result.designs.items():
            e1.plot(found.e1_time, 1e3 * found.e1_error, label=label)
        # Linear below 1 mm, so the ringing after the trajectory shows beside its lag.
        e1.set_yscale("symlog", linthresh=1.0)
        e1.set_xlabel("t (s)")
        e1.set_ylabel("TCP error (mm)")
        e1.set_title("E1, with compensation", fontsize=9)
        e1.legend(fontsize=8)
    figure.savefig(path, dpi=100)
    plt.close(figure)


def _plot_poles(axis: Axes, result: DampingDesignResult) -> None:
    reach = 1.0
    for (label, found), colour in zip(result.designs.items(), ("tab:red", "tab:blue")):
        modes = [mode for mode in found.modes if mode.pole.imag > 0]
        tcp = set(id(mode) for mode in tcp_modes(found.modes))
        for mode in modes:
            axis.plot(mode.pole.real, mode.pole.imag, "o", color=colour,
                      fillstyle="full" if id(mode) in tcp else "none")
        axis.plot([], [], "o", color=colour, label=label)
        reach = max(reach, *(abs(mode.pole) for mode in modes if id(mode) in tcp))
    radius = np.linspace(0.0, reach, 2)
    axis.plot(-result.xi * radius, np.sqrt(1 - result.xi * result.xi) * radius, "k--", lw=0.8)
    axis.set_xlim(-1.1 * reach, 1.0)
    axis.set_xlabel("Re s (1/s)")
    axis.set_ylabel("Im s (rad/s)")
    axis.set_title("Table 3, with compensation", fontsize=9)
    axis.legend(fontsize=8)


def _plot_maps(figure: Figure, axes: np.ndarray, result: DampingDesignResult) -> None:
    from matplotlib.colors import TwoSlopeNorm

    values = [found.polemap.max_real(True) for found in result.designs.values()]
    low = min(float(np.nanmin(v)) for v in values)
    norm = TwoSlopeNorm(vcenter=0.0, vmin=min(low, -1e-3), vmax=max(1e-3, -0.1 * low))
    for axis, (label, found), shown in zip(axes, result.designs.items(), values):
        polemap = found.polemap
        mesh = axis.pcolormesh(polemap.d_adm, polemap.m_adm, shown, norm=norm, cmap="RdBu_r",
                               shading="nearest")
        axis.set_xscale("log")
        axis.set_yscale("log")
        axis.plot(result.table3[1], result.table3[0], "k*")
        axis.set_xlabel("D_adm (kg/s)")
        axis.set_ylabel("M_adm (kg)")
        axis.set_title(f"{label}: max Re s, with compensation", fontsize=9)
    figure.colorbar(mesh, ax=list(axes), label="max Re s (1/s)")


def damping_design_entries(manifest: Reproduction, out_dir: Path) -> list[Entry]:
    """The section's figure and claims, one page entry."""
    from wbimp_drake.output.files import make_directory, write_atomically

    result = damping_design_study(manifest)
    target = make_directory(out_dir / "damping_design") / "damping_design.png"
    write_atomically(target, lambda tmp: _plot(result, tmp))
    return [Entry(section=SECTION, caption=caption(result),
                  figures=[str(target.relative_to(out_dir))],
                  claims=[claim(result) for claim in CLAIMS])]
