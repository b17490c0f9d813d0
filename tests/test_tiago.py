"""TIAGo, the second robot, from the stock example-robot-data URDF (issue 12)."""

import numpy as np
import pytest

from robot_runs import short_run_summary
from wbimp_drake import cli
from wbimp_drake.analysis.polemap import compute_polemap
from wbimp_drake.robot.model import RobotPlants
from wbimp_drake.scenario.loading import load_scenario, shipped_scenario
from wbimp_drake.scenario.schema import GridConfig


@pytest.fixture(scope="module")
def tiago():
    return load_scenario(shipped_scenario("tiago.yaml"))


def test_tiago_loads_from_the_stock_urdf(tiago):
    model = RobotPlants(tiago.robot).model
    assert model.joint_names == ("base_planar",) * 3 + (
        "torso_lift_joint", *(f"arm_{k}_joint" for k in range(1, 8)))
    # The URDF's effort limits, not typed into the scenario.
    np.testing.assert_allclose(model.torque_limits, [2000, 39, 39, 17.86, 17.86, 3, 6.6, 6.6], rtol=0)


def test_compensated_map_is_stable_everywhere_and_the_uncompensated_is_not(tiago):
    scenario = load_scenario(shipped_scenario("tiago.yaml"))
    scenario.polemap.m_adm = GridConfig(lo=0.5, hi=30.0, n=5, log=True)
    scenario.polemap.d_adm = GridConfig(lo=1.0, hi=100.0, n=5, log=True)
    polemap = compute_polemap(scenario, show_progress=False)
    assert np.all(polemap.max_real_compensated < 0)
    assert polemap.unstable_share(True) == 0.0
    assert polemap.unstable_share(False) > 0.2


# Short runs: the motion and the push start at once.
SHORT = {
    "tiago.yaml": [],
    "tiago_e1.yaml": ["tcp_motion.start=0.02", "tcp_motion.duration=0.2"],
    "tiago_e2.yaml": ["push.start=0.02", "push.duration=0.2", "push.ramp=0.05"],
}


@pytest.mark.parametrize("name", sorted(SHORT))
def test_tiagos_scenarios_run(tmp_path, capsys, name):
    out = tmp_path / "run"
    summary = short_run_summary(out, capsys, name, SHORT[name])
    assert summary["all_finite"] and not summary["diverged"]
    assert summary["model_load"]["locked_joints"][:2] == ["wheel_right_joint", "wheel_left_joint"]
    assert any("safety_controller" in w for w in summary["model_load"]["warnings"])
    assert [r["link"] for r in summary["model_load"]["repaired_inertias"]] == [
        "base_antenna_left_link", "base_antenna_right_link"]
    assert (out / "snapshots.png").stat().st_size > 10_000


def test_a_stopped_run_prints_no_final_tcp_error(tmp_path, capsys):
    code = cli.main([
        "run", str(shipped_scenario("tiago.yaml")), "--no-html", "--out", str(tmp_path / "stop"),
        "--set", "simulation.duration=0.2", "--set", "simulation.max_torque=1.0",
    ])
    out = capsys.readouterr().out
    assert code == 0
    assert "NOT stable (stopped at t = " in out
    assert "final TCP error" not in out


def test_tiagos_visuals_are_meshes_meshcat_shows(tiago, tmp_path, monkeypatch):
    from pydrake.geometry import GeometrySet, Mesh, Role
    from pydrake.multibody.plant import AddMultibodyPlantSceneGraph
    from pydrake.systems.framework import DiagramBuilder

    from wbimp_drake.robot.model import add_robot

    monkeypatch.setenv("WBIMP_MESH_CACHE", str(tmp_path))
    plant, scene_graph = AddMultibodyPlantSceneGraph(DiagramBuilder(), time_step=0.0)
    add_robot(plant, tiago.robot)
    inspector = scene_graph.model_inspector()
    frames = GeometrySet(inspector.GetAllFrameIds())
    assert not inspector.GetGeometryIds(frames, Role.kProximity)
    shapes = [inspector.GetShape(g) for g in inspector.GetGeometryIds(frames, Role.kIllustration)]
    meshes = [shape for shape in shapes if isinstance(shape, Mesh)]
    assert len(meshes) >= 40
    assert {mesh.extension() for mesh in meshes} == {".obj"}
