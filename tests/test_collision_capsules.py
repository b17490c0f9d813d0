"""wbimp_drake.robot.collision_capsules: capsules fitted to a URDF's own collision
geometry, their pairs, and `wbimp robot` listing them with their distances."""

import json

import numpy as np
import pytest

from pydrake.math import RigidTransform

from wbimp_drake import cli
from wbimp_drake.robot.collision_capsules import bounding_capsule, fitted_capsules
from wbimp_drake.robot.model import RobotPlants
from wbimp_drake.scenario.loading import load_scenario

from test_robot_report import FIXTURES, _scenario

# The fixture arm with collision elements: a box on the base, cylinders on the upper
# arm and the forearm, a sphere on the locked finger (inside the forearm's capsule).
COLLISIONS = {
    '<link name="base_link">': '<collision><origin xyz="0 0 0.05"/><geometry><box size="0.6 0.3 0.1"/>'
                               '</geometry></collision>',
    '<link name="upper_arm">': '<collision><origin xyz="0 0 0.2"/><geometry><cylinder radius="0.05" '
                               'length="0.4"/></geometry></collision>',
    '<link name="forearm">': '<collision><origin xyz="0 0 0.15"/><geometry><cylinder radius="0.04" '
                             'length="0.3"/></geometry></collision>',
    '<link name="finger">': '<collision><geometry><sphere radius="0.01"/></geometry></collision>',
}


def arm_scenario(tmp_path):
    """test_robot_report's arm scenario on the arm with collision elements, the
    forearm folded back over the base, the capsules from the model."""
    text = (FIXTURES / "no_base.urdf").read_text()
    for link, collision in COLLISIONS.items():
        assert link in text
        text = text.replace(link, link + collision)
    (tmp_path / "arm.urdf").write_text(text)
    path = _scenario(tmp_path)
    scenario = path.read_text().replace(str(FIXTURES / "no_base.urdf"), str(tmp_path / "arm.urdf"))
    scenario = scenario.replace("shoulder_pitch_joint: 0.6, elbow_joint: 0.9",
                                "shoulder_pitch_joint: 1.9, elbow_joint: 1.2")
    path.write_text(scenario + "  nullspace:\n    self_collision: {from_model: true}\n")
    return path


@pytest.mark.parametrize("seed", range(5))
def test_the_bounding_capsule_contains_every_ball_and_touches_one(seed):
    rng = np.random.default_rng(seed)
    centres = rng.normal(size=(30, 3)) * [0.3, 0.1, 0.05] + rng.normal(size=3)
    radii = rng.uniform(0.0, 0.05, 30)
    a, b, radius = bounding_capsule(centres, radii)
    along = b - a
    t = np.clip((centres - a) @ along / (along @ along), 0.0, 1.0)
    reach = np.linalg.norm(centres - a - t[:, None] * along, axis=1) + radii
    assert reach.max() <= radius + 1e-12
    np.testing.assert_allclose(reach.max(), radius, rtol=0, atol=1e-12)
    # Its segment lies along the centres' principal axis.
    axis = np.linalg.svd(centres - centres.mean(axis=0))[2][0]
    np.testing.assert_allclose(abs(along @ axis) / np.linalg.norm(along), 1.0, rtol=0, atol=1e-9)


def test_one_sphere_is_its_own_capsule():
    a, b, radius = bounding_capsule(np.array([[0.1, 0.2, 0.3]]), np.array([0.05]))
    np.testing.assert_allclose([a, b], [[0.1, 0.2, 0.3]] * 2, atol=1e-15)
    assert radius == 0.05


def test_the_arm_gets_a_capsule_per_element_on_its_moving_body_and_non_adjacent_pairs(tmp_path):
    scenario = load_scenario(arm_scenario(tmp_path))
    capsules, pairs = fitted_capsules(scenario.robot)
    by_name = {capsule.name: capsule for capsule in capsules}
    # The finger's sphere is inside the forearm's capsule; the base box is on the
    # moving base body, 0.1 m above it (base_footprint_joint), along its long axis.
    assert list(by_name) == ["base_link", "upper_arm", "forearm"]
    assert [capsule.body for capsule in capsules] == ["base_footprint", "upper_arm", "forearm"]
    base = by_name["base_link"]
    np.testing.assert_allclose(sorted([base.a, base.b]), [[-0.3, 0, 0.15], [0.3, 0, 0.15]], atol=1e-12)
    np.testing.assert_allclose(base.radius, np.hypot(0.15, 0.05), rtol=1e-12)
    forearm = by_name["forearm"]
    np.testing.assert_allclose(sorted([forearm.a, forearm.b]), [[0, 0, 0], [0, 0, 0.3]], atol=1e-12)
    np.testing.assert_allclose(forearm.radius, 0.04, rtol=1e-12)
    # upper_arm and forearm are one joint apart; the base two (the shoulder between).
    assert pairs == (("base_link", "upper_arm"), ("base_link", "forearm"))


def test_wbimp_robot_lists_the_pairs_and_their_distances(tmp_path, capsys):
    path = arm_scenario(tmp_path)
    assert cli.main(["robot", str(path), "--json"]) == 0
    found = json.loads(capsys.readouterr().out)["self_collision"]
    assert found["source"] == "the model's collision geometry"
    listed = {item["pair"]: item["distance"] for item in found["pairs"]}
    assert set(listed) == {"base_link-upper_arm", "base_link-forearm"}
    # Independently: the segments sampled densely in the world at the posture.
    scenario = load_scenario(path)
    capsules, _ = fitted_capsules(scenario.robot)
    plants = RobotPlants(scenario.robot)
    plant, context = plants.float_plant, plants.float_plant.CreateDefaultContext()
    plant.SetPositions(context, plants.model.posture)
    grid = np.linspace(0.0, 1.0, 2001)[:, None]

    def sampled(capsule):
        X_WB: RigidTransform = plant.GetBodyByName(capsule.body).EvalPoseInWorld(context)
        a, b = X_WB.multiply(np.array(capsule.a)), X_WB.multiply(np.array(capsule.b))
        return a + grid * (b - a)

    base = capsules[0]
    for other in capsules[2:] + capsules[1:2]:
        distance = np.linalg.norm(sampled(base)[:, None] - sampled(other)[None], axis=2).min()
        np.testing.assert_allclose(listed[f"base_link-{other.name}"], distance - base.radius - other.radius,
                                   rtol=0, atol=1e-3)
    assert cli.main(["robot", str(path)]) == 0
    text = capsys.readouterr().out
    assert "self-collision pairs (2, capsules from the model's collision geometry; gain 0" in text
    assert text.index("base_link-") < text.index("fastest closed-loop pole")


def test_from_model_with_capsules_listed_too_is_one_line(tmp_path, capsys):
    path = arm_scenario(tmp_path)
    path.write_text(path.read_text().replace(
        "self_collision: {from_model: true}",
        "self_collision: {from_model: true, capsules: [{name: a, body: forearm, radius: 0.1}]}"))
    assert cli.main(["robot", str(path)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "from_model takes the capsules and pairs from the model" in err[0]
