"""What ``wbimp reproduce`` runs: scenario and sweep files of diagrams/, and their claims.

:data:`MANIFEST` is the whole reproduction. Every number comes from a file: the
admittances of Table 3 and E3 from justin.yaml and justin_e3.yaml, the TCP
stiffnesses of Fig. 4 from sweep_linear3dof_stiffness.yaml, the lag platforms from
sweep_justin_platform_lag.yaml. A sweep's variants are applied over its base scenario
without the sweep file's ``overrides`` (which coarsen the shipped sweeps' grids), so
every map has its scenario's own grid. ``quick`` coarsens grids and cuts runs short,
for a first look; the claims that need a whole run then do not hold.

A smaller reproduction is a smaller manifest, e.g. one experiment on one platform::

    dataclasses.replace(MANIFEST, experiments=dataclasses.replace(
        MANIFEST.experiments, experiments=MANIFEST.experiments.experiments[2:],
        platforms=("ideal",)))
"""

import copy
import dataclasses

from wbimp_drake.common.errors import ConfigError
from wbimp_drake.platforms.presets import platform_overrides
import wbimp_drake.studies.reproduce.claims as claims
import wbimp_drake.studies.reproduce.experiment_claims as run_claims
from wbimp_drake.studies.reproduce.hardware_region import HardwareRegion
from wbimp_drake.studies.reproduce.another_robot import AnotherRobot
from wbimp_drake.studies.reproduce.damping_design import DampingDesignStudy
from wbimp_drake.studies.reproduce.observers import ObserverStudy
from wbimp_drake.studies.reproduce.passivity import Passivity
from wbimp_drake.studies.reproduce.robustness import RobustnessStudy
from wbimp_drake.studies.reproduce.sampled_margins import SampledMargins
from wbimp_drake.studies.reproduce.shipped import scenario_file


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
class ExtraRun:
    """One more run of an experiment, for claims that read ExperimentRuns.runs[key]:
    the experiment's scenario, or ``scenario`` (a file of diagrams/), on the same
    platform, at the named admittance ``admittance`` (of Manifest.admittances) if
    given, with ``overrides``."""

    key: str
    overrides: tuple = ()
    scenario: str = ""
    admittance: str = ""


@dataclasses.dataclass(frozen=True)
class Experiment:
    """A scenario file simulated with and without compensation, and its claims.

    ``extra_runs``: ExtraRuns beside the two; ``linearize``: the claims read the run
    without compensation's growth rate; ``platforms``: the ones of Experiments.platforms
    it runs on (all if empty).
    """

    scenario: str
    claims: tuple
    extra_runs: tuple = ()
    linearize: bool = False
    platforms: tuple = ()

    def runs_on(self, platform):
        return not self.platforms or platform in self.platforms


# E2's velocity-limited run: 0.5 m/s and 0.5 rad/s with Table 3's D_adm.
E2_SPEED_LIMIT = ("admittance.max_force=[12.0, 12.0, 4.0]",)
# E3's touch without compensation, at E3's admittance and at Table 3's.
E3_TOUCHES = (
    ExtraRun("touch", ("impedance.compensation=false",), scenario="justin_e3_touch.yaml"),
    ExtraRun("touch_table3", ("impedance.compensation=false",), scenario="justin_e3_touch.yaml",
             admittance="Table 3"),
)


@dataclasses.dataclass(frozen=True)
class Experiments:
    """Every experiment on every platform model."""

    experiments: tuple = (
        Experiment("justin_e1.yaml", (
            run_claims.e1_reaches_target, run_claims.e1_stable_without_compensation,
            run_claims.e1_torso_pitch_swing, run_claims.e1_torso_pitch_torque_oscillation,
            run_claims.e1_tcp_oscillation, run_claims.e1_kinetic_energy_oscillation,
        )),
        Experiment("justin_e2.yaml", (
            run_claims.e2_converges_after_release, run_claims.e2_stable_without_compensation,
            run_claims.e2_base_moves_back_while_error_small, run_claims.e2_base_offset,
            run_claims.e2_more_base_reversals_without_compensation,
            run_claims.e2_error_oscillates_without_compensation, run_claims.e2_velocity_limit,
        ), extra_runs=(ExtraRun("limited", E2_SPEED_LIMIT),)),
        Experiment("justin_e3.yaml", (
            run_claims.e3_transient_duration, run_claims.e3_back_fast_after_release,
            run_claims.e3_unstable_without_compensation, run_claims.e3_touch_limit_time,
            run_claims.e3_touch_below_limit_at_table3,
        ), extra_runs=E3_TOUCHES, linearize=True),
        # The storage balance (25) holds on the ideal platform only (rd = rd_des).
        Experiment("justin_base_turn.yaml", (run_claims.turn_storage_balance,), platforms=("ideal",)),
    )
    # platform kinds or presets (wbimp_drake/platforms/presets.py)
    platforms: tuple = ("ideal", "type12", "hardware_like")
    # E1's trajectory durations studied (s, studies/reproduce/experiment_durations.py)
    e1_durations: tuple = (0.5, 1.0, 2.0)
    # E3's touches studied (m) and the platform they run on (experiment_choices.py)
    e3_touches: tuple = (0.0025, 0.005, 0.01)
    e3_touch_platform: str = "hardware_like"
    # The mutation table's broken terms, labels of experiment_mutations.MUTATIONS; none: no table
    mutations: tuple = ("M_qr rdd dropped", "M_qr rdd halved", "C_qr rd dropped", "g_q dropped")


@dataclasses.dataclass(frozen=True)
class LagMaps:
    """Beyond the paper: Justin's maps on the lag platforms of a sweep file."""

    sweep: str = "sweep_justin_platform_lag.yaml"
    reference: str = "ideal"  # the variant the others are compared with (not drawn again)
    labels: tuple = ()  # the variants to map; every variant but the reference if empty
    # What we found, per variant: does compensation keep the whole map stable? The
    # claim lag_compensation_verdict is a regression check against it.
    compensation_suffices: tuple = (
        ("lag_20", True), ("lag_5", True), ("lag_2", True),
        ("lag_20_delay_0.1", True), ("lag_20_delay_0.2", False),
    )
    claims: tuple = (claims.lag_unstable_region_grows, claims.lag_compensation_verdict)


# The manifest's sections in the page's order; ``wbimp reproduce --sections`` names them
# (or a group of SECTION_GROUPS).
SECTIONS = ("fig4", "justin_maps", "experiments", "passivity", "lag_maps", "hardware_region",
            "observers", "robustness", "sampled_margins", "another_robot", "damping_design")
SECTION_GROUPS = {"paper": SECTIONS[:4], "beyond": SECTIONS[4:], "all": SECTIONS}


def parse_sections(text):
    """The sections of a comma-separated list of SECTIONS or SECTION_GROUPS, in the
    page's order; a name that is neither is a ConfigError."""
    chosen = set()
    for name in (part.strip() for part in text.split(",")):
        if name in SECTION_GROUPS:
            chosen.update(SECTION_GROUPS[name])
        elif name in SECTIONS:
            chosen.add(name)
        else:
            raise ConfigError(f"--sections: {name!r} is not a section; choose from "
                              f"{', '.join([*SECTION_GROUPS, *SECTIONS])}")
    return tuple(section for section in SECTIONS if section in chosen)


@dataclasses.dataclass(frozen=True)
class Manifest:
    """The studies of the reproduction, which sections run, and whether quickly."""

    fig4: Fig4Maps = Fig4Maps()
    justin_maps: JustinMaps = JustinMaps()
    experiments: Experiments = Experiments()
    passivity: Passivity = Passivity()  # studies/reproduce/passivity.py
    lag_maps: LagMaps = LagMaps()
    hardware_region: HardwareRegion = HardwareRegion()  # studies/reproduce/hardware_region.py
    observers: ObserverStudy = ObserverStudy()  # studies/reproduce/observers.py
    robustness: RobustnessStudy = RobustnessStudy()  # studies/reproduce/robustness.py
    sampled_margins: SampledMargins = SampledMargins()  # studies/reproduce/sampled_margins.py
    another_robot: AnotherRobot = AnotherRobot()  # studies/reproduce/another_robot.py
    damping_design: DampingDesignStudy = DampingDesignStudy()  # studies/reproduce/damping_design.py
    # The named admittances marked on Justin's maps and linearized exactly there:
    # (label, scenario file whose admittance it is).
    admittances: tuple = (("Table 3", "justin.yaml"), ("E3", "justin_e3.yaml"))
    sections: tuple = SECTIONS  # the ones to run (Justin's run-posture maps need experiments)
    quick: bool = False
    quick_grid_points: int = 9
    quick_duration: float = 1.5  # s

    def sized(self, scenario):
        """The scenario as this manifest runs it: quick coarsens grids and cuts runs."""
        scenario = copy.deepcopy(scenario)
        if self.quick:
            polemap, simulation = scenario.polemap, scenario.simulation
            for axis in ("m_adm", "d_adm"):
                grid = getattr(polemap, axis)
                setattr(polemap, axis, dataclasses.replace(grid, n=min(grid.n, self.quick_grid_points)))
            simulation.duration = min(simulation.duration, self.quick_duration)
        return scenario

    def admittance_configs(self):
        """(label, AdmittanceConfig) of each named admittance."""
        return [(label, scenario_file(name).admittance) for label, name in self.admittances]

    def runs(self, section):
        """Whether the section (one of SECTIONS) runs."""
        return section in self.sections

    def run_postures(self):
        """Justin's run postures that this manifest maps (none without the experiments)."""
        return self.justin_maps.run_postures if self.runs("experiments") else ()

    def validate(self):
        """Checks the sections, the experiments' platform kinds, and that every run a
        posture comes from is one the manifest simulates."""
        unknown = [section for section in self.sections if section not in SECTIONS]
        if unknown or not self.sections:
            raise ConfigError(f"sections: {unknown or 'none'} (choose from {', '.join(SECTIONS)})")
        for platform in self.experiments.platforms:
            platform_overrides(platform, field="experiments.platforms")
        scenarios = {e.scenario for e in self.experiments.experiments}
        for posture in self.justin_maps.run_postures:
            if posture.scenario not in scenarios or posture.platform not in self.experiments.platforms:
                raise ConfigError(
                    f"justin_maps.run_postures: {posture.name!r} is the last posture of "
                    f"{posture.scenario} on the {posture.platform} platform, which "
                    "experiments does not run"
                )
        return self


MANIFEST = Manifest()
