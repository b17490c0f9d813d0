"""The pole-map studies of the reproduction: Fig. 4, Justin's maps, Justin on lag platforms."""

import copy
import dataclasses
import typing
from pathlib import Path

import numpy as np

from pydrake.common.yaml import yaml_dump_typed

from wbimp_drake.analysis.polemap import PoleMap, compute_polemap, save_polemap
from wbimp_drake.analysis.stability import PoleReport, closed_loop_poles
from wbimp_drake.control.admittance import AdmittanceConfig
from wbimp_drake.common.errors import ConfigError
from wbimp_drake.loop.closed_loop import build_closed_loop
import wbimp_drake.studies.reproduce.claims as claims
from wbimp_drake.studies.reproduce.claims import JustinMap, LagMap
from wbimp_drake.studies.reproduce.shipped import scenario_file, sweep_variants
from wbimp_drake.studies.reproduce.page import Entry, resolution_note
from wbimp_drake.scenario.schema import Scenario

FIG4_SECTION = "Fig. 4: the 3-DOF linear robot (Sect. 3.5)"
JUSTIN_SECTION = "Stability maps of Rollin' Justin (ideal platform)"
LAG_SECTION = "Beyond the paper: Rollin' Justin on a platform of finite bandwidth"
JUSTIN_TITLE = "M_adm, D_adm scaled at Table 3's ratios"


@dataclasses.dataclass(frozen=True)
class Fig4Maps:
    """Fig. 4: the 3-DOF robot's map for each variant (TCP stiffness) of a sweep file."""

    sweep: str = "sweep_linear3dof_stiffness.yaml"
    labels: tuple = ()  # the variants to map; every variant if empty
    claims: tuple = (claims.fig4_compensated_grid_stable, claims.fig4_small_admittance_unstable)


@dataclasses.dataclass(frozen=True)
class RunPosture:
    """The last posture of a run with compensation, named for the map made there."""

    name: str
    scenario: str
    platform: str


@dataclasses.dataclass(frozen=True)
class JustinMaps:
    """Justin's maps at the scenario's own posture and at the last posture of runs."""

    scenario: str = "justin.yaml"
    posture_name: str = "nominal_posture"  # of the scenario's own posture
    run_postures: tuple = (RunPosture("after_E1", "justin_e1.yaml", "ideal"),)
    claims: tuple = (
        claims.justin_compensated_grid_stable,
        claims.justin_unstable_region_exists,
        claims.table3_stable_without_compensation,
        claims.e3_admittance_stable_with_compensation,
        claims.e3_admittance_unstable_without_compensation,
    )


@dataclasses.dataclass(frozen=True)
class LagMaps:
    """Beyond the paper: Justin's maps on the lag platforms of a sweep file, on
    ``grid_points`` per axis of Justin's grid range (the sweep file's 21; the
    scenario's own 41 x 41 with manifest.full), the ideal reference on the same grid."""

    sweep: str = "sweep_justin_platform_lag.yaml"
    grid_points: int = 21
    reference: str = "ideal"  # the variant the others are compared with (not drawn again)
    labels: tuple = ()  # the variants to map; every variant but the reference if empty
    # What we found, per variant: does compensation keep the whole map stable? The
    # claim lag_compensation_verdict is a regression check against it.
    compensation_suffices: tuple = (
        ("lag_20", True), ("lag_5", True), ("lag_2", True),
        ("lag_20_delay_0.1", True), ("lag_20_delay_0.2", False),
    )
    claims: tuple = (claims.lag_unstable_region_grows, claims.lag_compensation_verdict)


class Reproduction(typing.Protocol):
    """What the map sections read of the reproduction's Manifest (manifest.py imports
    this module)."""

    fig4: Fig4Maps
    justin_maps: JustinMaps
    lag_maps: LagMaps

    def sized(self, scenario: Scenario) -> Scenario: ...

    def beyond(self, scenario: Scenario, points: int) -> Scenario: ...

    def admittance_configs(self) -> list[tuple[str, AdmittanceConfig]]: ...


class MapCache:
    """Pole maps by resolved scenario: a map that two studies need is computed once
    (the lag study's ideal reference is Justin's map at the nominal posture)."""

    def __init__(self) -> None:
        self._maps = {}

    def __call__(self, scenario: Scenario) -> PoleMap:
        key = yaml_dump_typed(scenario)
        if key not in self._maps:
            self._maps[key] = compute_polemap(scenario, show_progress=False)
        return self._maps[key]


def grid_size(scenario: Scenario) -> str:
    """The scenario's map grid as the page names it: "21 x 21"."""
    return f"{scenario.polemap.m_adm.n} x {scenario.polemap.d_adm.n}"


def admittance_verdicts(scenario: Scenario, admittances: typing.Iterable[tuple[str, AdmittanceConfig]]
                        ) -> dict[tuple[str, bool], PoleReport]:
    """{(label, compensation): PoleReport} of each named admittance, linearized exactly."""
    loop = build_closed_loop(scenario)
    context = loop.create_context()
    admittance = loop.admittance.GetMyMutableContextFromRoot(context)
    controller = loop.controller.GetMyMutableContextFromRoot(context)
    verdicts = {}
    for label, config in admittances:
        loop.admittance.set_mass(admittance, config.mass)
        loop.admittance.set_damping(admittance, config.damping)
        for compensation in (True, False):
            loop.controller.set_compensation(controller, compensation)
            verdicts[label, compensation] = closed_loop_poles(loop, context)
    return verdicts


def _markers(admittances):
    return {label: (config.mass[0], config.damping[0]) for label, config in admittances}


def _relative(path, out_dir):
    return str(path.relative_to(out_dir))


def fig4_entries(manifest: Reproduction, maps: MapCache, out_dir: Path) -> list[Entry]:
    """Fig. 4 for each variant of the manifest's stiffness sweep."""
    study = manifest.fig4
    entries = []
    for _, scenario in sweep_variants(study.sweep, study.labels):
        scenario = manifest.sized(scenario)
        stiffness = scenario.impedance.stiffness[0]
        polemap = maps(scenario)
        _, png = save_polemap(
            polemap, out_dir / "fig4" / f"stiffness_{stiffness:g}",
            title=f"Fig. 4: 3-DOF linear robot, K = {stiffness:g} N/m",
        )
        entries.append(Entry(
            section=FIG4_SECTION,
            caption=f"K = {stiffness:g} N/m: max real part of the closed-loop poles over "
            "(m_adm, d_adm), without (left) and with (right) compensation.",
            figures=[_relative(png, out_dir)],
            claims=[claim(polemap) for claim in study.claims],
        ))
    return entries


def _describe(report):
    return f"{report.verdict} ({report.max_real:+.3f} 1/s)"


def justin_entries(manifest: Reproduction, maps: MapCache, out_dir: Path,
                   postures: dict[str, np.ndarray] | None = None) -> list[Entry]:
    """Justin's maps at each of ``postures`` ({name: plant positions}; None: the
    scenario's own, named ``posture_name``), with the named admittances' exact verdicts."""
    study = manifest.justin_maps
    base = manifest.sized(scenario_file(study.scenario))
    admittances = manifest.admittance_configs()
    entries = []
    for name, posture in (postures or {study.posture_name: base.robot.posture}).items():
        scenario = copy.deepcopy(base)
        scenario.robot.posture = [float(value) for value in posture]
        result = JustinMap(maps(scenario), admittance_verdicts(scenario, admittances))
        title = name.replace("_", " ")
        _, png = save_polemap(
            result.polemap, out_dir / "justin_polemap" / name,
            title=f"Rollin' Justin ({title}): {JUSTIN_TITLE}", markers=_markers(admittances),
        )
        verdicts = [
            f"{label} without/with{' compensation' if i == 0 else ''}: "
            f"{_describe(result.verdicts[label, False])} / {_describe(result.verdicts[label, True])}"
            for i, (label, _) in enumerate(admittances)
        ]
        entries.append(Entry(
            section=JUSTIN_SECTION,
            caption=f"{title}: max real part of the closed-loop poles; {'; '.join(verdicts)}.",
            figures=[_relative(png, out_dir)],
            claims=[claim(result) for claim in study.claims],
        ))
    return entries


def _lag_variants(study):
    """The reference scenario, then [(label, scenario, compensation suffices)]."""
    variants = dict(sweep_variants(study.sweep))
    if study.reference not in variants:
        raise ConfigError(f"lag_maps.reference: {study.sweep} has no variant {study.reference!r}")
    expected = dict(study.compensation_suffices)
    labels = study.labels or [label for label in variants if label != study.reference]
    for label in labels:
        if label not in variants or label not in expected:
            raise ConfigError(
                f"lag_maps: {label!r} needs a variant of {study.sweep} and an entry in "
                "compensation_suffices"
            )
        if variants[label].platform.kind != "lag":
            raise ConfigError(
                f"lag_maps: variant {label!r} of {study.sweep} is on the "
                f"{variants[label].platform.kind} platform, not a lag platform"
            )
    return variants[study.reference], [(label, variants[label], expected[label]) for label in labels]


def lag_entries(manifest: Reproduction, maps: MapCache, out_dir: Path) -> list[Entry]:
    """Beyond the paper (docs/architecture.md, sections 3.2 and 9): Justin's maps on
    platforms of finite bandwidth and delay, against the ideal platform's."""
    study = manifest.lag_maps
    reference, variants = _lag_variants(study)
    reference = maps(manifest.beyond(reference, study.grid_points))
    admittances = manifest.admittance_configs()
    label, admittance = admittances[0]  # the scenarios' own
    entries = []
    for _, whole, suffices in variants:
        scenario = manifest.beyond(whole, study.grid_points)
        result = LagMap(maps(scenario), reference, suffices)
        lag = scenario.platform.lag
        name = f"bandwidth_{lag.bandwidth:g}" + (f"_delay_{lag.delay:g}" if lag.delay else "")
        _, png = save_polemap(
            result.polemap, out_dir / "justin_lag_polemap" / name,
            title=f"Rollin' Justin on a {scenario.platform.describe()}: {JUSTIN_TITLE}",
            markers=_markers(admittances),
        )
        verdicts = admittance_verdicts(scenario, [(label, admittance)])
        shares = [100 * share for share in (
            result.polemap.unstable_share(compensated=False),
            reference.unstable_share(compensated=False),
            result.polemap.unstable_share(compensated=True),
        )]
        entries.append(Entry(
            section=LAG_SECTION,
            caption=f"rd follows rd_des through a lag ({lag.describe()}): max real part of the "
            f"closed-loop poles. Unstable without compensation: {shares[0]:.0f} % of the grid "
            f"(ideal platform: {shares[1]:.0f} %), with compensation: {shares[2]:.0f} %. "
            f"{label} without/with compensation: {_describe(verdicts[label, False])} / "
            f"{_describe(verdicts[label, True])}."
            + resolution_note("lag_maps", grid_size(scenario), grid_size(manifest.sized(whole))),
            figures=[_relative(png, out_dir)],
            claims=[claim(result) for claim in study.claims],
        ))
    return entries
