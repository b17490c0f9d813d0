"""Sect. 4.2 in the loop: the storage balance (25) on Justin, and the TCP modes' damping.

- **The balance (25).** Justin with the null-space tasks off (case (ii) of Sect.
  4.2.2: damping only in the null space), a fixed x_des, pushed at the TCP, on the
  continuous loop of the proof (no sampling, RK3 with error control). Along the run
  V(t) - V(0) = integral of (yd^T tau_ext - yd^T Dbar yd) dt, with V of eq. (24)
  (analysis/energy.py): the push's power enters through the upper body (the
  platform rejects tau_r^ext) or, with the momentum observer, also through the
  admittance, which receives its estimate (studies/reproduce/observers.py's
  storage_balance). The claim: the largest |residual| stays below
  ``balance_tolerance`` of the largest V, with and without the observer; without
  the compensation (17) the balance does not hold (the paper: "it would not be
  possible to conclude any stability properties from (25)").
- **The TCP modes** of Justin's loop at Table 3's admittance (analysis/modes.py):
  the pairs that carry most of their kinetic energy at the TCP, checked by scaling
  K, and their damping ratio against the design's xi.
"""

from __future__ import annotations

import dataclasses
import typing
from pathlib import Path

import numpy as np

from wbimp_drake.analysis.modes import Mode, tcp_modes
from wbimp_drake.scenario.schema import Scenario
from wbimp_drake.studies.reproduce.claims import IMPLEMENTATION, PAPER, Claim
from wbimp_drake.studies.reproduce.page import Entry
from wbimp_drake.studies.reproduce.shipped import scenario_file

SECTION = "Sect. 4.2 in the loop: the storage balance (25) and the TCP modes' damping"
QUOTE = "Sect. 4.2, eq. (25)"


@dataclasses.dataclass(frozen=True)
class Passivity:
    """What the section runs."""

    scenario: str = "justin.yaml"
    push: tuple = (20.0, 0.0, 0.0)  # N at the TCP, world frame
    push_start: float = 0.05  # s
    push_duration: float = 0.4  # s, ramps included
    push_ramp: float = 0.1  # s
    duration: float = 1.0  # s
    # Of RK3's error control: the shares below agree to 0.001 % from 1e-7 to 1e-4 (the
    # log's 5 ms trapezoid dominates the residual); 1e-4 costs a fifth of 1e-7's CPU.
    accuracy: float = 1e-4
    observer_gain: float = 20.0  # 1/s, K_o of the run with the momentum observer
    # Of the largest V: the residual is the log's trapezoidal integration (5 ms) and
    # the integrator's error; 0.25-0.4 % measured.
    balance_tolerance: float = 0.01
    # Without compensation the residual exceeds this share of the largest V.
    broken_share: float = 0.1


class Reproduction(typing.Protocol):
    """What the section reads of the reproduction's Manifest (manifest.py imports this
    module)."""

    passivity: Passivity


RUNS = {"without observer": (0.0, True), "with observer": (None, True),
        "without compensation": (0.0, False)}


def balance_scenario(study: Passivity, observer_gain: float, compensation: bool) -> Scenario:
    """Justin as the section runs it (see the module docstring)."""
    from wbimp_drake.control.impedance_config import NullspaceConfig

    scenario = scenario_file(study.scenario)
    scenario.impedance.nullspace = NullspaceConfig()
    scenario.impedance.compensation = compensation
    scenario.momentum_observer.gain = observer_gain
    push = scenario.push
    push.force, push.start = list(study.push), study.push_start
    push.duration, push.ramp = study.push_duration, study.push_ramp
    simulation = scenario.simulation
    simulation.control_period = 0.0
    simulation.simulator.integration_scheme = "runge_kutta3"
    simulation.simulator.accuracy = study.accuracy
    simulation.duration = study.duration
    scenario.validate()
    return scenario


@dataclasses.dataclass
class Balance:
    """The balance (25) along one run."""

    time: np.ndarray
    residual: np.ndarray  # V - V(0) - supplied (J)
    storage: np.ndarray  # V (J)

    @property
    def share(self) -> float:
        """The largest |residual| over the largest V."""
        return float(np.abs(self.residual).max() / self.storage.max())


def balance_run(scenario: Scenario) -> Balance:
    """The Balance of ``scenario``'s run (on the Drake loop, which the observer needs)."""
    from wbimp_drake.analysis.energy import analyze_run
    from wbimp_drake.studies.reproduce.observers import base_push_run, storage_balance

    run = base_push_run(scenario)
    residual, _ = storage_balance(scenario, run)
    return Balance(time=run.log.time, residual=residual, storage=analyze_run(scenario, run.log).storage)


@dataclasses.dataclass
class PassivityResult:
    """What the section found."""

    balances: dict[str, Balance]  # {RUNS key: Balance}
    modes: dict[bool, list[Mode]]  # {compensation: modes at Table 3, with stiffness exponents}
    xi: float  # the design's damping ratio


def table3_modes(study: Passivity) -> tuple[dict[bool, list[Mode]], float]:
    """({compensation: [analysis.modes.Mode] with stiffness exponents}, xi) of the
    study's scenario at its own (Table 3's) admittance."""
    from wbimp_drake.analysis.modes import with_stiffness_exponents
    from wbimp_drake.analysis.admittance_sweep import AdmittanceSweep

    scenario = scenario_file(study.scenario)
    sweep = AdmittanceSweep(scenario)
    m_adm, d_adm = float(scenario.admittance.mass[0]), float(scenario.admittance.damping[0])
    modes = {compensation: with_stiffness_exponents(sweep, m_adm, d_adm, compensation)
             for compensation in (True, False)}
    return modes, float(scenario.impedance.damping_ratio)


def passivity_study(manifest: Reproduction) -> PassivityResult:
    study = manifest.passivity
    balances = {}
    for name, (gain, compensation) in RUNS.items():
        scenario = balance_scenario(study, study.observer_gain if gain is None else gain, compensation)
        balances[name] = balance_run(scenario)
    modes, xi = table3_modes(study)
    return PassivityResult(balances=balances, modes=modes, xi=xi)


def _claim(**fields):
    return Claim(**fields)


def balance_holds(result: PassivityResult, name: str, study: Passivity, kind: str) -> Claim:
    share = result.balances[name].share
    return _claim(
        name=f"storage_balance_{name.replace(' ', '_')}",
        text=f"pushed at the TCP {name}, null-space tasks off, fixed x_des: V(t) - V(0) equals "
             "the supplied minus the dissipated energy (25), to the stated share of the largest V",
        holds=share < study.balance_tolerance, kind=kind, quote=QUOTE if kind == "paper" else None,
        ours=100 * share, bound=100 * study.balance_tolerance, sense="below", unit="%")


def balance_breaks_without_compensation(result: PassivityResult, study: Passivity) -> Claim:
    share = result.balances["without compensation"].share
    return _claim(
        name="storage_balance_breaks_without_compensation",
        text="the same push without the compensation (17): the balance (25) does not hold",
        holds=share > study.broken_share, quote="Sect. 4.2, after eq. (25)",
        ours=100 * share, bound=100 * study.broken_share, sense="above", unit="%")


def tcp_modes_below_design(result: PassivityResult) -> Claim:
    """Regression: the slowest TCP pair with compensation is damped below the design's xi."""
    slowest = tcp_modes(result.modes[True])[0]
    return _claim(
        name="tcp_modes_damped_below_design",
        text=f"Table 3 with compensation: the slowest TCP pair ({_pole(slowest.pole)}) is damped "
             f"below the design's xi = {result.xi:g} (regression check)",
        holds=slowest.zeta < result.xi, kind="regression", ours=slowest.zeta,
        bound=result.xi, sense="below", unit="damping ratio")


def claims(result: PassivityResult, study: Passivity) -> list[Claim]:
    return [balance_holds(result, "without observer", study, PAPER),
            balance_holds(result, "with observer", study, IMPLEMENTATION),
            balance_breaks_without_compensation(result, study),
            tcp_modes_below_design(result)]


def _pole(pole):
    return f"{pole.real:.2f} +/- {abs(pole.imag):.2f}j"


def modes_text(modes: dict[bool, list[Mode]], xi: float) -> str:
    """The TCP modes with and without compensation in words (``modes``, ``xi``: what
    table3_modes returns), for the caption and the reproduction's deviations."""
    found = tcp_modes(modes[True])
    pairs = ", ".join(f"{_pole(m.pole)} (zeta {m.zeta:.2f})" for m in found)
    slowest = found[0]
    posture = max((m for m in modes[True] if m.pole.imag > 0 and not m.moves_tcp),
                  key=lambda m: m.pole.real)
    off = tcp_modes(modes[False], by="stiffness")[0]
    exponents = [m.stiffness_exponent for m in found]
    return (
        f"At Table 3's admittance with compensation the pairs that carry most of their kinetic "
        f"energy at the TCP are {pairs}; each moves with the TCP stiffness (|s| as K^e, e "
        f"{min(exponents):.2f}-{max(exponents):.2f}). The slowest, "
        f"{_pole(slowest.pole)}, has zeta {slowest.zeta:.2f} against the design's xi = "
        f"{xi:g}. D_x is designed for xi with the whole-body task inertia (the base through "
        "M_adm), but the loop applies it through the upper body's joints only (D_qq of eq. "
        "(22)) and damps the base by D_adm, so the design's xi is not what the TCP's modes "
        "get (impedance.damping_design: whole_body applies D_x to the base too, compared "
        f"beyond the paper). The least damped pair, {_pole(posture.pole)} (zeta {posture.zeta:.2f}), "
        f"is the torso's null-space posture mode (TCP share {posture.tcp_share:.2f}, exponent "
        f"{posture.stiffness_exponent:.2f}), set by our torso gains. Without compensation the "
        f"slowest pair the TCP stiffness moves is {_pole(off.pole)}, zeta {off.zeta:.3f} (TCP "
        f"share {off.tcp_share:.2f}: the base and the null space carry most of its energy)."
    )


def _plot(result, path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    figure, (balance, poles) = plt.subplots(1, 2, figsize=(13, 4.8))
    for name, run in result.balances.items():
        balance.plot(run.time, 100 * run.residual / run.storage.max(), label=name)
    balance.set_yscale("symlog", linthresh=0.1)
    balance.set_xlabel("t (s)")
    balance.set_ylabel("V - V(0) - supplied, % of max V")
    balance.legend(fontsize=8)
    for compensation, marker in ((True, "o"), (False, "x")):
        modes = [m for m in result.modes[compensation] if m.pole.imag >= 0]
        shown = poles.scatter([m.pole.real for m in modes], [m.pole.imag for m in modes],
                              c=[m.tcp_share for m in modes], cmap="viridis", vmin=0, vmax=1,
                              marker=marker, label="with compensation" if compensation else "without")
    reach = max(abs(m.pole) for m in result.modes[True] if m.pole.imag > 0)
    radius = np.linspace(0, reach, 2)
    poles.plot(-result.xi * radius, np.sqrt(1 - result.xi * result.xi) * radius, "k--", lw=0.8,
               label=f"zeta = {result.xi:g} (design)")
    poles.set_xlim(-1.2 * reach, 1.0)
    poles.set_xlabel("Re s (1/s)")
    poles.set_ylabel("Im s (rad/s)")
    poles.legend(fontsize=8)
    figure.colorbar(shown, ax=poles, label="TCP share of the mode's kinetic energy")
    figure.tight_layout()
    figure.savefig(path, dpi=110)
    plt.close(figure)


def _caption(result, study):
    shares = {name: 100 * balance.share for name, balance in result.balances.items()}
    return (
        f"Left: the storage balance (25) on Justin pushed at the TCP ({study.push[0]:g} N for "
        f"{study.push_duration:g} s), null-space tasks off, fixed x_des, continuous loop: the "
        f"largest |V - V(0) - supplied| is {shares['without observer']:.2f} % of the largest V "
        f"without the momentum observer and {shares['with observer']:.2f} % with it "
        f"(K_o = {study.observer_gain:g} 1/s, its estimate's power included); without "
        f"compensation {shares['without compensation']:.0f} %. Right: the poles of Justin's "
        "loop at Table 3's admittance, coloured by the share of each mode's kinetic energy at "
        "the TCP (analysis/modes.py). " + modes_text(result.modes, result.xi)
    )


def passivity_entries(manifest: Reproduction, out_dir: Path) -> list[Entry]:
    """The section's figure and claims, one page entry."""
    from wbimp_drake.output.files import make_directory, write_atomically

    result = passivity_study(manifest)
    target = out_dir / "passivity" / "passivity.png"
    make_directory(target.parent)
    write_atomically(target, lambda tmp: _plot(result, tmp))
    return [Entry(section=SECTION, caption=_caption(result, manifest.passivity),
                  figures=[str(target.relative_to(out_dir))], claims=claims(result, manifest.passivity))]
