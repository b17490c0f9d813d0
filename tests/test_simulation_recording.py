"""A Meshcat recording does not change the simulated run (loop/recording.py).

The visualizer's publish events once fell between the fixed RK2 steps and split
them: E2 with a recording differed from E2 without by 7e-7 rad in q.
"""

import numpy as np
import pytest

from pydrake.geometry import Meshcat
from pydrake.multibody.plant import AddMultibodyPlantSceneGraph
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource

from wbimp_drake.loop.recording import RecordingFrames, add_visualizer, recording_period
from wbimp_drake.loop.simulation import simulate
from wbimp_drake.scenario.loading import load_scenario, shipped_scenario
from wbimp_drake.scenario.simulation_config import SimulationConfig


@pytest.fixture(scope="module")
def meshcat():
    return Meshcat()


def e2(platform, duration=0.7):
    scenario = load_scenario(shipped_scenario("justin_e2.yaml"))
    scenario.platform.kind = platform
    scenario.simulation.duration = duration  # the pull starts at 0.5 s
    return scenario


@pytest.mark.parametrize("fast", [True, False])
@pytest.mark.parametrize("platform", ["ideal", "type12"])
def test_a_recorded_run_is_the_run_without_a_recording(meshcat, platform, fast):
    scenario = e2(platform)
    plain = simulate(scenario, fast=fast).arrays()
    meshcat.Delete()
    recorded = simulate(scenario, meshcat=meshcat, fast=fast).arrays()
    for name, values in plain.items():
        if name == "wall_time" or values.dtype.kind not in "fb":
            continue
        np.testing.assert_allclose(recorded[name], values, rtol=1e-15, atol=1e-15, err_msg=name)


@pytest.mark.parametrize("control_period, log_period, expected", [
    (0.001, 0.005, 0.033), (0.002, 0.005, 0.034), (0.0, 0.005, 0.035), (0.05, 0.05, 0.05)])
def test_frames_come_every_whole_number_of_steps(control_period, log_period, expected):
    config = SimulationConfig(control_period=control_period, log_period=log_period)
    assert recording_period(config) == pytest.approx(expected, rel=1e-12)


def test_the_visualizer_publishes_only_when_asked(meshcat):
    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlantSceneGraph(builder, 0.0)
    plant.Finalize()
    visualizer = add_visualizer(builder, scene_graph, meshcat)
    assert visualizer is not None and add_visualizer(builder, scene_graph, None) is None
    simulator = Simulator(builder.Build())
    simulator.AdvanceTo(1.0)
    assert simulator.get_num_publishes() == 1  # at initialization; at 1/30 s: 31


class FakeVisualizer:
    def __init__(self):
        self.times = []

    def GetMyContextFromRoot(self, root_context):
        return root_context

    def ForcedPublish(self, context):
        self.times.append(context.get_time())


def test_frames_at_the_first_step_end_of_each_period():
    visualizer = FakeVisualizer()
    frames = RecordingFrames(visualizer, 0.033)
    context = ConstantVectorSource([0.0]).CreateDefaultContext()
    for step in range(135):
        context.SetTime(step * 0.001)
        frames(context)
    np.testing.assert_allclose(visualizer.times, [0.0, 0.033, 0.066, 0.099, 0.132], rtol=0, atol=1e-12)
