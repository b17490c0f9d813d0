"""Beyond the paper: a disturbance observer on the platform,
and compliance to forces on the base through a momentum observer (docs/observers.md).

- **Maps** of Justin's loop on lag platforms with and without the disturbance
  observer (diagrams/sweep_justin_observer.yaml): the unstable share of each map.
- **Delay margins** at Table 3's admittance, with compensation: the first delay of
  the Pade-delay lag platform at which the loop is unstable, per observer bandwidth
  (a scan of ``delay_step`` and a bisection).
- **The base push** (diagrams/justin_base_push*.yaml): how far the base moves with
  and without the momentum observer.
"""

from __future__ import annotations

import dataclasses
import typing
from pathlib import Path

import numpy as np

from wbimp_drake.analysis.stability import UNSTABLE
from wbimp_drake.analysis.stability import PoleReport
from wbimp_drake.loop.simulation import SimulationLog
from wbimp_drake.scenario.schema import Scenario
from wbimp_drake.studies.reproduce.claims import REGRESSION, Claim
from wbimp_drake.studies.reproduce.maps import MapCache, grid_size
from wbimp_drake.studies.reproduce.page import Entry, resolution_note
from wbimp_drake.studies.reproduce.shipped import scenario_file, sweep_variants

# ({variant label: (unstable share with, without compensation)}, {variant label:
# the platform's describe()}) of observer_map_shares.
MapShares = tuple[dict[str, tuple[float, float]], dict[str, str]]

SECTION = "Beyond the paper: a disturbance observer on the platform, and forces on the base"


@dataclasses.dataclass(frozen=True)
class ObserverStudy:
    """What the section runs."""

    sweep: str = "sweep_justin_observer.yaml"
    # Per axis of Justin's grid range (the lag maps' grid: their shared maps are
    # computed once); the scenario's own 41 x 41 with manifest.full.
    grid_points: int = 21
    margin_scenario: str = "justin.yaml"
    margin_bandwidth: float = 20.0  # rad/s, the lag platform of the delay margins
    margin_observers: tuple = (0.0, 1.0, 2.0, 5.0)  # rad/s; 0: none
    # With manifest.quick: the variants the claims and the caption read, two margins.
    quick_labels: tuple = ("lag_5", "lag_5_obs_2", "lag_20_delay_0.1", "lag_20_delay_0.1_obs_2",
                           "lag_20_delay_0.2", "lag_20_delay_0.2_obs_1")
    quick_margin_observers: tuple = (0.0, 1.0)
    delay_step: float = 0.025  # s, of the scan
    delay_max: float = 0.4  # s
    bisection_steps: int = 6
    base_push: str = "justin_base_push.yaml"
    base_push_observer: str = "justin_base_push_observer.yaml"


class Reproduction(typing.Protocol):
    """What the section reads of the reproduction's Manifest (manifest.py imports this
    module)."""

    observers: ObserverStudy
    quick: bool

    def sized(self, scenario: Scenario) -> Scenario: ...

    def beyond(self, scenario: Scenario, points: int) -> Scenario: ...


@dataclasses.dataclass
class BasePushRun:
    """One base-push run: the log, the pushing force and the observer's estimate."""

    log: SimulationLog
    force: np.ndarray  # (N, 3) on the base body (N, world)
    tau_ext_r: np.ndarray  # (N, n_r) the momentum observer's estimate; zeros without one

    def base_travel(self) -> float:
        """The largest distance of the base from its start (m)."""
        return float(np.linalg.norm(self.log.q[:, :2] - self.log.q[0, :2], axis=1).max())


def base_push_run(scenario: Scenario) -> BasePushRun:
    """Simulates ``scenario`` on the Drake loop, logging the base push and the estimate.

    As ``loop.simulation.simulate`` (the base push and the observer are not on the
    fast path), without a divergence monitor: the base push runs are short and tame.
    """
    from pydrake.systems.analysis import Simulator

    from wbimp_drake.loop.simulation import SimulationLog, apply_simulator_config, build_simulation

    config = scenario.simulation
    diagram, systems, loggers, _ = build_simulation(scenario, fast=False)
    simulator = Simulator(diagram)
    context = simulator.get_mutable_context()
    systems.plant.SetPositions(systems.plant.GetMyMutableContextFromRoot(context), systems.robot.posture)
    apply_simulator_config(simulator, config.simulator, config.max_step_size())
    for hold in systems.holds:
        hold_context = hold.GetMyMutableContextFromRoot(context)
        hold.SetVectorState(hold_context, hold.get_input_port().Eval(hold_context))
    simulator.AdvanceTo(config.duration)
    logs = {name: logger.FindLog(context) for name, logger in loggers.items()}
    times, state = logs["state"].sample_times(), logs["state"].data().T
    npos, nr, n = systems.robot.num_positions, systems.robot.num_base, times.size
    log = SimulationLog(
        time=times, q=state[:, :npos], v=state[:, npos:],
        r_des=logs["r_des"].data().T, rd_des=logs["rd_des"].data().T,
        tau_q=logs["tau_q"].data().T, tau_comp=logs["tau_comp"].data().T,
        tcp_des=logs["tcp_des"].data().T,
        push_force=logs["push_force"].data().T if "push_force" in logs else np.zeros((n, 3)),
        joint_names=list(systems.robot.joint_names[nr:]),
        joint_positions=systems.robot.independent[nr:].copy(),
        diverged=False, diverged_at=float("nan"), diverged_because="", wall_time=0.0)
    force = logs["base_push_force"].data().T if "base_push_force" in logs else np.zeros((n, 3))
    estimate = logs["tau_ext_r"].data().T if "tau_ext_r" in logs else np.zeros((n, nr))
    return BasePushRun(log=log, force=force, tau_ext_r=estimate)


def storage_balance(scenario: Scenario, run: BasePushRun) -> tuple[np.ndarray, float]:
    """(V - V(0) - integral of (P_ext - D) dt, max V) along a base-push run, eq. (25)
    with the estimate: the admittance receives tau_r^ext's estimate, so its power
    rd_des^T tau_ext_r joins the upper body's share."""
    from scipy.integrate import cumulative_trapezoid

    from wbimp_drake.analysis.energy import analyze_run

    analysis = analyze_run(scenario, run.log)
    power = analysis.external_power + np.sum(run.log.rd_des * run.tau_ext_r, axis=1)
    supplied = cumulative_trapezoid(power - analysis.dissipation, analysis.time, initial=0.0)
    return analysis.storage - analysis.storage[0] - supplied, float(analysis.storage.max())


def _lag_scenario(base, bandwidth, delay, observer):
    scenario = dataclasses.replace(base, platform=dataclasses.replace(base.platform, kind="lag"))
    scenario.platform.lag = dataclasses.replace(scenario.platform.lag, bandwidth=bandwidth, delay=delay)
    scenario.platform.observer = dataclasses.replace(scenario.platform.observer, bandwidth=observer)
    return scenario


def _unstable(base, bandwidth, delay, observer):
    from wbimp_drake.analysis.stability import closed_loop_poles
    from wbimp_drake.loop.closed_loop import build_closed_loop

    loop = build_closed_loop(_lag_scenario(base, bandwidth, delay, observer))
    return closed_loop_poles(loop, loop.create_context()).verdict == UNSTABLE


# Two delays (s) at which the Pade-delay loop is linearized; every other delay's A follows.
REFERENCE_DELAYS = (0.1, 0.2)


def pade_delay_verdict(base: Scenario, bandwidth: float, observer: float
                       ) -> typing.Callable[[float], PoleReport]:
    """A function of the delay T > 0 (s): whether the Pade-delay lag loop is unstable.

    The loop's A is affine in 1/T: only the Pade states' rows, w' = (2/T)(rd_des - w),
    depend on T, and the rest state (w = rd_des = 0) does not. So two
    linearizations give A at every delay, and one pole filter serves them all (its
    structural modes move no velocity, which the Pade rows read). Equal to a
    linearization at each delay (tests/test_disturbance_observer.py).
    """
    from wbimp_drake.analysis.stability import analyze, linearize, make_pole_filter
    from wbimp_drake.loop.closed_loop import build_closed_loop

    linearized = []
    for delay in REFERENCE_DELAYS:
        loop = build_closed_loop(_lag_scenario(base, bandwidth, delay, observer))
        context = loop.create_context()
        linearized.append((1.0 / delay, linearize(loop, context), loop, context))
    (s1, A1, loop, context), (s2, A2, _, _) = linearized
    pole_filter = make_pole_filter(loop, context, A1)

    def report(delay: float) -> PoleReport:
        return analyze(A1 + ((1.0 / delay - s1) / (s2 - s1)) * (A2 - A1), pole_filter)

    return report


def pade_delay_margin(base: Scenario, bandwidth: float, observer: float, study: ObserverStudy) -> float:
    """The first delay (s) at which the Pade-delay lag loop is unstable; inf if none up
    to ``study.delay_max``; 0 if unstable without delay."""
    if _unstable(base, bandwidth, 0.0, observer):
        return 0.0
    report = pade_delay_verdict(base, bandwidth, observer)

    def unstable(delay: float) -> bool:
        return report(delay).verdict == UNSTABLE

    lo = 0.0
    for delay in np.arange(study.delay_step, study.delay_max + 1e-12, study.delay_step):
        if unstable(float(delay)):
            hi = float(delay)
            break
        lo = float(delay)
    else:
        return float("inf")
    for _ in range(study.bisection_steps):
        mid = 0.5 * (lo + hi)
        lo, hi = (lo, mid) if unstable(mid) else (mid, hi)
    return hi


@dataclasses.dataclass
class ObserverResult:
    """What the section found."""

    shares: dict[str, tuple[float, float]]  # {variant label: (unstable share with, without compensation)}
    descriptions: dict[str, str]  # {variant label: the platform's describe()}
    margins: dict[float, float]  # {observer bandwidth: Pade-delay margin (s)} at margin_bandwidth
    runs: dict[str, BasePushRun]  # {"without", "with": BasePushRun}
    push_force: float  # N, the base push at full strength
    gain: float  # K_o (1/s) of the run with the momentum observer


def observer_map_shares(manifest: Reproduction, maps: MapCache) -> MapShares:
    """({variant label: (unstable share with, without compensation)}, {variant label:
    the platform's describe()}) of the section's maps; ``maps`` computes a map
    (studies/reproduce/maps.py's MapCache: the lag study's maps are among them)."""
    study = manifest.observers
    shares, descriptions = {}, {}
    labels = study.quick_labels if manifest.quick else ()
    for label, scenario in sweep_variants(study.sweep, labels):
        scenario = manifest.beyond(scenario, study.grid_points)
        polemap = maps(scenario)
        shares[label] = (polemap.unstable_share(True), polemap.unstable_share(False))
        descriptions[label] = scenario.platform.describe()
    return shares, descriptions


def observer_runs(manifest: Reproduction) -> dict[str, typing.Any]:
    """The delay margins and the base pushes of the section, as ObserverResult's
    fields (a dict, without the maps' shares and descriptions)."""
    study = manifest.observers
    base = scenario_file(study.margin_scenario)
    margins = {g: pade_delay_margin(base, study.margin_bandwidth, g, study)
               for g in (study.quick_margin_observers if manifest.quick else study.margin_observers)}
    pushed = {name: manifest.sized(scenario_file(file))
              for name, file in (("without", study.base_push), ("with", study.base_push_observer))}
    return dict(
        margins=margins, runs={name: base_push_run(scenario) for name, scenario in pushed.items()},
        push_force=float(np.linalg.norm(pushed["with"].base_push.force)),
        gain=pushed["with"].momentum_observer.gain)


def observer_study(manifest: Reproduction, maps: MapCache, map_shares: MapShares | None = None,
                   runs: dict[str, typing.Any] | None = None) -> ObserverResult:
    """The section's ObserverResult; ``map_shares`` and ``runs``: what observer_map_shares
    and observer_runs return, computed here (``maps``: a MapCache) if None."""
    shares, descriptions = map_shares or observer_map_shares(manifest, maps)
    return ObserverResult(shares=shares, descriptions=descriptions, **(runs or observer_runs(manifest)))


def _claim(name, text, holds, ours, unit="", bound=None, sense=None):
    return Claim(name=name, text=text, holds=bool(holds), kind=REGRESSION, ours=ours, unit=unit,
                 bound=bound, sense=sense)


def observer_hurts_behind_a_delay(result: ObserverResult) -> Claim:
    """Behind 0.1 s, the observer (2 rad/s) makes part of the compensated map unstable."""
    with_observer = result.shares["lag_20_delay_0.1_obs_2"][0]
    without = result.shares["lag_20_delay_0.1"][0]
    return _claim("observer_hurts_behind_a_delay",
                  "20 rad/s lag behind 0.1 s: the compensated map's unstable share grows with "
                  "the 2 rad/s observer (regression check)",
                  with_observer > without, 100 * with_observer, "%")


def observer_recovers_no_delay_margin(result: ObserverResult) -> Claim:
    """No observer bandwidth of the study raises the Pade-delay margin."""
    margins = result.margins
    best = max(margin for g, margin in margins.items() if g > 0)
    return _claim("observer_recovers_no_delay_margin",
                  "Table 3 with compensation on a 20 rad/s lag: no observer bandwidth raises the "
                  "delay margin (regression check)", best <= margins[0.0], best, "s")


def base_resists_without_observer(result: ObserverResult) -> Claim:
    travel = result.runs["without"].base_travel()
    return _claim("base_resists_without_observer",
                  "base push without the momentum observer: the base moves under 1 mm",
                  travel < 1e-3, 1e3 * travel, "mm", 1.0, "below")


def base_yields_with_observer(result: ObserverResult) -> Claim:
    travel = result.runs["with"].base_travel()
    return _claim("base_yields_with_observer",
                  "base push with the momentum observer: the base yields by more than 5 cm",
                  travel > 0.05, 1e3 * travel, "mm", 50.0, "above")


CLAIMS = (observer_hurts_behind_a_delay, observer_recovers_no_delay_margin,
          base_resists_without_observer, base_yields_with_observer)


def _plot(result, path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    figure, (maps, push) = plt.subplots(1, 2, figsize=(13, 4.8))
    labels = list(result.shares)
    x = np.arange(len(labels))
    maps.bar(x - 0.2, [100 * result.shares[k][0] for k in labels], 0.4, label="with compensation")
    maps.bar(x + 0.2, [100 * result.shares[k][1] for k in labels], 0.4, label="without")
    maps.set_xticks(x, labels, rotation=60, ha="right", fontsize=7)
    maps.set_ylabel("unstable share of the map (%)")
    maps.legend(fontsize=8)
    for name, run in result.runs.items():
        push.plot(run.log.time, run.log.q[:, 0] - run.log.q[0, 0], label=f"base x, {name} observer")
    push.set_xlabel("t (s)")
    push.set_ylabel("base displacement (m)")
    push.legend(fontsize=8)
    figure.tight_layout()
    figure.savefig(path, dpi=110)
    plt.close(figure)


def _caption(result, study):
    comp = {label: 100 * share[0] for label, share in result.shares.items()}
    uncomp = {label: 100 * share[1] for label, share in result.shares.items()}
    margins = ", ".join(
        f"{g:g} rad/s: {margin:.3f} s" for g, margin in result.margins.items() if g > 0)
    recovered = max(m for g, m in result.margins.items() if g > 0) > result.margins[0.0]
    hurts = comp["lag_20_delay_0.1_obs_2"] > comp["lag_20_delay_0.1"]
    without, with_observer = result.runs["without"], result.runs["with"]
    peak = np.abs(with_observer.tau_ext_r[:, 0]).max()
    return (
        "Left: unstable share of Justin's pole maps on lag platforms, with and without the "
        "disturbance observer on the velocity command (docs/observers.md). 5 rad/s lag without "
        f"delay, a 2 rad/s observer: with compensation {comp['lag_5']:.0f} % -> "
        f"{comp['lag_5_obs_2']:.0f} %, without {uncomp['lag_5']:.0f} % -> "
        f"{uncomp['lag_5_obs_2']:.0f} %. Behind a delay the observer "
        f"{'hurts' if hurts else 'does not hurt'}: at 0.1 s the compensated share goes from "
        f"{comp['lag_20_delay_0.1']:.0f} % to {comp['lag_20_delay_0.1_obs_2']:.0f} % (2 rad/s), "
        f"at 0.2 s from {comp['lag_20_delay_0.2']:.0f} % to {comp['lag_20_delay_0.2_obs_1']:.0f} % "
        f"(1 rad/s). Delay margin at Table 3 with compensation on a {study.margin_bandwidth:g} rad/s "
        f"lag (Pade-delay verdicts): {result.margins[0.0]:.3f} s without the observer, with it "
        f"{margins}: it {'raises' if recovered else 'recovers none of'} the margin (its integral "
        "action adds phase lag inside the delayed loop). Right: a "
        f"{result.push_force:g} N push on the base. Without the momentum observer the platform "
        f"rejects it (the base moves {1e3 * without.base_travel():.2g} mm); with it "
        f"(K_o = {result.gain:g} 1/s) the admittance receives the estimate (peak {peak:.1f} N) "
        f"and the base yields by {100 * with_observer.base_travel():.0f} cm."
    )


def observer_entries(manifest: Reproduction, out_dir: Path, map_shares: MapShares | None = None,
                     runs: dict[str, typing.Any] | None = None) -> list[Entry]:
    """The section's figure and claims, one page entry (``map_shares``, ``runs``: as
    observer_study takes them)."""
    from wbimp_drake.output.files import make_directory, write_atomically

    result = observer_study(manifest, MapCache(), map_shares, runs)
    target = out_dir / "observers" / "observers.png"
    make_directory(target.parent)
    write_atomically(target, lambda tmp: _plot(result, tmp))
    (_, whole), = sweep_variants(manifest.observers.sweep, manifest.observers.quick_labels[:1])
    note = resolution_note("observers", grid_size(manifest.beyond(whole, manifest.observers.grid_points)),
                           grid_size(manifest.sized(whole)))
    return [Entry(
        section=SECTION, caption=_caption(result, manifest.observers) + note,
        figures=[str(target.relative_to(out_dir))],
        claims=[claim(result) for claim in CLAIMS],
    )]
