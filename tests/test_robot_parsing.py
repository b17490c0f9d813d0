"""A stock ROS URDF loads as data (issue 12): one small fixture per problem in tests/fixtures/."""

from pathlib import Path

import numpy as np
import pytest

from pydrake.geometry import GeometrySet, Role
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import PrismaticJoint, RevoluteJoint, SpatialInertia

from robot_runs import scene_plant
from wbimp_drake.analysis.polemap import compute_polemap
from wbimp_drake.common.errors import ConfigError
from wbimp_drake.robot import joint_edits, parsing
from wbimp_drake.robot.config import RobotBaseConfig, RobotConfig
from wbimp_drake.robot.model import RobotPlants
from wbimp_drake.scenario.loading import load_scenario
from wbimp_drake.scenario.schema import GridConfig, Scenario

FIXTURES = Path(__file__).parent / "fixtures"
POSTURE = {"shoulder_pitch_joint": 0.6, "elbow_joint": 0.9}


def fixture_robot(name, **fields):
    """The fixture arm mounted on a planar base, its finger locked."""
    values = dict(
        model=str(FIXTURES / f"{name}.urdf"),
        base=RobotBaseConfig(kind="planar", link="base_footprint"),
        locked_joints=["finger_joint"],
        tcp_frame="tcp",
        posture_by_joint=dict(POSTURE),
    )
    values.update(fields)
    return RobotConfig(**values)


def fixture_scenario(robot):
    scenario = Scenario()
    scenario.robot = robot
    scenario.admittance.mass = [2.0, 2.0, 1.0]
    scenario.admittance.damping = [10.0, 10.0, 5.0]
    scenario.impedance.translation_axes = "xyz"
    scenario.impedance.rotation = False
    scenario.impedance.stiffness = [200.0, 200.0, 200.0]
    scenario.impedance.joint_damping = [1.0, 1.0, 1.0]
    scenario.polemap.m_adm = GridConfig(lo=0.5, hi=20.0, n=4, log=True)
    scenario.polemap.d_adm = GridConfig(lo=1.0, hi=50.0, n=4, log=True)
    return scenario.validate()


def test_no_base_model_is_refused_with_what_to_do():
    config = fixture_robot("no_base", base=RobotBaseConfig(), base_joints=["base_planar"])
    with pytest.raises(ConfigError, match="quaternions.*robot.base"):
        RobotPlants(config)


def test_planar_base_mounts_the_root_link():
    plants = RobotPlants(fixture_robot("no_base"))
    plant, model = plants.float_plant, plants.model
    assert model.num_base == 3
    assert model.joint_names[:4] == ("base_planar",) * 3 + ("shoulder_yaw_joint",)
    joint = plant.GetJointByName("base_planar")
    assert joint.type_name() == "planar"
    assert joint.parent_body().name() == "world"
    assert joint.child_body().name() == "base_footprint"


@pytest.mark.parametrize("link, match", [
    ("base_footprnt", "no link 'base_footprnt'.*closest links: base_footprint"),
    ("base_link", "'base_link' is not the root link"),
])
def test_planar_base_needs_the_root_link(link, match):
    with pytest.raises(ConfigError, match=match):
        RobotPlants(fixture_robot("no_base", base=RobotBaseConfig(kind="planar", link=link)))


def test_ros_tags_are_collected_warnings(capsys, monkeypatch):
    monkeypatch.setattr(parsing, "_REPORTS", {})  # as in a fresh process
    config = fixture_robot("ros_tags")
    RobotPlants(config)
    RobotPlants(config)  # a second load says nothing new
    warnings = parsing.load_report(config).warnings
    for tag in ("'calibration'", "'safety_controller'", "<transmission>", "friction", "'type'"):
        assert any(tag in warning for warning in warnings), tag
    stderr = capsys.readouterr().err
    assert stderr.count("'calibration'") == 1
    assert all(line.startswith("wbimp: ") for line in stderr.splitlines())


def test_bad_inertia_names_the_link_and_the_option():
    with pytest.raises(ConfigError, match="link 'base_link'.*robot.repair_inertias: true"):
        RobotPlants(fixture_robot("bad_inertia"))


def test_repaired_inertia_is_reported_before_and_after():
    config = fixture_robot("bad_inertia", repair_inertias=True)
    plants = RobotPlants(config)
    (repair,) = parsing.load_report(config).repaired_inertias
    assert repair["link"] == "base_link"
    np.testing.assert_allclose(repair["before"]["inertia"], [0.1, 0.1, 1.0, 0, 0, 0], atol=1e-12)
    after = plants.float_plant.GetBodyByName("base_link").default_rotational_inertia()
    assert after.CouldBePhysicallyValid()
    np.testing.assert_allclose(repair["after"]["mass"], 20.0, rtol=1e-12)



def test_another_packages_uris_resolve_through_robot_packages(tmp_path, monkeypatch):
    monkeypatch.setenv("WBIMP_MESH_CACHE", str(tmp_path))
    with pytest.raises(ConfigError, match="fixture_meshes.*robot.packages"):
        scene_plant(fixture_robot("other_package"))
    config = fixture_robot(
        "other_package", packages={"fixture_meshes": str(FIXTURES / "fixture_meshes")}
    )
    plant, _ = scene_plant(config)
    assert plant.num_positions() == 6
    with pytest.raises(ConfigError, match=r"robot.packages\['x'\]: no such folder"):
        RobotPlants(fixture_robot("other_package", packages={"x": "/no/such/folder"}))


def test_installed_description_packages_are_found():
    packages = parsing.installed_packages()
    assert "example-robot-data" in packages
    assert (Path(packages["example-robot-data"]) / "robots" / "tiago_description").is_dir()


def test_stl_meshes_load_without_collision_geometry_and_convert_for_meshcat(tmp_path, monkeypatch):
    monkeypatch.setenv("WBIMP_MESH_CACHE", str(tmp_path))
    _, scene_graph = scene_plant(fixture_robot("stl_meshes"))
    inspector = scene_graph.model_inspector()
    frames = GeometrySet(inspector.GetAllFrameIds())
    assert not inspector.GetGeometryIds(frames, Role.kProximity)
    (visual,) = inspector.GetGeometryIds(frames, Role.kIllustration)
    shape = inspector.GetShape(visual)
    assert shape.extension() == ".obj"
    assert Path(shape.source().path()).parent.parent == tmp_path
    np.testing.assert_allclose(shape.scale3(), 2.0, rtol=0)


def test_locked_joints_are_welded_at_their_posture_value():
    config = fixture_robot(
        "no_base", posture_by_joint={**POSTURE, "finger_joint": 0.7}, locked_joints=["fing*"]
    )
    plants = RobotPlants(config)
    plant = plants.float_plant
    assert plant.GetJointByName("finger_joint").type_name() == "weld"
    context = plant.CreateDefaultContext()
    X = plant.CalcRelativeTransform(
        context, plant.GetFrameByName("forearm"), plant.GetFrameByName("finger")
    )
    angle_axis = X.rotation().ToAngleAxis()
    np.testing.assert_allclose(angle_axis.angle(), 0.7, atol=1e-12)
    np.testing.assert_allclose(angle_axis.axis(), [1, 0, 0], atol=1e-12)
    assert "finger_joint" not in plants.model.joint_names
    assert parsing.load_report(config).locked_joints == (("finger_joint", 0.7),)
    with pytest.raises(ConfigError, match="'thumb_joint' matches no joint.*finger_joint"):
        RobotPlants(fixture_robot("no_base", locked_joints=["thumb_joint"]))


def test_a_locked_joint_is_welded_where_its_value_puts_the_child():
    plant = MultibodyPlant(0.0)
    slider, wheel = (plant.AddRigidBody(name, SpatialInertia.SolidSphereWithMass(1.0, 0.1))
                     for name in ("slider", "wheel"))
    prismatic = plant.AddJoint(PrismaticJoint(
        "slide", plant.world_frame(), slider.body_frame(), [0.0, 0.6, 0.8]))
    revolute = plant.AddJoint(RevoluteJoint(
        "turn", slider.body_frame(), wheel.body_frame(), [0.0, 0.0, 1.0]))
    np.testing.assert_allclose(joint_edits._joint_pose(prismatic, 0.5).translation(), [0, 0.3, 0.4], atol=1e-15)
    np.testing.assert_allclose(
        joint_edits._joint_pose(revolute, 0.25).rotation().ToAngleAxis().angle(), 0.25, atol=1e-15)


def test_an_unknown_base_kind_is_one_line():
    config = RobotConfig(model="x.urdf", base=RobotBaseConfig(kind="holonomic", link="base"))
    with pytest.raises(ConfigError, match=r"^robot.base.kind must be one of '', 'planar', got 'holonomic'$"):
        joint_edits.mount_base(MultibodyPlant(0.0), config)


def test_posture_by_joint_follows_the_plant_order():
    plants = RobotPlants(fixture_robot("no_base"))
    np.testing.assert_allclose(plants.model.posture, [0, 0, 0, 0, 0.6, 0.9], atol=0)
    with pytest.raises(ConfigError, match="no coordinate 'elbow'.*closest coordinates: elbow_joint"):
        RobotPlants(fixture_robot("no_base", posture_by_joint={"elbow": 0.1}))


def test_torque_limits_come_from_the_urdf_and_the_scenario_overrides():
    plants = RobotPlants(fixture_robot("no_base"))
    np.testing.assert_allclose(plants.model.torque_limits, [60, 60, 30], rtol=0)
    plants = RobotPlants(fixture_robot("no_base", torque_limits={"elbow_joint": 12.0}))
    np.testing.assert_allclose(plants.model.torque_limits, [60, 60, 12], rtol=0)


def test_gravity_over_the_limit_is_refused_naming_the_joint_and_both_numbers():
    with pytest.raises(ConfigError, match="6.16 Nm at joint 'shoulder_pitch_joint', over its torque limit of 5 Nm"):
        RobotPlants(fixture_robot("gravity_over_limit"))
    # Upright, the arm holds itself.
    RobotPlants(fixture_robot("gravity_over_limit", posture_by_joint={"elbow_joint": 0.0}))


def test_joint_damping_does_not_break_the_pole_map():
    polemap = compute_polemap(fixture_scenario(fixture_robot("joint_damping")), show_progress=False)
    assert polemap.unstable_share(True) == 0.0
    assert polemap.unstable_share(False) > 0.0


def test_missing_tcp_frame_lists_close_matches():
    with pytest.raises(ConfigError, match="no frame 'tpc'.*closest frames: tcp"):
        RobotPlants(fixture_robot("no_base", tcp_frame="tpc"))


def _write(path, text):
    path.write_text(text)
    return path


def test_extends_is_relative_chainable_and_refuses_cycles(tmp_path):
    (tmp_path / "sub").mkdir()
    _write(tmp_path / "base.yaml", "description: base\nadmittance: {mass: [3.0], damping: [7.0]}\n")
    _write(tmp_path / "sub" / "middle.yaml", "extends: ../base.yaml\nadmittance: {damping: [9.0]}\n")
    leaf = _write(tmp_path / "leaf.yaml", "extends: sub/middle.yaml\ndescription: leaf\n")
    scenario = load_scenario(leaf)
    assert scenario.description == "leaf"
    assert scenario.admittance.mass == [3.0]
    assert scenario.admittance.damping == [9.0]
    assert scenario.extends == ""
    _write(tmp_path / "a.yaml", "extends: b.yaml\n")
    _write(tmp_path / "b.yaml", "extends: a.yaml\n")
    with pytest.raises(ConfigError, match=r"makes a cycle \(a.yaml -> b.yaml -> a.yaml\)"):
        load_scenario(tmp_path / "a.yaml")
    with pytest.raises(ConfigError, match="extends: no such file"):
        load_scenario(_write(tmp_path / "c.yaml", "extends: nothing.yaml\n"))


def test_snapshots_draw_no_segment_to_links_welded_to_the_base():
    from wbimp_drake.output.plots import drawn_links

    plant = RobotPlants(fixture_robot("no_base")).float_plant
    children = [child.name() for _, child in drawn_links(plant)]
    assert children == ["shoulder_link", "upper_arm", "forearm", "tcp", "finger"]
    assert "caster_link" not in children  # welded 0.3 m behind the base


def test_a_missing_description_package_says_how_to_install_it(monkeypatch):
    monkeypatch.setattr(parsing, "installed_packages", lambda: {})
    config = RobotConfig(model="package://example-robot-data/robots/tiago_description/robots/tiago.urdf")
    with pytest.raises(ConfigError, match=r"unknown package 'example-robot-data' \(install it: pip install"):
        RobotPlants(config)


def test_package_folders_are_relative_to_the_scenario_file(tmp_path):
    (tmp_path / "sub" / "meshes").mkdir(parents=True)
    scenario_file = _write(
        tmp_path / "sub" / "arm.yaml", "robot: {packages: {meshes: meshes, up: .., at: /tmp}}\n"
    )
    packages = load_scenario(scenario_file).robot.packages
    assert packages == {
        "meshes": str(tmp_path / "sub" / "meshes"), "up": str(tmp_path), "at": "/tmp"}
