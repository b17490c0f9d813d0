"""Wiping a pane (environment/wiping.py): the pane bounds the contact, the meander's
corners and timing, the share wiped by hand, the window scenario's checks."""

import numpy as np
import pytest

from pydrake.autodiffutils import AutoDiffXd

from wbimp_drake.common.errors import ConfigError
from wbimp_drake.environment.config import EnvironmentConfig, SurfaceConfig, WipingConfig
from wbimp_drake.environment.contact import surface_force
from wbimp_drake.environment.wiping import (
    contact_line,
    meander_breaks,
    meander_corners,
    meander_end,
    meander_source,
    wiped_share,
    wiping_summary,
)
from wbimp_drake.scenario.loading import load_scenario

PANE = SurfaceConfig(point=[1.0, 0.0, 1.0], normal=[1.0, 0.0, 0.0], stiffness=2000.0, damping=50.0,
                     size=[1.6, 1.0])
WIPING = WipingConfig(lanes=4, wiper_radius=0.15, speed=0.4, start=0.5)


def test_a_wall_has_its_width_along_the_floor():
    u, v = PANE.axes()
    np.testing.assert_allclose(u, [0.0, 1.0, 0.0], atol=1e-15)
    np.testing.assert_allclose(v, [0.0, 0.0, 1.0], atol=1e-15)
    u, v = SurfaceConfig(normal=[0.0, 0.0, -1.0]).axes()  # a table top
    assert abs(u @ v) < 1e-15 and abs(u[2]) < 1e-15 and abs(v[2]) < 1e-15


def test_the_pane_bounds_the_contact():
    axes, half = np.array(PANE.axes()), PANE.half_size()
    point, normal, v = np.array(PANE.point), PANE.unit_normal(), np.zeros(3)
    inside = point + [0.01, 0.79, -0.49]  # 1 cm deep, within the pane
    np.testing.assert_allclose(surface_force(inside, v, point, normal, 2000.0, 50.0, (axes, half)),
                               [-20.0, 0.0, 0.0], atol=1e-12)
    for off in ([0.01, 0.81, 0.0], [0.01, 0.0, -0.51]):  # past the pane's side, its bottom
        assert not np.any(surface_force(point + off, v, point, normal, 2000.0, 50.0, (axes, half)))
        assert np.any(surface_force(point + off, v, point, normal, 2000.0, 50.0))  # unbounded


def test_meander_corners_are_inset_by_the_wiper_at_the_start_depth():
    start = np.array([1.02, 0.1, 1.2])
    corners = meander_corners(PANE, WIPING, start)
    np.testing.assert_allclose(corners[0], start)
    np.testing.assert_allclose(corners[1:, 0], 1.02)  # 2 cm behind the surface throughout
    # Lanes from the top, left to right and back, 0.15 m inside the 1.6 x 1.0 pane.
    np.testing.assert_allclose(corners[1:, 1], [-0.65, 0.65, 0.65, -0.65, -0.65, 0.65, 0.65, -0.65])
    lanes = np.linspace(1.35, 0.65, 4)
    np.testing.assert_allclose(corners[1:, 2], np.repeat(lanes, 2))
    breaks = meander_breaks(corners, WIPING)
    assert breaks[0] == 0.5
    np.testing.assert_allclose(breaks[2] - breaks[1], 1.3 / 0.4)  # one lane at 0.4 m/s


def test_meander_source_rests_at_each_corner_and_converts():
    start_pose = np.r_[1.02, 0.1, 1.2, 1.0, 0.0, 0.0, 0.0]
    environment = EnvironmentConfig(surface=PANE, wiping=WIPING)
    source = meander_source(start_pose, environment)
    corners = meander_corners(PANE, WIPING, start_pose[:3])
    breaks = meander_breaks(corners, WIPING)
    context = source.CreateDefaultContext()
    for time, corner in zip(breaks, corners):
        context.SetTime(time)
        np.testing.assert_allclose(source.get_output_port().Eval(context), np.r_[corner, start_pose[3:]],
                                   atol=1e-12)
    middle = 0.5 * (breaks[1] + breaks[2])
    context.SetTime(middle)  # a minimum-jerk lane is half-way at its middle
    np.testing.assert_allclose(source.get_output_port().Eval(context)[:3], 0.5 * (corners[1] + corners[2]),
                               atol=1e-12)
    assert meander_end(environment, start_pose[:3]) == pytest.approx(breaks[-1])
    converted = source.ToAutoDiffXd()
    ad_context = converted.CreateDefaultContext()
    ad_context.SetTime(AutoDiffXd(middle))
    assert converted.get_output_port().Eval(ad_context)[1].value() == pytest.approx(0.0, abs=1e-12)


def test_wiped_share_by_hand():
    strip = SurfaceConfig(point=[1.0, 0.0, 1.0], normal=[1.0, 0.0, 0.0], stiffness=1.0, size=[1.0, 0.2])
    # Along the strip's centre line, wiper radius 0.1 m = half its height: all of it.
    line = np.c_[np.full(201, 1.0), np.linspace(-0.5, 0.5, 201), np.full(201, 1.0)]
    assert wiped_share(strip, 0.1, line) == pytest.approx(1.0)
    # Half the line: half the strip and the half disk past its end (pi 0.1^2 / 2 of 0.2 m^2).
    assert wiped_share(strip, 0.1, line[:101]) == pytest.approx(0.5 + np.pi * 0.01 / 2 / 0.2, abs=0.01)
    assert wiped_share(strip, 0.1, line[:0]) == 0.0


def test_wiping_summary_and_line():
    environment = EnvironmentConfig(surface=PANE, wiping=WIPING)
    tcp = np.c_[np.full(3, 1.0), [-0.5, 0.0, 0.5], np.full(3, 1.0)]
    base = np.array([[0.0, 0.0, 0.0], [0.3, 0.4, 0.1], [0.3, 0.4, 0.2]])
    summary = wiping_summary(environment, tcp, np.array([True, True, False]), base)
    assert summary["base_path_length"] == pytest.approx(0.5)
    assert summary["base_travel_max"] == pytest.approx(0.5)
    assert 0 < summary["pane_wiped_share"] < 0.5
    assert wiping_summary(EnvironmentConfig(surface=PANE), tcp, np.ones(3, bool), base) == {}
    line = contact_line({"contact_loss_time": 0.0, "contact_force_min": 12.0, "contact_force_max": 18.0,
                         "contact_force_mean": 15.0, "force_in_band_share": 1.0, **summary})
    assert "in band 100.0 %" in line and "base path 0.50 m" in line
    assert contact_line({}) == ""


@pytest.mark.parametrize("change, expected", [
    (dict(size=[]), "environment.wiping needs environment.surface.size"),
    (dict(size=[0.2, 1.0]), "environment.wiping needs environment.surface.size wider"),
    (dict(size=[1.0, -1.0]), "environment.surface.size[1] must be >= 0, got -1.0"),
    (dict(size=[1.0, 0.0]), "environment.surface.size must be empty or [width, height] > 0"),
])
def test_wiping_refuses_a_pane_it_cannot_wipe(change, expected):
    surface = SurfaceConfig(**{**vars(PANE), **change})
    with pytest.raises(ConfigError, match=expected.replace("[", r"\[").replace("]", r"\]")):
        EnvironmentConfig(surface=surface, wiping=WIPING).validate()


def test_the_window_scenario_wipes_a_pane_wider_than_the_reach():
    scenario = load_scenario("diagrams/justin_window.yaml")
    scenario.validate()
    environment = scenario.environment
    assert environment.wiping.is_active() and environment.surface.size[0] >= 1.5
    assert environment.surface.size[1] >= 1.0
    # 22.5 mm behind a 2000 N/m pane with K = 1000 N/m: 1000 * 2000 / 3000 * 0.0225 = 15 N.
    stiffness = scenario.impedance.stiffness[0]
    assert stiffness == 1000.0  # Table 3
    series = stiffness * environment.surface.stiffness / (stiffness + environment.surface.stiffness)
    assert environment.force_band[0] <= series * 0.0225 <= environment.force_band[1]


def test_the_recording_shows_the_pane_and_the_wiper():
    """Registered as illustration geometry only: the pane anchored, the wiper on the
    TCP's body; the plant's dynamics are the same with them (no proximity role)."""
    from pydrake.geometry import Role
    from wbimp_drake.loop.closed_loop import add_closed_loop
    from pydrake.systems.framework import DiagramBuilder
    from wbimp_drake.environment.builder import register_environment_visuals
    from pydrake.math import RotationMatrix

    scenario = load_scenario("diagrams/justin_window.yaml")
    scenario.validate()
    builder = DiagramBuilder()
    systems = add_closed_loop(builder, scenario=scenario, control_period=0.0, fast=False, visualized=True)
    inspector = systems.scene_graph.model_inspector()
    proximity = inspector.NumGeometriesWithRole(Role.kProximity)
    before = inspector.NumGeometriesWithRole(Role.kIllustration)
    register_environment_visuals(systems.scene_graph, systems.plant, systems.robot.tcp_frame,
                                 scenario.environment, RotationMatrix())
    assert inspector.NumGeometriesWithRole(Role.kIllustration) == before + 2
    assert inspector.NumGeometriesWithRole(Role.kProximity) == proximity
    names = {inspector.GetName(g) for g in inspector.GetAllGeometryIds()}
    assert {"environment_pane", "environment_wiper"} <= {name.split("::")[-1] for name in names}


def test_the_recording_has_the_pane_and_the_wiper_on_the_tcp():
    from pydrake.geometry import Meshcat
    from wbimp_drake.loop.simulation import simulate
    from wbimp_drake.robot.model import RobotPlants

    scenario = load_scenario("diagrams/justin_window.yaml")
    scenario.simulation.duration = 0.01
    scenario.validate()
    robot_plants = RobotPlants(scenario.robot)
    plant = robot_plants.float_plant
    body = plant.GetFrameByName(robot_plants.model.tcp_frame).body()
    meshcat = Meshcat()
    simulate(scenario, meshcat=meshcat)
    assert meshcat.HasPath("visualizer/environment_pane")
    assert meshcat.HasPath(f"visualizer/{plant.GetModelInstanceName(body.model_instance())}/{body.name()}"
                           "/environment_wiper")


def test_the_bounded_contact_converts_to_autodiff():
    from wbimp_drake import RobotConfig, RobotPlants
    from wbimp_drake.environment.contact import SurfaceContact

    state = np.array([0.1, 0.5, 0.42, 0.2, -0.1, 0.0])  # the 3-DOF robot: TCP at x = 1.02 m, on the axis
    for centre, pressed in (([0.9, 0.0, 0.0], True), ([0.9, 1.0, 0.0], False)):  # the TCP on / off the pane
        surface = SurfaceConfig(point=centre, normal=[1.0, 0.0, 0.0], stiffness=100.0, size=[1.0, 1.0])
        contact = SurfaceContact(RobotPlants(RobotConfig()), surface).ToAutoDiffXd()
        context = contact.CreateDefaultContext()
        contact.get_state_input_port().FixValue(context, np.array([AutoDiffXd(x, np.eye(6)[i])
                                                                   for i, x in enumerate(state)]))
        force = contact.GetOutputPort("force_W").Eval(context)[0]
        assert force.value() == pytest.approx(-12.0 if pressed else 0.0)
        # dF/dy = -k dx/dy: the TCP's x is r + q1 + q2.
        np.testing.assert_allclose(force.derivatives()[:3], [-100.0] * 3 if pressed else [0.0] * 3)


def test_the_run_verdict_is_judged_after_the_meander():
    """The meander is the run's trajectory: a run that ends before it is cut, and the
    decay is fitted after its end, which the desired TCP at the start fixes."""
    from types import SimpleNamespace

    from wbimp_drake.analysis.run_summary import JUDGE_WINDOW, cut_parts, disturbance_ends
    from wbimp_drake.scenario.schema import Scenario

    scenario = Scenario()
    scenario.environment = EnvironmentConfig(surface=PANE, wiping=WIPING)
    start_pose = np.r_[1.02, 0.1, 1.2, 1.0, 0.0, 0.0, 0.0]
    log = SimpleNamespace(tcp_des=np.tile(start_pose, (3, 1)))
    end = meander_breaks(meander_corners(PANE, WIPING, start_pose[:3]), WIPING)[-1]
    assert disturbance_ends(scenario, log)["trajectory"] == pytest.approx(end)
    assert disturbance_ends(scenario)["trajectory"] is None  # not known without the run
    assert cut_parts(scenario, end - 0.1, log)["trajectory"]
    assert cut_parts(scenario, end + JUDGE_WINDOW / 2, log) == {
        "trajectory": False, "push": False, "judge_window": True}
