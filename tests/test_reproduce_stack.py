"""studies/reproduce/stack.py: Justin's maps with the whole null-space stack at two rest
states, the nominal posture and one where the self-collision avoidance pushes; each
claim fails on maps where it should, one of them a broken controller's. And the
reasons of docs/architecture.md, section 2: without a posture stiffness on the arm
no rest state has a pair inside d_0, and the strict hierarchy's rest states are the
single projection's with the avoidance's force scaled by d_0 / d."""

import copy
import dataclasses

import numpy as np
import pytest

from wbimp_drake.analysis.admittance_sweep import AdmittanceSweep
from wbimp_drake.analysis.held_posture import drift, held_context
from wbimp_drake.analysis.sampled import SampledSweep
from wbimp_drake.control import impedance_law as law
from wbimp_drake.control.impedance_config import ImpedanceLawSetup
from wbimp_drake.control.self_collision import pair_distances
from wbimp_drake.loop.closed_loop import build_closed_loop
from wbimp_drake.scenario.overrides import apply_overrides
from wbimp_drake.studies.reproduce import stack as section
from wbimp_drake.studies.reproduce.manifest import MANIFEST, parse_sections
from wbimp_drake.studies.reproduce.shipped import scenario_file

# 5 x 5 points over the scenario's ranges: the corners and the middle of both axes.
GRID = 5


class SmallGrid:
    """What stack_maps reads of a manifest, with a 5 x 5 grid for both maps."""

    stack = MANIFEST.stack

    def sized(self, scenario):
        scenario = MANIFEST.sized(scenario)
        scenario.polemap.m_adm.n = scenario.polemap.d_adm.n = GRID
        return scenario


@pytest.fixture(scope="module")
def maps():
    return section.stack_maps(SmallGrid())


def _distances_at_rest(scenario):
    """(every pair's distance, d_0, the plant positions) at the rest state the loop
    settles to from the scenario's posture."""
    sweep = AdmittanceSweep(scenario)
    loop = sweep.loop
    plant_context = loop.plant.GetMyContextFromRoot(sweep.context)
    setup = ImpedanceLawSetup.from_config(loop.robot, scenario.impedance)
    points, _ = law.collision_points(loop.plant, plant_context, setup.collision)
    return (pair_distances(setup.collision, points), setup.collision.activation,
            loop.plant.GetPositions(plant_context).copy())


def test_the_section_is_registered_beyond_the_paper():
    assert "stack" in parse_sections("beyond") and "stack" not in parse_sections("paper")
    assert section.SECTION.startswith("Beyond the paper")


def test_the_claims_hold_with_their_numbers(maps):
    nominal, active = maps
    assert not nominal.avoidance_acts() and active.avoidance_acts()
    assert nominal.at_rest() and active.at_rest()
    assert active.distances.min() == pytest.approx(0.082, abs=0.005)  # 18 mm inside d_0
    for claim in section.CLAIMS:
        assert claim(maps).holds, claim(maps)
    assert np.max(nominal.polemap.max_real_compensated) < -0.1
    assert np.max(active.polemap.max_real_compensated) < -0.1
    assert np.nanmax(nominal.polemap.sampled_rate[True]) < -0.1
    assert nominal.delay_margins[True] > 0.2 and active.delay_margins[True] > 0.04
    assert active.delay_margins[False] == 0.0  # unstable there without compensation


def test_the_claims_fail_where_they_should(maps):
    nominal, active = maps
    # A broken controller: the compensation's inertial term with its sign flipped.
    scenario = SmallGrid().sized(scenario_file(MANIFEST.stack.active_scenario))
    scenario.impedance.compensation_scales.inertia = -1.0
    flipped = section.stack_map("flipped", scenario)
    assert flipped.at_rest() and flipped.avoidance_acts()
    assert not section.compensation_stable_at_rest([nominal, flipped]).holds
    # The maps without compensation in place of those with.
    def uncompensated(found):
        polemap = dataclasses.replace(found.polemap,
                                      max_real_compensated=found.polemap.max_real_uncompensated)
        return dataclasses.replace(found, polemap=polemap)

    assert not section.compensation_stable_at_rest([nominal, uncompensated(active)]).holds
    # Not a rest state (the loop held where it drifts): neither claim may hold.
    held = dataclasses.replace(active, drift=1.0)
    assert not section.compensation_stable_at_rest([nominal, held]).holds
    assert not section.active_posture_is_a_rest_state([nominal, held]).holds
    # The avoidance not acting at the second rest state: that map would not test it.
    apart = dataclasses.replace(active, distances=active.distances + 1.0)
    assert not section.active_posture_is_a_rest_state([nominal, apart]).holds
    # No unstable region without compensation: the compensated values in its place.
    calm = dataclasses.replace(nominal, polemap=dataclasses.replace(
        nominal.polemap, max_real_uncompensated=nominal.polemap.max_real_compensated))
    assert not section.unstable_without_compensation([calm, active]).holds
    # Sampled: the uncompensated rates in place of the compensated ones, at either state.
    def sampled_uncompensated(found):
        rates = found.polemap.sampled_rate
        return dataclasses.replace(found, polemap=dataclasses.replace(
            found.polemap, sampled_rate={True: rates[False], False: rates[False]}))

    assert not section.sampled_compensation([sampled_uncompensated(nominal), active]).holds
    assert not section.sampled_compensation([nominal, sampled_uncompensated(active)]).holds
    # An unstable point above the lowest D_adm.
    rates = active.polemap.sampled_rate[True].copy()
    rates[0, 1] = 0.01
    raised = dataclasses.replace(active, polemap=dataclasses.replace(
        active.polemap, sampled_rate={**active.polemap.sampled_rate, True: rates}))
    assert not section.sampled_compensation([nominal, raised]).holds


def test_sampled_at_1_khz_the_active_rest_state_is_unstable_at_the_lowest_d_adm():
    # The page's 21 x 21 grid has this point (M_adm 1.71 kg, D_adm 1 kg/s): its slowest
    # pair, -0.130 +/- 19.1j 1/s continuous, loses about omega^2 T / 2 of damping to the
    # zero-order hold. At twice the damping it stays stable.
    scenario = scenario_file(MANIFEST.stack.active_scenario)
    sampled = SampledSweep(AdmittanceSweep(scenario), scenario.simulation.control_period)
    m_adm = 1.7077149461898806
    assert 0.0 < sampled.rate_at(m_adm, 1.0, True) < 0.01
    assert sampled.rate_at(m_adm, 2.0, True) < -0.1
    poles = np.linalg.eigvals(sampled.sweep.linearize_at(m_adm, 1.0, True))
    slowest = poles[np.argmax(poles.real)]
    assert slowest.real == pytest.approx(-0.130, abs=0.002) and abs(slowest.imag) == pytest.approx(19.1, abs=0.1)


ARM = [f"right_arm{k}_joint" for k in range(1, 8)]


def _posture_stiffness(scenario, arm_stiffness, hierarchy):
    """The active scenario with the arm's posture stiffness (0: the torso impedance alone)
    and the hierarchy."""
    torso = "[torso1_joint, torso2_joint, torso3_joint"
    assignments = [f"impedance.nullspace.hierarchy={hierarchy}"]
    if arm_stiffness == 0:
        assignments += [f"impedance.nullspace.torso_joints={torso}]",
                        "impedance.nullspace.torso_stiffness=[50, 50, 50]",
                        "impedance.nullspace.torso_damping=[20, 20, 20]"]
    else:
        assignments += [f"impedance.nullspace.torso_joints={torso}, {', '.join(ARM)}]",
                        f"impedance.nullspace.torso_stiffness=[50, 50, 50{f', {arm_stiffness}' * 7}]"]
    return apply_overrides(copy.deepcopy(scenario), assignments)


@pytest.mark.parametrize("hierarchy", ["single", "strict"])
def test_without_a_posture_stiffness_on_the_arm_the_rest_state_leaves_d0(hierarchy):
    # The torso impedance holds the torso against the base, and nothing holds the base:
    # the body moves away from the hand until every pair is beyond d_0.
    scenario = _posture_stiffness(scenario_file(MANIFEST.stack.active_scenario), 0, hierarchy)
    distances, activation, _ = _distances_at_rest(scenario)
    assert distances.min() > activation
    assert distances.min() < activation + 0.01  # it stops where the push ends


def test_the_strict_rest_state_is_the_single_ones_with_the_force_scaled_by_d0_over_d():
    # docs/architecture.md, section 2: with the pair's activation a = (d_0 - d) / d_0 the
    # lower levels reach its coordinate with weight 1 - a = d / d_0, so at a strict rest
    # state the single projection rests with the force k (d_0 - d) d_0 / d.
    base = scenario_file(MANIFEST.stack.active_scenario)
    strict = _posture_stiffness(base, 200, "strict")
    distances, activation, q = _distances_at_rest(strict)
    d = distances.min()
    assert d < activation and np.sum(distances < activation) == 1
    gain = strict.impedance.nullspace.self_collision.gain

    def single_drift(collision_gain):
        single = _posture_stiffness(base, 200, "single")
        single.impedance.nullspace.self_collision.gain = collision_gain
        loop = build_closed_loop(single)
        return drift(loop, held_context(loop, q))

    assert single_drift(gain * activation / d) < 1e-8
    assert single_drift(gain) > 1e-3  # the unscaled force does not rest there


def test_the_held_context_is_the_posture_with_zero_velocities():
    # The strict stack of justin_stack.yaml at the active scenario's posture (the hand
    # 5 cm from the chest), held there: with the avoidance pushing it is no rest state.
    hand_at_chest = scenario_file(MANIFEST.stack.active_scenario).robot.posture
    scenario = scenario_file(MANIFEST.stack.scenario)
    scenario.robot.posture = list(hand_at_chest)
    loop = build_closed_loop(scenario)
    context = held_context(loop)
    plant_context = loop.plant.GetMyContextFromRoot(context)
    # The posture as the model resolves it (the passive torso joint from its leaders).
    np.testing.assert_array_equal(loop.plant.GetPositions(plant_context), loop.robot.posture)
    np.testing.assert_allclose(loop.robot.posture, hand_at_chest, rtol=0, atol=1e-3)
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
    assert "avoidance acting" in entry.caption and "a rest state" in entry.caption


def test_e1_to_e3_run_with_the_stack_and_without_it_with_the_same_claims():
    experiments = {e.scenario: e for e in MANIFEST.experiments.experiments}
    stack = scenario_file(MANIFEST.stack.scenario).impedance.nullspace
    for name in ("justin_e1.yaml", "justin_e2.yaml", "justin_e3.yaml"):
        stacked, plain = experiments[name], experiments[name.replace(".yaml", "_no_stack.yaml")]
        assert stacked.claims == plain.claims and stacked.linearize == plain.linearize
        assert [run.key for run in stacked.extra_runs] == [run.key for run in plain.extra_runs]
        assert not stacked.platforms and plain.platforms == ("ideal",)
        # The experiment's own file has the stack on, as justin_stack.yaml sets it.
        scenario = scenario_file(name)
        nullspace = scenario.impedance.nullspace
        assert nullspace.hierarchy == "strict" and nullspace.self_collision.gain == stack.self_collision.gain > 0
        # The variant without it differs in the switch and the description only.
        nullspace.hierarchy, nullspace.self_collision.gain = "single", 0.0
        without = scenario_file(plain.scenario)
        assert "without the null-space stack" in without.description
        scenario.description = without.description
        assert scenario == without
    touch = experiments["justin_e3_no_stack.yaml"].extra_runs[0]
    assert "impedance.nullspace.hierarchy=single" in touch.overrides
    assert scenario_file(touch.scenario).impedance.nullspace.hierarchy == "strict"
