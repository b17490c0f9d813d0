"""Helpers of the robot tests: a plant built as the studies build it, and a shipped
scenario run for a fraction of a second from the command line."""

import json

from pydrake.multibody.plant import AddMultibodyPlantSceneGraph
from pydrake.systems.framework import DiagramBuilder

from wbimp_drake import cli
from wbimp_drake.robot.model import add_robot
from wbimp_drake.scenario.loading import shipped_scenario


def scene_plant(config):
    """(plant, scene_graph) of ``config`` with a SceneGraph, as the studies make it:
    the visuals are parsed and their meshes resolved too."""
    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlantSceneGraph(builder, time_step=0.0)
    add_robot(plant, config)
    plant.Finalize()
    return plant, scene_graph


def short_run_summary(out, capsys, name, settings):
    """``wbimp run`` of the shipped scenario ``name`` for 0.3 s with ``settings``
    (--set items): its summary.json, after asserting exit 0."""
    overrides = [f"--set={item}" for item in ["simulation.duration=0.3", *settings]]
    code = cli.main(["run", str(shipped_scenario(name)), "--no-html", "--out", str(out), *overrides])
    assert code == 0, capsys.readouterr().err
    return json.loads((out / "summary.json").read_text())
