import dataclasses

import pytest

from wbimp_drake.loop.closed_loop import build_closed_loop
from wbimp_drake.common.errors import ConfigError
from wbimp_drake.robot.config import RobotConfig
from wbimp_drake.scenario.loading import dump_scenario, load_scenario, preset, shipped_scenario
from wbimp_drake.scenario.schema import GridConfig, Scenario, parse_grid


def write(tmp_path, text):
    path = tmp_path / "scenario.yaml"
    path.write_text(text)
    return path


def test_defaults_are_the_linear_robot():
    scenario = load_scenario()
    assert scenario.robot.base_joints == ["r"]
    assert scenario.impedance.stiffness == [1.0]
    shipped = preset("linear3dof")
    assert (shipped.robot, shipped.admittance, shipped.impedance) == (
        scenario.robot, scenario.admittance, scenario.impedance)


def test_experiment_files_take_their_preset():
    e3 = load_scenario(shipped_scenario("justin_e3.yaml"))
    justin = preset("justin")
    assert e3.admittance.mass == [3.0, 3.0, 1.0]
    assert e3.robot == justin.robot
    # E3 extends justin_stack.yaml, the preset with the whole null-space stack on.
    assert e3.impedance == load_scenario(shipped_scenario("justin_stack.yaml")).impedance
    assert e3.impedance.nullspace.hierarchy != justin.impedance.nullspace.hierarchy
    assert e3.simulation.plot_joint == "torso2_joint"  # kept from the preset
    assert e3.simulation.duration == 10.0  # the file's own (the preset says 6.0)


def test_a_file_overrides_only_what_it_names(tmp_path):
    scenario = load_scenario(write(tmp_path, "admittance:\n  mass: [2.5]\n"))
    assert scenario.admittance.mass == [2.5]
    assert scenario.admittance.damping == Scenario().admittance.damping


def test_resolved_scenario_round_trips(tmp_path):
    scenario = Scenario()
    scenario.polemap.m_adm = GridConfig(lo=0.2, hi=3.0, n=7, log=True)
    path = tmp_path / "resolved.yaml"
    dump_scenario(scenario, path)
    assert load_scenario(path) == scenario


def test_the_shipped_fig4_scenario_loads():
    from importlib import resources

    path = resources.files("wbimp_drake.diagrams") / "fig4_linear3dof.yaml"
    scenario = load_scenario(str(path))
    assert scenario.polemap.m_adm.log


@pytest.mark.parametrize(
    "text, match",
    [
        ("admitance:\n  mass: [1.0]\n", r"unknown scenario key 'admitance'"),
        ("admittance:\n  masss: [1.0]\n", r"unknown scenario key 'admittance.masss'"),
        ("polemap:\n  m_adm: {lo: 1, hi: 2, n: 3, step: 1}\n", r"unknown scenario key 'polemap.m_adm.step'"),
        ("admittance:\n  mass: [0.0]\n", r"admittance.mass\[0\] must be > 0, got 0.0"),
        ("admittance:\n  mass: [-2.0]\n", r"admittance.mass\[0\] must be > 0, got -2.0"),
        ("admittance:\n  damping: [-0.5]\n", r"admittance.damping\[0\] must be >= 0, got -0.5"),
        ("admittance:\n  mass: [.nan]\n", r"admittance.mass\[0\] must be finite, got nan"),
        ("admittance:\n  damping: [.inf]\n", r"admittance.damping\[0\] must be finite, got inf"),
        ("impedance:\n  stiffness: [-1.0]\n", r"impedance.stiffness\[0\] must be > 0, got -1.0"),
        ("platform:\n  kind: wobbly\n", r"platform.kind must be one of ideal, lag, type12, got 'wobbly'"),
        ("polemap:\n  m_adm: {lo: 2, hi: 1, n: 3}\n", r"polemap.m_adm: hi must be >= lo"),
        ("admittance:\n  mass: heavy\n", r"a value has the wrong type"),
        ("- just\n- a list\n", r"a scenario file must be a mapping"),
        ("admittance: {mass: [1.0\n", r"not valid YAML"),
    ],
)
def test_bad_scenarios_name_the_field(tmp_path, text, match):
    with pytest.raises(ConfigError, match=match):
        load_scenario(write(tmp_path, text))


def test_missing_file_is_named(tmp_path):
    with pytest.raises(ConfigError, match="scenario file not found"):
        load_scenario(tmp_path / "nope.yaml")


@pytest.mark.parametrize(
    "robot, match",
    [
        (RobotConfig(tcp_frame="hand"), r"robot.tcp_frame: no frame 'hand' in the model"),
        (RobotConfig(base_joints=["wheel"]), r"robot.base_joints: no joint 'wheel' in the model"),
        (RobotConfig(base_joints=["q1"]), r"joint 'q1' has coordinates starting at 1, expected 0"),
        (RobotConfig(posture=[0.0, 1.0]), r"robot.posture must have 3 entries"),
        (RobotConfig(model="/no/such/robot.urdf"), r"robot.model: no such file"),
        (
            RobotConfig(model="package://wbimp_models/linear3dof/missing.urdf"),
            r"robot.model 'package://wbimp_models/linear3dof/missing.urdf': .* does not exist",
        ),
    ],
)
def test_bad_robots_name_the_field(robot, match):
    with pytest.raises(ConfigError, match=match):
        build_closed_loop(dataclasses.replace(Scenario(), robot=robot))


def test_a_robot_file_that_does_not_parse(tmp_path):
    path = tmp_path / "broken.urdf"
    path.write_text("<robot name='x'><link name='a'></robot>")
    with pytest.raises(ConfigError, match=r"robot.model .* is not valid XML"):
        build_closed_loop(dataclasses.replace(Scenario(), robot=RobotConfig(model=str(path))))


def test_admittance_size_must_match_the_base():
    scenario = Scenario()
    scenario.admittance.mass = [1.0, 1.0]
    scenario.admittance.damping = [1.0, 1.0]
    with pytest.raises(ConfigError, match=r"one entry per base coordinate \(1\), got 2"):
        build_closed_loop(scenario)


@pytest.mark.parametrize(
    "text, match",
    [
        ("1:2", r"--m-adm must be LO:HI:N, got '1:2'"),
        ("1:2:3:4", r"must be LO:HI:N"),
        ("a:2:3", r"must be LO:HI:N with numbers, got 'a:2:3'"),
        ("1:2:2.5", r"must be LO:HI:N with numbers"),
        ("0:2:3", r"--m-adm.lo must be a finite number > 0, got 0.0"),
        ("1:nan:3", r"--m-adm.hi must be a finite number > 0, got nan"),
        ("1:2:0", r"--m-adm.n must be a whole number >= 1, got 0"),
    ],
)
def test_malformed_grids(text, match):
    with pytest.raises(ConfigError, match=match):
        parse_grid(text, "--m-adm")


def test_grid_values():
    assert list(parse_grid("1:3:3", "g").values()) == [1.0, 2.0, 3.0]
    assert parse_grid("1:100:3", "g", log=True).values()[1] == pytest.approx(10.0)


def test_an_empty_file_is_the_defaults(tmp_path):
    assert load_scenario(write(tmp_path, "")) == Scenario()
    assert load_scenario(write(tmp_path, "# nothing but a comment\n")) == Scenario()


def test_every_shipped_scenario_loads():
    from wbimp_drake.scenario.schema import PlatformScenario

    names = sorted(p.name for p in shipped_scenario("justin.yaml").parent.glob("*.yaml")
                   if not p.name.startswith("sweep_"))
    assert len(names) >= 10
    for name in names:
        scenario = load_scenario(shipped_scenario(name))
        assert isinstance(scenario, PlatformScenario) == (scenario.study == "platform"), name


def test_a_relative_model_is_relative_to_the_scenario_file(tmp_path, monkeypatch):
    import shutil

    from wbimp_drake.robot.model import models_directory

    (tmp_path / "robots").mkdir()
    shutil.copy(models_directory() / "linear3dof" / "linear3dof.urdf", tmp_path / "robots" / "r.urdf")
    path = write(tmp_path, "robot:\n  model: robots/r.urdf\n")
    monkeypatch.chdir(tmp_path.parent)  # not the file's directory
    scenario = load_scenario(path)
    assert scenario.robot.model == str(tmp_path / "robots" / "r.urdf")
    build_closed_loop(scenario)  # and it loads


def test_a_zero_mass_link_on_a_moving_joint_is_named(tmp_path):
    from wbimp_drake.robot.model import RobotPlants, models_directory

    text = (models_directory() / "linear3dof" / "linear3dof.urdf").read_text()
    head, tail = text.split('<link name="body2">')
    tail = tail.replace('<mass value="1.0"/>', '<mass value="0.0"/>', 1)
    urdf = tmp_path / "massless.urdf"
    urdf.write_text(head + '<link name="body2">' + tail)
    with pytest.raises(ConfigError, match=r"link 'body2' on joint 'q2' has no mass or inertia "
                       r"that the joint moves \(the mass matrix is singular at robot.posture\)"):
        RobotPlants(RobotConfig(model=str(urdf)))


def test_simulator_config_defaults_keep_the_integrators():
    from wbimp_drake.scenario.schema import PlatformScenario

    whole_body = Scenario().simulation
    assert (whole_body.simulator.integration_scheme, whole_body.max_step_size()) == ("runge_kutta2", 0.001)
    whole_body.control_period = 0.0
    assert whole_body.max_step_size() == 0.01
    platform = PlatformScenario().simulation.simulator
    assert (platform.integration_scheme, platform.max_step_size, platform.accuracy) == (
        "runge_kutta3", 0.1, 1e-5)


def test_a_resolved_platform_scenario_round_trips(tmp_path):
    circle = load_scenario(shipped_scenario("platform_circle.yaml"))
    path = tmp_path / "resolved.yaml"
    dump_scenario(circle, path)
    assert "robot:" not in path.read_text()  # a platform study has no robot to write
    assert load_scenario(path) == circle
