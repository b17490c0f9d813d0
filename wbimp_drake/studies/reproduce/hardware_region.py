"""Beyond the paper: the platform models on which the paper's three observations of
Justin hold together: a platform model consistent with the hardware.

The paper's robot had a platform with phase delay (Sect. 5). On it,

(a) E1 without compensation (Table 3's admittance) was stable but oscillated
    (Figs. 6-8): here the deciding poles' max real part is < 0 and the damping
    ratio of the deciding pole below ``light_damping``;
(b) E3 without compensation: "only slightly touching the end-effector immediately
    destabilizes the system", the torso-pitch limit (230 Nm) reached within 1.5 s:
    here after E3's touch (diagrams/justin_e3_touch.yaml, 1 cm; not E3's 5 cm pull,
    which at Table 3's stable admittance loads the torso pitch to 78 % of its limit)
    ``|tau|`` of ``limit_joint`` reaches its limit in robot.torque_limits at most
    ``limit_within`` after the touch begins (twice the paper's 1.5 s, which it reads
    off photographs of a run the operator stopped);
(c) with compensation everything was stable: both admittances' deciding poles have
    max real part < 0.

(a) and (c) are decided by the linearization at the nominal posture; (b) needs a
simulation, run only where (a) and (c) hold and E3 without compensation is
linearly unstable (its necessary condition), for ``observe_within`` after the touch
(past the bound: the page says how far outside a model lies). The type (1,2)
platform is not linearizable: there (b) is simulated first, and (a) and (c) only
where (b) holds (``run_summary``'s verdict). The map over the whole plane is
diagrams/sweep_justin_hardware_region.yaml (max real parts, linear_conditions_from_sweep).
"""

import copy
import dataclasses
import math
import typing
from pathlib import Path

import numpy as np

from wbimp_drake.analysis.energy import analyze_run
from wbimp_drake.analysis.run_summary import summarize
from wbimp_drake.analysis.stability import STABLE, PoleReport
from wbimp_drake.common.errors import ConfigError
from wbimp_drake.control.admittance import AdmittanceConfig
from wbimp_drake.loop.simulation import simulate
from wbimp_drake.output.files import make_directory, write_atomically
from wbimp_drake.output.region_plots import plot_region
from wbimp_drake.platforms.presets import platform_overrides
from wbimp_drake.robot.model import RobotPlants
from wbimp_drake.scenario.overrides import apply_overrides
from wbimp_drake.scenario.schema import Scenario
from wbimp_drake.studies.reproduce.claims import CALIBRATION, REGRESSION, Claim
from wbimp_drake.studies.reproduce.maps import JustinMaps, admittance_verdicts
from wbimp_drake.studies.reproduce.page import Entry
from wbimp_drake.studies.reproduce.shipped import scenario_file
from wbimp_drake.studies.sweep import read_sweep

TORSO_PITCH = "torso2_joint"


@dataclasses.dataclass(frozen=True)
class RegionCriteria:
    """The thresholds that turn the paper's three observations into checks."""

    light_damping: float = 0.1  # (a): damping ratio of E1's deciding pole below this
    limit_within: float = 3.0  # (b): s after the touch begins
    observe_within: float = 6.0  # (b): s after the touch its run lasts
    paper_limit_time: float = 1.5  # s: "within only 1.5 s" (Sect. 5, E3)
    limit_joint: str = TORSO_PITCH


@dataclasses.dataclass
class RegionPoint:
    """One platform model and what decides (a), (b) and (c) on it.

    ``poles``: {(admittance label, compensation): (max real part 1/s, damping ratio
    of the deciding pole)}, empty where not linearizable. ``limit_time``: s after
    the touch at which the limit joint reached its limit (inf: not within the run;
    nan: not simulated). ``verdicts``: {(admittance label, compensation): run
    verdict} of the simulated runs (type (1,2) only).
    """

    label: str
    overrides: tuple
    poles: dict = dataclasses.field(default_factory=dict)
    limit_time: float = math.nan
    first_limit: str = ""  # the first joint at any limit and when (s after the touch)
    verdicts: dict = dataclasses.field(default_factory=dict)
    checks: dict = dataclasses.field(default_factory=dict)  # "a", "b", "c" -> bool or None

    @property
    def inside(self) -> bool:
        return all(self.checks.get(key) is True for key in "abc")


def deciding_pole(report: PoleReport) -> tuple[float, float]:
    """(max real part, damping ratio) of the remaining pole of largest real part."""
    poles = np.asarray(report.remaining)
    pole = poles[int(np.argmax(poles.real))]
    magnitude = abs(pole)
    return float(pole.real), float(-pole.real / magnitude) if magnitude > 0 else 1.0


def linear_checks(poles: dict, labels: typing.Sequence[str], criteria: RegionCriteria) -> tuple[dict, bool]:
    """(a) and (c) from the deciding poles, and whether E3 without compensation is
    unstable (the precondition of (b)). ``labels``: (Table 3's, E3's) labels."""
    table3, e3 = labels
    real, damping = poles[table3, False]
    a = real < 0 and damping < criteria.light_damping
    c = all(poles[label, True][0] < 0 for label in labels)
    return {"a": bool(a), "c": bool(c)}, poles[e3, False][0] > 0


def limit_check(limit_time: float, criteria: RegionCriteria) -> bool:
    """(b): the limit joint reaches its limit within ``limit_within`` of the touch."""
    return bool(limit_time <= criteria.limit_within)


def touch_start(scenario: Scenario) -> float:
    """When the disturbance of an experiment begins (s): its push or operator's hand."""
    if scenario.push.is_active():
        return scenario.push.start
    if scenario.operator_hand.is_active():
        return scenario.operator_hand.start
    return 0.0


def time_to_limit(scenario: Scenario, criteria: RegionCriteria, duration: float) -> tuple[float, str]:
    """Simulates ``scenario`` without stopping at torque limits; returns (s after the
    touch at which the limit joint reaches its limit, inf if never, a note of the first
    joint that reached any limit)."""
    run = apply_overrides(copy.deepcopy(scenario), [
        "impedance.compensation=false", "simulation.stop_at_torque_limit=false",
        f"simulation.duration={duration}",
    ])
    log = simulate(run)
    touch = touch_start(run)
    limits = run.robot.torque_limits
    if criteria.limit_joint not in limits:
        raise ConfigError(f"hardware_region.limit_joint: {criteria.limit_joint!r} has no torque limit")
    reached = {}
    for name, limit in limits.items():
        hits = np.nonzero(np.abs(log.tau_q[:, log.joint_names.index(name)]) >= limit)[0]
        if len(hits):
            reached[name] = float(log.time[hits[0]]) - touch
    first = min(reached, key=reached.get) if reached else ""
    note = f"{first} first, at {reached[first]:.2f} s" if first else "no joint at its limit"
    return reached.get(criteria.limit_joint, math.inf), note


def lag_point(bandwidth: float, delay: float) -> tuple[str, tuple[str, ...]]:
    """(label, overrides) of a lag platform."""
    label = f"lag {bandwidth:g} rad/s" + (f", {delay:g} s" if delay else "")
    return label, ("platform.kind=lag", f"platform.lag.bandwidth={bandwidth:g}",
                   f"platform.lag.delay={delay:g}")


def type12_point(bandwidth: float) -> tuple[str, tuple[str, ...]]:
    """(label, overrides) of a type (1,2) platform whose wheel loops have ``bandwidth``."""
    return f"type (1,2), wheel loops {bandwidth:g} rad/s", (
        "platform.kind=type12", f"platform.type12.drive_bandwidth={bandwidth:g}",
        f"platform.type12.steering_bandwidth={bandwidth:g}",
        f"platform.type12.steering_angle_gain={bandwidth / 2:g}",
    )


def evaluate_linearizable(point: RegionPoint, base: Scenario, e3: Scenario, admittances: list,
                          criteria: RegionCriteria, duration: float) -> RegionPoint:
    """Fills ``point`` of a linearizable platform: poles, (a), (c), and (b) where needed."""
    scenario = apply_overrides(copy.deepcopy(base), list(point.overrides))
    reports = admittance_verdicts(scenario, admittances)
    point.poles = {key: deciding_pole(report) for key, report in reports.items()}
    point.checks, e3_unstable = linear_checks(point.poles, [a[0] for a in admittances], criteria)
    point.checks["b"] = False if not e3_unstable else None
    if e3_unstable and point.checks["a"] and point.checks["c"]:
        e3_run = apply_overrides(copy.deepcopy(e3), list(point.overrides))
        point.limit_time, point.first_limit = time_to_limit(e3_run, criteria, duration)
        point.checks["b"] = limit_check(point.limit_time, criteria)
    return point


def evaluate_simulated(point: RegionPoint, runs: dict, criteria: RegionCriteria, duration: float) -> RegionPoint:
    """Fills ``point`` of a platform that is only simulated: (b) first, then (a) and
    (c) from the runs' verdicts where (b) holds. ``runs``: {"E1": scenario, "E3": scenario}."""
    e3 = apply_overrides(copy.deepcopy(runs["E3"]), list(point.overrides))
    point.limit_time, point.first_limit = time_to_limit(e3, criteria, duration)
    point.checks = {"a": None, "b": limit_check(point.limit_time, criteria), "c": None}
    if not point.checks["b"]:
        return point
    for label, compensation in (("E1", False), ("E1", True), ("E3", True)):
        run = apply_overrides(copy.deepcopy(runs[label]), list(point.overrides) + [
            f"impedance.compensation={str(compensation).lower()}"])
        log = simulate(run)
        summary = summarize(run, log, analyze_run(run, log, RobotPlants(run.robot)))
        point.verdicts[label, compensation] = summary["verdict"]
    point.checks["a"] = point.verdicts["E1", False] == STABLE
    point.checks["c"] = point.verdicts["E1", True] == STABLE and point.verdicts["E3", True] == STABLE
    return point


def closest_point(points: typing.Iterable[RegionPoint]) -> RegionPoint | None:
    """Where (a) and (c) hold, the point whose limit comes soonest (None if none)."""
    candidates = [p for p in points if p.checks.get("a") and p.checks.get("c")
                  and math.isfinite(p.limit_time)]
    return min(candidates, key=lambda p: p.limit_time, default=None)


def linear_conditions_from_sweep(path: str | Path, admittances: dict) -> tuple[list[str], list[dict]]:
    """(labels, conditions) from a run of diagrams/sweep_justin_hardware_region.yaml.

    ``admittances``: {label: (m_adm, d_adm)} of Table 3 and E3, points of every
    variant's grid. ``conditions[i]``: {"a_stable", "c", "e3_unstable"} of variant i
    from the max real parts (the damping ratio of (a) and the time of (b) are not in
    a sweep file); a variant not yet computed is left out.
    """
    data = read_sweep(path)
    (table3, e3) = admittances

    def at(i: int, label: str, compensated: bool) -> float:
        m, d = admittances[label]
        row = int(np.argmin(np.abs(data["m_adm"][i] - m)))
        column = int(np.argmin(np.abs(data["d_adm"][i] - d)))
        if not (np.isclose(data["m_adm"][i][row], m) and np.isclose(data["d_adm"][i][column], d)):
            raise ConfigError(f"{path}: variant {data['labels'][i]!r} has no grid point at "
                              f"the {label} admittance ({m:g}, {d:g})")
        name = "max_real_compensated" if compensated else "max_real_uncompensated"
        return float(data[name][i, row, column])

    labels, conditions = [], []
    for i, label in enumerate(data["labels"]):
        if not data["done"][i]:
            continue
        labels.append(label)
        conditions.append({
            "a_stable": at(i, table3, False) < 0,
            "c": at(i, table3, True) < 0 and at(i, e3, True) < 0,
            "e3_unstable": at(i, e3, False) > 0,
        })
    return labels, conditions


# The study in ``wbimp reproduce``: a coarse grid of lag platforms and a few type (1,2)
# wheel-loop bandwidths, its figure and its claims.

SECTION = "Beyond the paper: a platform model consistent with the hardware"


@dataclasses.dataclass
class RegionResult:
    """The study's points and what its claims compare them with."""

    lag: dict[tuple[float, float], RegionPoint]
    type12: list[RegionPoint]
    preset: RegionPoint  # of the hardware-like preset
    criteria: RegionCriteria
    expected_inside: tuple[str, ...]  # labels found inside (a regression check)
    expected_soonest: str = ""  # the label found closest_point (a regression check)

    def points(self) -> list[RegionPoint]:
        return list(self.lag.values()) + list(self.type12)


def hardware_region_regression(result: RegionResult) -> Claim:
    """Regression check: the models satisfying (a)-(c), and where (a), (c) hold the soonest limit."""
    points = result.points()
    inside = sorted(p.label for p in points if p.inside)
    evaluated = {p.label for p in points}
    expected = sorted(label for label in result.expected_inside if label in evaluated)
    closest = closest_point(points)
    soonest = closest.label if closest is not None else ""
    expected_soonest = result.expected_soonest if result.expected_soonest in evaluated else ""
    return Claim(
        name="hardware_region_regression",
        text=f"Regression check: (a), (b) and (c) hold together on {len(inside)} of the "
        f"{len(points)} platform models ({', '.join(inside) or 'none'}), and where (a) and (c) "
        f"hold the touch reaches the limit soonest on {soonest or 'none'}, as found",
        holds=inside == expected and soonest == expected_soonest, kind=REGRESSION,
        ours=float(len(inside)), unit="platform models",
    )


def hardware_like_preset_inside(result: RegionResult) -> Claim:
    """Calibration check: (a)-(c) on the hardware-like preset, which this study chose;
    ours is (b)'s time, against the paper's."""
    point, criteria = result.preset, result.criteria
    ours = point.limit_time if math.isfinite(point.limit_time) else None
    return Claim(
        name="hardware_like_preset_inside",
        text=f"On the hardware-like platform ({point.label}) E1 without compensation is "
        "stable but lightly damped, everything is stable with compensation, and E3's touch "
        f"without compensation reaches the torso-pitch limit within {criteria.limit_within:g} s "
        f"(a one-sided bound, our choice; the paper: at {criteria.paper_limit_time:g} s)",
        holds=point.inside, kind=CALIBRATION, quote="Sect. 5, E3, Fig. 11",
        paper=criteria.paper_limit_time, ours=ours, bound=criteria.limit_within, sense="at most",
        unit="s",
    )


@dataclasses.dataclass(frozen=True)
class HardwareRegion:
    """The study's grid, criteria and claims (a section of the reproduce manifest)."""

    e1: str = "justin_e1.yaml"
    e3: str = "justin_e3_touch.yaml"  # E3's admittance and (b)'s touch
    bandwidths: tuple = (10.0, 20.0, 50.0, 100.0, 300.0, 1000.0)  # rad/s
    delays: tuple = (0.0, 0.01, 0.02, 0.05)  # s
    type12_bandwidths: tuple = (100.0, 20.0)  # rad/s, of every wheel's loops
    quick_bandwidths: tuple = (20.0, 100.0)
    quick_delays: tuple = (0.0, 0.05)
    quick_type12_bandwidths: tuple = ()
    preset: str = "hardware_like"  # of wbimp_drake.platforms.presets
    criteria: RegionCriteria = RegionCriteria()
    # What we found on the full grid (a regression check; a point the full grid does not
    # have counts as found outside): with the touch, no model reaches the torso-pitch
    # limit within limit_within where (a) and (c) hold; soonest on expected_soonest.
    expected_inside: tuple = ()
    expected_soonest: str = "lag 50 rad/s"
    claims: tuple = (hardware_region_regression, hardware_like_preset_inside)

    def grid(self, quick: bool) -> tuple[tuple[float, ...], tuple[float, ...], tuple[float, ...]]:
        if quick:
            return self.quick_bandwidths, self.quick_delays, self.quick_type12_bandwidths
        return self.bandwidths, self.delays, self.type12_bandwidths


class Reproduction(typing.Protocol):
    """What the section reads of the reproduction's Manifest (manifest.py imports this module)."""

    hardware_region: HardwareRegion
    justin_maps: JustinMaps
    admittances: tuple
    quick: bool

    def admittance_configs(self) -> list[tuple[str, AdmittanceConfig]]: ...


def region_study(manifest: Reproduction) -> RegionResult:
    """Evaluates every point of the manifest's hardware-region grid; a RegionResult."""
    study = manifest.hardware_region
    bandwidths, delays, type12_bandwidths = study.grid(manifest.quick)
    criteria = study.criteria
    base = scenario_file(manifest.justin_maps.scenario)
    e1, e3 = scenario_file(study.e1), scenario_file(study.e3)
    duration = touch_start(e3) + criteria.observe_within
    admittances = manifest.admittance_configs()

    def linearizable(label: str, overrides: typing.Sequence[str]) -> RegionPoint:
        point = RegionPoint(label, tuple(overrides))
        return evaluate_linearizable(point, base, e3, admittances, criteria, duration)

    lag = {(b, d): linearizable(*lag_point(b, d)) for b in bandwidths for d in delays}
    type12 = [
        evaluate_simulated(RegionPoint(*type12_point(b)), {"E1": e1, "E3": e3}, criteria, duration)
        for b in type12_bandwidths
    ]
    preset = linearizable(f"{study.preset} preset", platform_overrides(study.preset))
    return RegionResult(lag, type12, preset, criteria, study.expected_inside, study.expected_soonest)


def _describe_point(point, table3):
    text = point.label
    if point.poles:
        real, damping = point.poles[table3, False]
        text += f": {table3} without compensation {real:+.3f} 1/s (damping ratio {damping:.3f})"
    if not math.isnan(point.limit_time):
        limit = f"{point.limit_time:.2f} s" if math.isfinite(point.limit_time) else "not reached"
        text += f"; E3's touch without compensation, torso-pitch limit {limit} after it ({point.first_limit})"
    return text


def _caption(result, table3):
    criteria = result.criteria
    inside = [p for p in result.points() if p.inside]
    text = (
        f"Lag platforms (bandwidth x delay, Pade): (a) {table3} without compensation stable with "
        f"damping ratio < {criteria.light_damping:g}, (b) E3's touch without compensation at the "
        f"torso-pitch limit within {criteria.limit_within:g} s of it (simulated where (a) "
        "and (c) hold; paper: 1.5 s), (c) both admittances stable with compensation. Each cell: "
        f"the max real part of {table3} without compensation, and the time to the limit where "
        f"simulated. (a)-(c) hold on {len(inside)} of {len(result.points())} platform models. "
        f"The preset, {_describe_point(result.preset, table3)}. "
    )
    closest = closest_point(result.points())
    if closest is not None:
        text += f"Soonest limit where (a) and (c) hold: {_describe_point(closest, table3)}. "
    for point in result.type12:
        text += _describe_point(point, table3) + ". "
    return text.strip()


def hardware_region_entries(manifest: Reproduction, out_dir: Path) -> list[Entry]:
    """The study's figure and claims, one page entry."""
    result = region_study(manifest)
    bandwidths, delays, _ = manifest.hardware_region.grid(manifest.quick)
    table3 = manifest.admittances[0][0]
    target = out_dir / "hardware_region" / "region.png"
    make_directory(target.parent)
    write_atomically(target, lambda tmp: plot_region(
        result.lag, bandwidths, delays, tmp, table3=table3,
        title="Rollin' Justin: platform models on which the paper's observations (a)-(c) hold",
    ))
    return [Entry(section=SECTION, caption=_caption(result, table3), figures=[str(target.relative_to(out_dir))],
                  claims=[claim(result) for claim in manifest.hardware_region.claims])]
