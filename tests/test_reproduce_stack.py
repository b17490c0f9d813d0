"""studies/reproduce/stack.py: Justin's maps with the whole null-space stack at the
nominal posture (a rest state) and held where the self-collision avoidance acts;
each claim fails on maps where it should."""

import dataclasses

import numpy as np
import pytest

from wbimp_drake.analysis.held_posture import drift, held_context
from wbimp_drake.loop.closed_loop import build_closed_loop
from wbimp_drake.studies.reproduce import stack as section
from wbimp_drake.studies.reproduce.manifest import MANIFEST, parse_sections
from wbimp_drake.studies.reproduce.shipped import scenario_file

# 5 x 5 points over the scenario's ranges: the corners and the middle of both axes.
GRID = 5


class SmallGrid:
    """What stack_maps reads of a manifest, with a 5 x 5 grid for both maps."""

    stack = dataclasses.replace(MANIFEST.stack, held_grid_points=GRID)
    quick = False
    quick_grid_points = MANIFEST.quick_grid_points

    def sized(self, scenario):
        scenario = MANIFEST.sized(scenario)
        scenario.polemap.m_adm.n = scenario.polemap.d_adm.n = GRID
        return scenario


@pytest.fixture(scope="module")
def maps():
    return section.stack_maps(SmallGrid())


def test_the_section_is_registered_beyond_the_paper():
    assert "stack" in parse_sections("beyond") and "stack" not in parse_sections("paper")
    assert section.SECTION.startswith("Beyond the paper")


def test_the_claims_hold_with_their_numbers(maps):
    nominal, active = maps
    assert not nominal.avoidance_acts() and active.avoidance_acts()
    assert active.distances.min() == pytest.approx(0.05, abs=0.005)  # the hand 5 cm from the chest
    for claim in section.CLAIMS:
        assert claim(maps).holds, claim(maps)
    assert np.max(nominal.polemap.max_real_compensated) < -0.1
    assert np.min(active.polemap.max_real_compensated) > 1.0


def test_the_claims_fail_where_they_should(maps):
    nominal, active = maps
    # A broken controller: the maps without compensation in place of those with.
    def uncompensated(found):
        polemap = dataclasses.replace(found.polemap,
                                      max_real_compensated=found.polemap.max_real_uncompensated)
        return dataclasses.replace(found, polemap=polemap)

    assert not section.compensation_stable_at_rest([uncompensated(nominal), active]).holds
    # Compensation that stabilizes everything: the nominal map's values at both postures.
    stable = dataclasses.replace(active, polemap=dataclasses.replace(
        active.polemap, max_real_compensated=nominal.polemap.max_real_compensated))
    assert not section.held_posture_escapes_in_null_space([nominal, stable]).holds
    # The avoidance not acting at the second posture: that map would not test it.
    apart = dataclasses.replace(active, distances=active.distances + 1.0)
    assert not section.held_posture_escapes_in_null_space([nominal, apart]).holds
    # No unstable region without compensation: the compensated values in its place.
    calm = dataclasses.replace(nominal, polemap=dataclasses.replace(
        nominal.polemap, max_real_uncompensated=nominal.polemap.max_real_compensated))
    assert not section.unstable_without_compensation([calm, active]).holds


def test_the_held_context_is_the_posture_with_zero_velocities():
    scenario = scenario_file("justin_stack.yaml")
    scenario.robot.posture = list(section.HAND_AT_CHEST)
    loop = build_closed_loop(scenario)
    context = held_context(loop)
    plant_context = loop.plant.GetMyContextFromRoot(context)
    # The posture as the model resolves it (the passive torso joint from its leaders).
    np.testing.assert_array_equal(loop.plant.GetPositions(plant_context), loop.robot.posture)
    np.testing.assert_allclose(loop.robot.posture, section.HAND_AT_CHEST, rtol=0, atol=1e-3)
    np.testing.assert_array_equal(loop.plant.GetVelocities(plant_context), 0.0)
    assert drift(loop, context) > 1.0  # the avoidance pushes: not a rest state
    scenario.impedance.nullspace.self_collision.gain = 0.0
    loop = build_closed_loop(scenario)
    assert drift(loop, held_context(loop)) < 0.01  # without it, nearly one


def test_the_entry_has_both_maps(tmp_path, monkeypatch, maps):
    monkeypatch.setattr(section, "stack_maps", lambda manifest: maps)  # computed once, above
    (entry,) = section.stack_entries(MANIFEST, tmp_path)
    assert len(entry.figures) == 2 and all((tmp_path / figure).is_file() for figure in entry.figures)
    assert entry.section == section.SECTION and len(entry.claims) == len(section.CLAIMS)
    assert "avoidance acting" in entry.caption and "at its rest state" in entry.caption


def test_e1_to_e3_run_with_the_stack_too_with_the_same_claims():
    experiments = {e.scenario: e for e in MANIFEST.experiments.experiments}
    for name in ("justin_e1.yaml", "justin_e2.yaml", "justin_e3.yaml"):
        plain, stacked = experiments[name], experiments[name.replace(".yaml", "_stack.yaml")]
        assert stacked.claims == plain.claims and stacked.linearize == plain.linearize
        assert [run.key for run in stacked.extra_runs] == [run.key for run in plain.extra_runs]
        scenario = scenario_file(stacked.scenario)
        nullspace = scenario.impedance.nullspace
        assert nullspace.hierarchy == "strict" and nullspace.self_collision.gain > 0
        # Otherwise the experiment's own scenario.
        nullspace.hierarchy, nullspace.self_collision.gain = "single", 0.0
        scenario.description = scenario_file(name).description
        assert scenario == scenario_file(name)
    touch = experiments["justin_e3_stack.yaml"].extra_runs[0]
    assert "impedance.nullspace.hierarchy=strict" in touch.overrides
