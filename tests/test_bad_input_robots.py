"""Robots that must not reach a study as they are: each fault is one line and exit 2,
or the documented behaviour (visual faults only warn).

The faults are made from tests/fixtures/no_base.urdf (a 3-joint arm on a planar
base) with one line changed, in tmp_path.
"""

from pathlib import Path

import pytest

from pydrake.geometry import GeometrySet, Role

from robot_runs import scene_plant
from wbimp_drake import cli
from wbimp_drake.common.errors import ConfigError
from wbimp_drake.loop.closed_loop import build_closed_loop
from wbimp_drake.robot import mass_check
from wbimp_drake.robot import parsing
from wbimp_drake.robot import posture_check
from wbimp_drake.robot import tcp_check
from wbimp_drake.robot import visual_faults
from wbimp_drake.robot.config import RobotBaseConfig, RobotConfig
from wbimp_drake.robot.model import RobotPlants
from wbimp_drake.scenario.loading import preset

FIXTURES = Path(__file__).parent / "fixtures"
NO_BASE = (FIXTURES / "no_base.urdf").read_text()
POSTURE = {"shoulder_pitch_joint": 0.6, "elbow_joint": 0.9}
KINOVA = "package://example-robot-data/robots/kinova_description/robots/kinova.urdf"
SCENARIO = """\
robot:
  model: {model}
  base: {{kind: planar, link: base_footprint}}
  locked_joints: [finger_joint]
  tcp_frame: tcp
  posture_by_joint: {{shoulder_pitch_joint: 0.6, elbow_joint: 0.9}}
admittance: {{mass: [2.0, 2.0, 1.0], damping: [10.0, 10.0, 5.0]}}
impedance: {{translation_axes: xyz, rotation: false, stiffness: [200, 200, 200],
            joint_damping: [1, 1, 1]}}
"""


def arm(tmp_path, old="", new="", name="arm.urdf"):
    """The fixture arm's URDF with ``old`` replaced by ``new`` (which must occur)."""
    assert old in NO_BASE
    path = tmp_path / name
    path.write_text(NO_BASE.replace(old, new, 1))
    return path


def robot(model, **fields):
    values = dict(model=str(model), base=RobotBaseConfig(kind="planar", link="base_footprint"),
                  locked_joints=["finger_joint"], tcp_frame="tcp", posture_by_joint=dict(POSTURE))
    values.update(fields)
    return RobotConfig(**values)


def scenario_file(tmp_path, model):
    path = tmp_path / "arm.yaml"
    path.write_text(SCENARIO.format(model=model))
    return path


def run_cli(capsys, *argv):
    """(exit code, stdout, stderr lines that are not the parser's warnings)."""
    code = cli.main(list(map(str, argv)))
    out, err = capsys.readouterr()
    return code, out, [line for line in err.splitlines() if not line.startswith("wbimp: ")]


def assert_one_line_refusal(capsys, argv, match):
    code, _, err = run_cli(capsys, *argv)
    assert code == 2
    assert len(err) == 1, err
    assert err[0].startswith("wbimp robot: error: ")
    assert match in err[0], err[0]



def _visuals(scene_graph):
    inspector = scene_graph.model_inspector()
    return inspector.GetGeometryIds(GeometrySet(inspector.GetAllFrameIds()), Role.kIllustration)


# Item 3: visual faults never block the analysis; parse errors name the file.

def test_kinova_material_defined_twice_loads_for_the_studies_with_a_warning(monkeypatch, tmp_path):
    monkeypatch.setenv("WBIMP_MESH_CACHE", str(tmp_path))
    monkeypatch.setattr(parsing, "_REPORTS", {})
    config = RobotConfig(model=KINOVA, base=RobotBaseConfig(kind="planar", link="base"),
                         base_joints=[], tcp_frame="j2s6s200_end_effector")
    plant, scene_graph = scene_plant(config)
    assert plant.num_positions() == 9
    assert len(_visuals(scene_graph)) > 6  # every link is still drawn
    warnings = parsing.load_report(config).warnings
    assert any("material 'carbon_fiber'" in w and "another colour" in w for w in warnings)


def test_a_missing_visual_mesh_is_left_out_of_the_drawing_with_a_warning(monkeypatch, tmp_path, capsys):
    monkeypatch.setenv("WBIMP_MESH_CACHE", str(tmp_path))
    model = arm(tmp_path, '<link name="tcp"/>',
                '<link name="tcp">\n  <visual><geometry><mesh filename="meshes/gone.obj"/></geometry>'
                '</visual>\n  <visual><geometry><box size="0.1 0.1 0.1"/></geometry></visual>\n</link>')
    _, scene_graph = scene_plant(robot(model))
    assert len(_visuals(scene_graph)) == 1  # the box, not the missing mesh
    (warning,) = [w for w in parsing.load_report(robot(model)).warnings if "gone.obj" in w]
    assert "link 'tcp' is not drawn" in warning
    # `wbimp robot` (whose pole builds the studies' loop) accepts it and says the same.
    monkeypatch.setattr(parsing, "_REPORTS", {})
    capsys.readouterr()
    assert cli.main(["robot", str(scenario_file(tmp_path, model))]) == 0
    assert capsys.readouterr().err.count("gone.obj") == 1


def test_visual_faults_keep_the_lines_where_they_were():
    text = ('<robot>\n<link name="a">\n<visual>\n<geometry><mesh filename="x.obj"/></geometry>\n'
            '</visual>\n</link>\n</robot>\n')
    fixed, warnings = visual_faults.without_visual_faults(text, lambda line: "a", lambda name: "/no/x.obj")
    assert fixed.count("\n") == text.count("\n")
    assert "<visual" not in fixed
    assert warnings == ("line 3: the visual of link 'a' is not drawn: no mesh file 'x.obj'",)


def test_a_parse_error_names_the_file_and_its_line(tmp_path):
    # The collision element makes the parser read a string: its errors must still name the file.
    model = arm(tmp_path, '<joint name="elbow_joint" type="revolute">',
                '<joint name="elbow_joint" type="twisting">')
    text = model.read_text().replace("<link name=\"tcp\"/>", '<link name="tcp"><collision><geometry>'
                                     '<box size="1 1 1"/></geometry></collision></link>')
    model.write_text(text)
    line = next(i for i, row in enumerate(text.splitlines(), 1) if "twisting" in row)
    with pytest.raises(ConfigError) as error:
        RobotPlants(robot(model))
    assert f"{model}:{line}" in str(error.value)
    assert "<literal-string>" not in str(error.value)


def test_a_binary_urdf_is_one_line(tmp_path, capsys):
    model = tmp_path / "arm.urdf"
    model.write_bytes(bytes(range(256)) * 4)
    assert_one_line_refusal(capsys, ["robot", scenario_file(tmp_path, model)], "is not a text file")


# Item 4: postures and locked values inside the limits, limits ordered, no NaN.

def test_every_joint_outside_its_limits_is_listed_in_one_error(tmp_path, capsys):
    path = scenario_file(tmp_path, FIXTURES / "no_base.urdf")
    path.write_text(path.read_text().replace(
        "{shoulder_pitch_joint: 0.6, elbow_joint: 0.9}",
        "{shoulder_pitch_joint: 2.5, elbow_joint: -3.0, finger_joint: 1.5}"))
    code, out, err = run_cli(capsys, "robot", path)
    assert code == 2 and len(err) == 1
    assert ("3 joints outside the position limits: shoulder_pitch_joint = 2.5 (limits [-2, 2]); "
            "elbow_joint = -3 (limits [-2.5, 2.5]); finger_joint (locked) = 1.5 (limits [0, 1])") in err[0]
    assert "shoulder_pitch_joint" in out  # the table is printed first


def test_limits_with_lower_above_upper_are_listed(tmp_path):
    model = arm(tmp_path, 'lower="-2.5" upper="2.5"', 'lower="2.5" upper="-2.5"')
    model.write_text(model.read_text().replace(
        '<limit lower="0" upper="1"', '<limit lower="1" upper="0"'))
    with pytest.raises(ConfigError, match=r"lower > upper: elbow_joint \[2.5, -2.5\]; "
                                          r"finger_joint \[1, 0\]$"):
        RobotPlants(robot(model))


def test_a_nan_on_a_locked_joint_is_refused():
    config = robot(FIXTURES / "no_base.urdf", locked_joints=["finger_joint", "elbow_joint"],
                   posture_by_joint={"elbow_joint": float("nan"), "finger_joint": float("inf")})
    with pytest.raises(ConfigError, match=r"must be finite, got robot.posture_by_joint\['elbow_joint'\] "
                                          r"= nan, robot.posture_by_joint\['finger_joint'\] = inf$"):
        RobotPlants(config)


# Item 5: the gravity table even when the posture fails; the posture fields.

def test_the_gravity_table_is_shown_and_every_joint_over_its_limit_named(tmp_path, capsys):
    model = arm(tmp_path, 'effort="60" velocity="1"/>\n  </joint>\n  <link name="upper_arm">',
                'effort="1" velocity="1"/>\n  </joint>\n  <link name="upper_arm">')
    model.write_text(model.read_text().replace('effort="30"', 'effort="0.5"'))
    code, out, err = run_cli(capsys, "robot", scenario_file(tmp_path, model))
    assert code == 2 and len(err) == 1
    assert out.count("<- over the limit") == 2
    assert "at joint 'shoulder_pitch_joint', over its torque limit of 1 Nm" in err[0]
    assert "at joint 'elbow_joint', over its torque limit of 0.5 Nm" in err[0]


def test_no_posture_written_does_not_print_the_default():
    config = robot(FIXTURES / "no_base.urdf", posture_by_joint={})
    with pytest.raises(ConfigError, match=r"^robot.posture is not given \(the model has 6") as error:
        RobotPlants(config)
    assert "0.5" not in str(error.value)


def test_posture_and_posture_by_joint_together_are_refused():
    config = robot(FIXTURES / "no_base.urdf", posture=[0, 0, 0, 0, 0.6, 0.9])
    with pytest.raises(ConfigError, match="robot.posture .* and robot.posture_by_joint are both set"):
        RobotPlants(config)


# Item 6: masses.

@pytest.mark.parametrize("mass", ["-1", "0"])
def test_a_nonpositive_mass_on_a_moving_link_is_refused(tmp_path, mass):
    model = arm(tmp_path, '<mass value="1"/><inertia ixx="0.008"', f'<mass value="{mass}"/><inertia ixx="0.008"')
    with pytest.raises(ConfigError, match=f"link 'forearm' has mass {mass} kg: a link that a joint moves"):
        RobotPlants(robot(model))


def test_only_links_that_a_joint_moves_need_a_mass():
    plants = RobotPlants(preset("linear3dof").robot)
    plant, config = plants.float_plant, plants.model.config
    mass_check.check_moving_masses(plant, config, {"world_anchor": -1.0})  # welded to the world
    with pytest.raises(ConfigError, match="link 'body1' has mass -1 kg"):
        mass_check.check_moving_masses(plant, config, {"body1": -1.0, "world_anchor": -1.0})


def test_a_huge_mass_is_blamed_on_its_own_link(tmp_path):
    model = arm(tmp_path, '<mass value="20"/>', '<mass value="1e15"/>')
    with pytest.raises(ConfigError, match="link 'base_link' has mass 1e\\+15 kg"):
        RobotPlants(robot(model))
    # A massless moving link is still named as such.
    model = arm(tmp_path, '<mass value="1"/><inertia ixx="0.008" iyy="0.008" izz="0.001"',
                '<mass value="0"/><inertia ixx="0" iyy="0" izz="0"')
    model.write_text(model.read_text().replace('<mass value="0.05"/>', '<mass value="0"/>').replace(
        'ixx="1.66667e-05" iyy="1.66667e-05" izz="3.33333e-06"', 'ixx="0" iyy="0" izz="0"'))
    with pytest.raises(ConfigError, match="link 'forearm' on joint 'elbow_joint' has no mass"):
        RobotPlants(robot(model))


# Item 7: a TCP that nothing moves.

@pytest.mark.parametrize("frame", ["base_link", "caster_link"])
def test_a_tcp_on_the_base_is_refused_naming_the_axes(tmp_path, capsys, frame):
    assert_one_line_refusal(
        capsys, ["robot", scenario_file(tmp_path, FIXTURES / "no_base.urdf"),
                 "--set", f"robot.tcp_frame={frame}"],
        f"no upper-body joint moves '{frame}' along x, y, z")


def test_translation_axes_the_robot_cannot_move_are_refused_by_the_studies():
    scenario = preset("linear3dof")
    scenario.impedance.translation_axes = "xz"
    scenario.impedance.stiffness = [1.0, 1.0]
    with pytest.raises(ConfigError, match="moves 'tcp' along z "):
        build_closed_loop(scenario)
    plants = RobotPlants(scenario.robot)
    assert tcp_check.immovable_axes(plants.float_plant, plants.model, "x", False) == []


# Item 8: the smaller faults.

def test_parser_warnings_are_printed_once(tmp_path, capsys, monkeypatch):
    monkeypatch.setattr(parsing, "_REPORTS", {})
    path = scenario_file(tmp_path, FIXTURES / "ros_tags.urdf")
    assert cli.main(["robot", str(path)]) == 0
    out, err = capsys.readouterr()
    assert err.count("'calibration'") == 1
    assert "'calibration'" not in out
    assert "parser warnings: " in out


def test_a_platform_scenario_has_no_robot_to_describe(capsys):
    platform = Path(__file__).parents[1] / "diagrams" / "platform_circle.yaml"
    assert_one_line_refusal(capsys, ["robot", platform], "platform-only scenario: it has no robot")


def test_suggest_posture_options_alone_are_refused(tmp_path, capsys):
    path = scenario_file(tmp_path, FIXTURES / "no_base.urdf")
    assert_one_line_refusal(capsys, ["robot", path, "--write", tmp_path / "x.yaml"],
                            "--write and --tcp-at go with --suggest-posture")
    assert not (tmp_path / "x.yaml").exists()


def test_a_base_joint_named_as_an_existing_joint_is_refused(tmp_path, capsys):
    assert_one_line_refusal(
        capsys, ["robot", scenario_file(tmp_path, FIXTURES / "no_base.urdf"),
                 "--set", "robot.base.joint=elbow_joint"],
        "robot.base.joint: the model already has a joint 'elbow_joint'")


def test_outside_limits_formats_the_joint_and_its_limits():
    assert posture_check.outside_limits("a", 0.5, 0.0, 1.0) is None
    assert posture_check.outside_limits("a", 1.0 + 1e-12, 0.0, 1.0) is None
    assert posture_check.outside_limits("a", -0.1, 0.0, 1.0) == "a = -0.1 (limits [0, 1])"
