"""Beyond the paper: Justin's maps with the whole null-space stack (diagrams/justin_stack.yaml).

The stack: torso impedance, self-collision avoidance and singularity avoidance in a
strict hierarchy below the TCP impedance. Two postures: the nominal one, a rest
state where every pair is beyond its activation distance, and one with the right
hand 5 cm from the chest, inside it. The loop has no rest state with the avoidance
acting (analysis/held_posture.py), so the second map is the loop held at that
posture; the fast path's affine model does not hold there (its check fails), so
that map calls Linearize at every grid point, on a coarser grid. With compensation
the first map is stable everywhere; the held one is unstable everywhere, with and
without compensation, its fastest poles in the TCP's null space (docs/architecture.md,
section 2).
"""

import copy
import dataclasses
from pathlib import Path
from typing import Protocol

import numpy as np

from wbimp_drake.analysis.held_posture import drift
from wbimp_drake.analysis.admittance_sweep import AdmittanceSweep
from wbimp_drake.analysis.polemap import PoleMap, compute_polemap, save_polemap
from wbimp_drake.control import impedance_law as law
from wbimp_drake.control.impedance_config import ImpedanceLawSetup
from wbimp_drake.control.self_collision import pair_distances
from wbimp_drake.scenario.schema import Scenario
from wbimp_drake.studies.reproduce.claims import IMPLEMENTATION, REGRESSION, Claim
from wbimp_drake.studies.reproduce.page import Entry
from wbimp_drake.studies.reproduce.shipped import scenario_file

SECTION = "Beyond the paper: Rollin' Justin's maps with the whole null-space stack"

# Justin with the right hand 5 cm from the chest (the arm moved from the nominal
# posture; torso as there), the hand-chest and hand-abdomen pairs inside d_0.
HAND_AT_CHEST = (0.0, 0.0, 0.0, 0.0, -0.3, 0.8, -0.4978, -0.2525, -1.7551, 2.2052, -1.9928,
                 -1.4031, -0.5098, 1.6322)


@dataclasses.dataclass(frozen=True)
class StackStudy:
    """What the section runs: the stack's scenario, the posture where the avoidance
    acts, and the held map's grid (points per axis, over the scenario's ranges)."""

    scenario: str = "justin_stack.yaml"
    active_posture: tuple = HAND_AT_CHEST
    held_grid_points: int = 13


class Reproduction(Protocol):
    """What the section reads of the reproduction's Manifest (manifest.py imports this
    module)."""

    stack: StackStudy
    quick: bool
    quick_grid_points: int

    def sized(self, scenario: Scenario) -> Scenario: ...


@dataclasses.dataclass
class StackMap:
    """One posture's map with the stack, and the avoidance's state there."""

    name: str
    polemap: PoleMap
    distances: np.ndarray  # every pair's distance at the posture (m)
    activation: float  # d_0 (m)
    held: bool  # linearized at the posture held there, not at a rest state
    drift: float  # max |x'| at the posture: what holds the loop there

    def avoidance_acts(self) -> bool:
        return bool(self.distances.min() < self.activation)


def stack_map(name: str, scenario: Scenario, held: bool) -> StackMap:
    """The map at ``scenario.robot.posture``: at the rest state nearest it, or held
    there (exact Linearize at every point)."""
    polemap = compute_polemap(scenario, exact=held, show_progress=False, held=held)
    sweep = AdmittanceSweep(scenario, held=held)
    loop, context = sweep.loop, sweep.context
    setup = ImpedanceLawSetup.from_config(loop.robot, scenario.impedance)
    points, _ = law.collision_points(loop.plant, loop.plant.GetMyContextFromRoot(context), setup.collision)
    return StackMap(name=name, polemap=polemap, distances=pair_distances(setup.collision, points),
                    activation=setup.collision.activation, held=held, drift=drift(loop, context))


def stack_maps(manifest: Reproduction) -> list[StackMap]:
    """The nominal posture's map and the held map at the active posture."""
    study = manifest.stack
    nominal = manifest.sized(scenario_file(study.scenario))
    active = copy.deepcopy(nominal)
    active.robot.posture = [float(value) for value in study.active_posture]
    points = min(study.held_grid_points, manifest.quick_grid_points) if manifest.quick else study.held_grid_points
    for axis in (active.polemap.m_adm, active.polemap.d_adm):
        axis.n = points
    return [stack_map("nominal posture", nominal, held=False),
            stack_map("hand 5 cm from the chest", active, held=True)]


# --- claims ------------------------------------------------------------------------------


def _worst_compensated(found: StackMap) -> float:
    return float(np.max(found.polemap.max_real_compensated))


def compensation_stable_at_rest(maps: list[StackMap]) -> Claim:
    """With compensation every grid point of the nominal posture's map is stable."""
    found = maps[0]
    return Claim(
        name="stack_compensation_stable_at_rest",
        text="Rollin' Justin with the whole null-space stack, at the nominal posture (a rest state, "
             "avoidance off): with compensation every admittance of the grid is stable (beyond the paper)",
        holds=bool(_worst_compensated(found) < -found.polemap.tolerance and not found.held),
        kind=IMPLEMENTATION, ours=_worst_compensated(found), bound=-found.polemap.tolerance,
        sense="below", unit="1/s")


def held_posture_escapes_in_null_space(maps: list[StackMap]) -> Claim:
    """Where the avoidance acts the loop, held there, has unstable poles with
    compensation (it has no rest state there); what we found, kept as a regression."""
    found = maps[1]
    return Claim(
        name="stack_held_posture_unstable",
        text=f"Rollin' Justin with the whole null-space stack, {found.name} (the avoidance acting, no "
             "rest state): the loop held there has unstable poles with compensation at every "
             "admittance of the grid, as without; the map does not show compensation stabilizing "
             "every admittance there (beyond the paper)",
        holds=bool(found.avoidance_acts() and found.held
                   and np.min(found.polemap.max_real_compensated) > found.polemap.tolerance),
        kind=REGRESSION, ours=float(np.min(found.polemap.max_real_compensated)),
        bound=found.polemap.tolerance, sense="above", unit="1/s")


def unstable_without_compensation(maps: list[StackMap]) -> Claim:
    """Without compensation each map has an unstable region: the maps tell the two apart."""
    least = min(float(np.nanmax(found.polemap.max_real_uncompensated)) for found in maps)
    return Claim(
        name="stack_unstable_without_compensation",
        text="Rollin' Justin with the whole null-space stack: without compensation both maps have "
             "an unstable region (beyond the paper)",
        holds=least > maps[0].polemap.tolerance, kind=IMPLEMENTATION, ours=least,
        bound=maps[0].polemap.tolerance, sense="above", unit="1/s")


CLAIMS = (compensation_stable_at_rest, held_posture_escapes_in_null_space,
          unstable_without_compensation)


# --- the page ----------------------------------------------------------------------------


def caption(found: StackMap) -> str:
    polemap = found.polemap
    held = (f"not a rest state: the loop is held there against max |x'| = {found.drift:.3g}, "
            "Linearize at every point" if found.held else "at its rest state")
    return (f"{found.name} ({held}): closest pair {1000 * found.distances.min():.0f} mm apart "
            f"(d_0 = {1000 * found.activation:.0f} mm, avoidance {'acting' if found.avoidance_acts() else 'off'}); "
            f"max real part with compensation {np.max(polemap.max_real_compensated):+.3f} 1/s, without "
            f"{np.nanmax(polemap.max_real_uncompensated):+.3f} 1/s, unstable share without "
            f"{100 * polemap.unstable_share(False):.0f} % of the {polemap.m_adm.size} x "
            f"{polemap.d_adm.size} grid.")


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
