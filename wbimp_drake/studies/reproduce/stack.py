"""Beyond the paper: Justin's maps with the whole null-space stack (diagrams/justin_stack.yaml).

The stack: torso impedance, self-collision avoidance and singularity avoidance below
the TCP impedance. Two rest states: the nominal posture, where every pair is beyond
its activation distance (the strict hierarchy of justin_stack.yaml), and one where
the avoidance pushes, the right hand near the chest (diagrams/justin_stack_active.yaml:
the tasks projected once, and a posture stiffness on the arm that balances the
push; without one no rest state has a pair inside d_0, docs/architecture.md,
section 2). Both maps are the fast path's, at rest states, continuous and with the
controller sampled at simulation.control_period, and each has the delay margin at
its scenario's admittance. With compensation both continuous maps are stable
everywhere; sampled at 1 kHz the second is not at the grid's lowest D_adm.
"""

import copy
import dataclasses
from pathlib import Path
from typing import Protocol

import numpy as np

from wbimp_drake.analysis.held_posture import drift
from wbimp_drake.analysis.margins import MarginSweep
from wbimp_drake.analysis.polemap import PoleMap, compute_polemap, save_polemap
from wbimp_drake.control import impedance_law as law
from wbimp_drake.control.impedance_config import ImpedanceLawSetup
from wbimp_drake.control.self_collision import pair_distances
from wbimp_drake.loop.equilibrium import EQUILIBRIUM_TOLERANCE
from wbimp_drake.scenario.schema import Scenario
from wbimp_drake.studies.reproduce.claims import IMPLEMENTATION, REGRESSION, Claim
from wbimp_drake.studies.reproduce.page import Entry
from wbimp_drake.studies.reproduce.shipped import scenario_file

SECTION = "Beyond the paper: Rollin' Justin's maps with the whole null-space stack"


@dataclasses.dataclass(frozen=True)
class StackStudy:
    """What the section maps: the stack's scenario at the nominal posture, and the one
    at rest with the avoidance pushing, on a grid of ``grid_points`` per axis over
    the scenarios' ranges (their own 41 x 41: ``wbimp polemap FILE --sampled``)."""

    scenario: str = "justin_stack.yaml"
    active_scenario: str = "justin_stack_active.yaml"
    grid_points: int = 21


class Reproduction(Protocol):
    """What the section reads of the reproduction's Manifest (manifest.py imports this
    module)."""

    stack: StackStudy

    def sized(self, scenario: Scenario) -> Scenario: ...


@dataclasses.dataclass
class StackMap:
    """One rest state's map with the stack, and the avoidance's state there."""

    name: str
    polemap: PoleMap
    distances: np.ndarray  # every pair's distance at the rest state (m)
    activation: float  # d_0 (m)
    drift: float  # max |x'| at the rest state
    hierarchy: str  # impedance.nullspace.hierarchy
    delay_margins: dict  # {compensation: the delay margin at the scenario's admittance (s)}

    def avoidance_acts(self) -> bool:
        return bool(self.distances.min() < self.activation)

    def at_rest(self) -> bool:
        return self.drift <= 1e3 * EQUILIBRIUM_TOLERANCE


def stack_map(name: str, scenario: Scenario) -> StackMap:
    """The map, continuous and sampled, at the rest state nearest ``scenario.robot.posture``."""
    scenario = copy.deepcopy(scenario)
    scenario.polemap.sampled = True
    polemap = compute_polemap(scenario, show_progress=False)
    margins = MarginSweep(scenario)
    loop, context = margins.sweep.loop, margins.sweep.context
    setup = ImpedanceLawSetup.from_config(loop.robot, scenario.impedance)
    points, _ = law.collision_points(loop.plant, loop.plant.GetMyContextFromRoot(context), setup.collision)
    m_adm, d_adm = float(scenario.admittance.mass[0]), float(scenario.admittance.damping[0])
    return StackMap(name=name, polemap=polemap, distances=pair_distances(setup.collision, points),
                    activation=setup.collision.activation, drift=drift(loop, context),
                    hierarchy=scenario.impedance.nullspace.hierarchy,
                    delay_margins={compensation: margins.delay_margin_at(m_adm, d_adm, compensation)
                                   for compensation in (True, False)})


def stack_maps(manifest: Reproduction) -> list[StackMap]:
    """The nominal posture's map and the avoidance-active rest state's."""
    study = manifest.stack

    def gridded(name: str) -> Scenario:
        scenario = scenario_file(name)
        for axis in (scenario.polemap.m_adm, scenario.polemap.d_adm):
            axis.n = min(axis.n, study.grid_points)
        return manifest.sized(scenario)

    return [stack_map("nominal posture", gridded(study.scenario)),
            stack_map("hand near the chest", gridded(study.active_scenario))]


# --- claims ------------------------------------------------------------------------------


def _worst_compensated(maps: list[StackMap]) -> float:
    return max(float(np.max(found.polemap.max_real_compensated)) for found in maps)


def compensation_stable_at_rest(maps: list[StackMap]) -> Claim:
    """With compensation every grid point of both maps is stable, both at rest states."""
    tolerance = maps[0].polemap.tolerance
    return Claim(
        name="stack_compensation_stable_at_rest",
        text="Rollin' Justin with the whole null-space stack, at the nominal posture (avoidance off) "
             "and at a rest state where the avoidance pushes (the hand near the chest): with "
             "compensation every admittance of the grid is stable (beyond the paper)",
        holds=bool(_worst_compensated(maps) < -tolerance and all(found.at_rest() for found in maps)),
        kind=IMPLEMENTATION, ours=_worst_compensated(maps), bound=-tolerance,
        sense="below", unit="1/s")


def active_posture_is_a_rest_state(maps: list[StackMap]) -> Claim:
    """The second map's state is a rest state with a pair inside d_0: the avoidance
    acts there, so the map covers it."""
    found = maps[1]
    return Claim(
        name="stack_avoidance_acts_at_rest",
        text=f"Rollin' Justin with the whole null-space stack, {found.name}: the loop is at rest "
             f"(max |x'| {found.drift:.1e}) with a pair inside the activation distance, closer than "
             f"{1000 * found.activation:.0f} mm (beyond the paper)",
        holds=bool(found.avoidance_acts() and found.at_rest()),
        kind=IMPLEMENTATION, ours=float(found.distances.min()), bound=found.activation,
        sense="below", unit="m")


def unstable_without_compensation(maps: list[StackMap]) -> Claim:
    """Without compensation each map has an unstable region: the maps tell the two apart."""
    least = min(float(np.nanmax(found.polemap.max_real_uncompensated)) for found in maps)
    return Claim(
        name="stack_unstable_without_compensation",
        text="Rollin' Justin with the whole null-space stack: without compensation both maps have "
             "an unstable region (beyond the paper)",
        holds=least > maps[0].polemap.tolerance, kind=IMPLEMENTATION, ours=least,
        bound=maps[0].polemap.tolerance, sense="above", unit="1/s")


def _sampled_unstable(found: StackMap) -> np.ndarray:
    """Where the sampled map with compensation is unstable or unresolved."""
    rates = found.polemap.sampled_rate[True]
    return ~(rates < -found.polemap.tolerance)


def sampled_compensation(maps: list[StackMap]) -> Claim:
    """Sampled: compensation stable everywhere at the nominal rest state; at the active
    one unstable only at the grid's lowest D_adm, on at most 2 % of the grid. What we
    found, kept as a regression."""
    nominal, active = maps
    unstable = _sampled_unstable(active)
    period = 1000 * nominal.polemap.control_period
    return Claim(
        name="stack_sampled_compensation",
        text=f"Rollin' Justin with the whole null-space stack, the controller sampled at {period:g} ms: "
             "with compensation every admittance of the grid is stable at the nominal posture; "
             f"{active.name} (the avoidance pushing) {int(unstable.sum())} of {unstable.size} are not, "
             f"all at the grid's lowest D_adm ({active.polemap.d_adm[0]:g}), the fastest at "
             f"{np.nanmax(active.polemap.sampled_rate[True]):+.4f} 1/s (beyond the paper)",
        holds=bool(not _sampled_unstable(nominal).any() and not unstable[:, 1:].any()
                   and unstable.mean() <= 0.02),
        kind=REGRESSION, ours=float(unstable.sum()), bound=0.02 * unstable.size, sense="below")


CLAIMS = (compensation_stable_at_rest, active_posture_is_a_rest_state,
          unstable_without_compensation, sampled_compensation)


# --- the page ----------------------------------------------------------------------------


def caption(found: StackMap) -> str:
    polemap = found.polemap
    acting = "acting" if found.avoidance_acts() else "off"
    return (f"{found.name} (a rest state, max |x'| {found.drift:.1e}; {found.hierarchy} hierarchy): "
            f"closest pair {1000 * found.distances.min():.0f} mm apart (d_0 = "
            f"{1000 * found.activation:.0f} mm, avoidance {acting}); max real part with "
            f"compensation {np.max(polemap.max_real_compensated):+.3f} 1/s, without "
            f"{np.nanmax(polemap.max_real_uncompensated):+.3f} 1/s, unstable share without "
            f"{100 * polemap.unstable_share(False):.0f} % of the {polemap.m_adm.size} x "
            f"{polemap.d_adm.size} grid; sampled at {1000 * polemap.control_period:g} ms, with "
            f"compensation {np.nanmax(polemap.sampled_rate[True]):+.4f} 1/s at most; delay "
            f"margin at the scenario's admittance {found.delay_margins[True]:.3f} s with "
            f"compensation, {found.delay_margins[False]:.3f} s without.")


def stack_entries(manifest: Reproduction, out_dir: Path) -> list[Entry]:
    """The two maps in one entry, with the section's claims."""
    maps = stack_maps(manifest)
    figures = []
    for found in maps:
        _, png = save_polemap(found.polemap, out_dir / "stack" / found.name.replace(" ", "_"),
                              title=f"Rollin' Justin, whole stack: {found.name}")
        figures.append(str(png.relative_to(out_dir)))
    return [Entry(section=SECTION, caption=" ".join(caption(found) for found in maps), figures=figures,
                  claims=[claim(maps) for claim in CLAIMS])]
