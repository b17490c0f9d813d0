"""The fast path in contact: the window's wiping run (with friction's slip) as the
Drake loop runs it, and which contact stays in the Drake loop."""

import numpy as np
import pytest

from wbimp_drake.loop.closed_loop import fast_unsupported
from wbimp_drake.loop.simulation import simulate
from wbimp_drake.robot.model import RobotPlants
from wbimp_drake.scenario.loading import load_scenario, shipped_scenario


def short_window(platform):
    """The window from its rest state in contact, wiping from 0.05 s: 0.35 s of the
    first lane, long enough that the wiper slides at Coulomb's limit."""
    scenario = load_scenario(shipped_scenario("justin_window.yaml"))
    scenario.platform.kind = platform
    scenario.environment.wiping.start = 0.05
    scenario.simulation.duration = 0.35
    return scenario.validate()


@pytest.mark.parametrize("platform", ["ideal", "type12"])
def test_the_window_runs_on_the_fast_path_as_the_drake_loop(platform):
    scenario = short_window(platform)
    assert fast_unsupported(scenario, RobotPlants(scenario.robot)) is None
    drake, fast = simulate(scenario, fast=False), simulate(scenario)
    assert (drake.path, fast.path) == ("drake", "fast")
    assert np.abs(drake.q - drake.q[0]).max() > 1e-3  # it wipes
    surface = scenario.environment.surface
    normal = surface.unit_normal()
    pressing = -(drake.push_force @ normal)
    along = np.linalg.norm(drake.push_force - np.outer(drake.push_force @ normal, normal), axis=1)
    assert pressing.min() > 1.0
    assert np.max(along / pressing) == pytest.approx(surface.friction, rel=1e-9)  # it slides
    np.testing.assert_allclose(fast.q, drake.q, rtol=0, atol=1e-12)
    np.testing.assert_allclose(fast.push_force, drake.push_force, rtol=0, atol=1e-9)
    np.testing.assert_allclose(fast.tau_q, drake.tau_q, rtol=0, atol=1e-9)


def test_drakes_point_contact_stays_in_the_drake_loop():
    scenario = load_scenario(shipped_scenario("justin_window_point.yaml"))
    assert "environment.contact 'point'" in fast_unsupported(scenario, RobotPlants(scenario.robot))


def test_a_run_in_contact_writes_the_contact_figure(tmp_path):
    from wbimp_drake.environment.config import SurfaceConfig
    from wbimp_drake.scenario.schema import Scenario
    from wbimp_drake.studies.whole_body_run import run_scenario

    scenario = Scenario()
    scenario.simulation.duration = 0.05
    run_scenario(scenario, tmp_path / "free", html=False, show_progress=False)
    assert not (tmp_path / "free" / "contact.png").exists()
    scenario.environment.surface = SurfaceConfig(point=[0.9, 0, 0], normal=[1, 0, 0], stiffness=100.0, damping=1.0)
    result = run_scenario(scenario, tmp_path / "wall", html=False, show_progress=False)
    assert (tmp_path / "wall" / "contact.png").stat().st_size > 10_000
    assert result.summary["contact_force_min"] > 0


def test_wiped_cells_by_hand():
    from wbimp_drake.environment.config import SurfaceConfig
    from wbimp_drake.environment.wiping import wiped_cells, wiped_share

    surface = SurfaceConfig(point=[1.0, 0.0, 1.0], normal=[1, 0, 0], stiffness=1.0, size=[0.2, 0.1])
    cells = wiped_cells(surface, 0.05, np.array([[1.0, -0.1, 1.0]]))  # at the left edge's middle (u = -y)
    assert cells.shape == (10, 20)  # 1 cm cells: rows along the height, columns along the width
    assert cells.any() and not cells.all()
    assert wiped_share(surface, 0.05, np.array([[1.0, -0.1, 1.0]])) == cells.mean()
