"""What ``wbimp reproduce`` runs: scenario and sweep files of diagrams/, and their claims.

:data:`MANIFEST` is the whole reproduction. Every number comes from a file: the
admittances of Table 3 and E3 from justin.yaml and justin_e3.yaml, the TCP
stiffnesses of Fig. 4 from sweep_linear3dof_stiffness.yaml, the lag platforms from
sweep_justin_platform_lag.yaml. A sweep's variants are applied over its base scenario
without the sweep file's ``overrides`` (which coarsen the shipped sweeps' grids), so
every map has its scenario's own grid. ``quick`` coarsens grids and cuts runs short,
for a first look; the claims that need a whole run then do not hold. Some
beyond-paper sections run at a coarser default resolution than their files give
(each page entry says what it ran); ``full`` runs them whole (``wbimp reproduce
--full``). The paper's own studies always run at theirs.

A smaller reproduction is a smaller manifest, e.g. one experiment on one platform::

    dataclasses.replace(MANIFEST, experiments=dataclasses.replace(
        MANIFEST.experiments, experiments=MANIFEST.experiments.experiments[2:3],
        platforms=("ideal",)))
"""

import copy
import dataclasses

from wbimp_drake.common.errors import ConfigError
from wbimp_drake.control.admittance import AdmittanceConfig
from wbimp_drake.platforms.presets import platform_overrides
from wbimp_drake.studies.reproduce.hardware_region import HardwareRegion
from wbimp_drake.studies.reproduce.another_robot import AnotherRobot
from wbimp_drake.studies.reproduce.contact import ContactStudy
from wbimp_drake.studies.reproduce.damping_design import DampingDesignStudy
from wbimp_drake.studies.reproduce.experiments import Experiments
from wbimp_drake.studies.reproduce.maps import Fig4Maps, JustinMaps, LagMaps, RunPosture
from wbimp_drake.studies.reproduce.observers import ObserverStudy
from wbimp_drake.studies.reproduce.passivity import Passivity
from wbimp_drake.studies.reproduce.robustness import RobustnessStudy
from wbimp_drake.studies.reproduce.sampled_margins import SampledMargins
from wbimp_drake.studies.reproduce.stack import StackStudy
from wbimp_drake.scenario.schema import Scenario
from wbimp_drake.studies.reproduce.shipped import scenario_file

# The manifest's sections in the page's order; ``wbimp reproduce --sections`` names them
# (or a group of SECTION_GROUPS).
SECTIONS = ("fig4", "justin_maps", "experiments", "passivity", "lag_maps", "hardware_region",
            "observers", "robustness", "sampled_margins", "another_robot", "damping_design",
            "contact", "stack")
SECTION_GROUPS = {"paper": SECTIONS[:4], "beyond": SECTIONS[4:], "all": SECTIONS}


def parse_sections(text: str) -> tuple[str, ...]:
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

    fig4: Fig4Maps = Fig4Maps()  # studies/reproduce/maps.py
    justin_maps: JustinMaps = JustinMaps()  # studies/reproduce/maps.py
    experiments: Experiments = Experiments()  # studies/reproduce/experiments.py
    passivity: Passivity = Passivity()  # studies/reproduce/passivity.py
    lag_maps: LagMaps = LagMaps()  # studies/reproduce/maps.py
    hardware_region: HardwareRegion = HardwareRegion()  # studies/reproduce/hardware_region.py
    observers: ObserverStudy = ObserverStudy()  # studies/reproduce/observers.py
    robustness: RobustnessStudy = RobustnessStudy()  # studies/reproduce/robustness.py
    sampled_margins: SampledMargins = SampledMargins()  # studies/reproduce/sampled_margins.py
    another_robot: AnotherRobot = AnotherRobot()  # studies/reproduce/another_robot.py
    damping_design: DampingDesignStudy = DampingDesignStudy()  # studies/reproduce/damping_design.py
    contact: ContactStudy = ContactStudy()  # studies/reproduce/contact.py
    stack: StackStudy = StackStudy()  # studies/reproduce/stack.py
    # The named admittances marked on Justin's maps and linearized exactly there:
    # (label, scenario file whose admittance it is).
    admittances: tuple = (("Table 3", "justin.yaml"), ("E3", "justin_e3.yaml"))
    sections: tuple = SECTIONS  # the ones to run (Justin's run-posture maps need experiments)
    quick: bool = False
    full: bool = False  # the beyond-paper sections at their files' full resolution
    quick_grid_points: int = 9
    quick_duration: float = 1.5  # s

    def sized(self, scenario: Scenario) -> Scenario:
        """The scenario as this manifest runs it: quick coarsens grids and cuts runs."""
        scenario = copy.deepcopy(scenario)
        if self.quick:
            polemap, simulation = scenario.polemap, scenario.simulation
            for axis in ("m_adm", "d_adm"):
                grid = getattr(polemap, axis)
                setattr(polemap, axis, dataclasses.replace(grid, n=min(grid.n, self.quick_grid_points)))
            simulation.duration = min(simulation.duration, self.quick_duration)
        return scenario

    def beyond(self, scenario: Scenario, points: int) -> Scenario:
        """The scenario as a beyond-paper section runs it: ``sized``, and on at most
        ``points`` per axis of its grid range unless ``full`` (0: its own grid)."""
        scenario = self.sized(scenario)
        if points and not self.full:
            polemap = scenario.polemap
            for axis in ("m_adm", "d_adm"):
                grid = getattr(polemap, axis)
                setattr(polemap, axis, dataclasses.replace(grid, n=min(grid.n, points)))
        return scenario

    def admittance_configs(self) -> list[tuple[str, AdmittanceConfig]]:
        """(label, AdmittanceConfig) of each named admittance."""
        return [(label, scenario_file(name).admittance) for label, name in self.admittances]

    def runs(self, section: str) -> bool:
        """Whether the section (one of SECTIONS) runs."""
        return section in self.sections

    def run_postures(self) -> tuple[RunPosture, ...]:
        """Justin's run postures that this manifest maps (none without the experiments)."""
        return self.justin_maps.run_postures if self.runs("experiments") else ()

    def validate(self) -> "Manifest":
        """Checks the sections, the experiments' platform kinds, and that every run a
        posture comes from is one the manifest simulates."""
        if self.quick and self.full:
            raise ConfigError("--quick and --full: choose one")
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
