"""Recording a run in Meshcat without changing it.

The visualizer's own periodic publish events would fall between the integrator's
fixed steps and split them (E2's q moved by 7e-7 rad, tau_q by 3.7e-4 Nm, with a
recording): here it never publishes by itself, and a RunMonitor observer
(``RecordingFrames``) publishes it at the end of a step, about every 1/30 s.
"""

from __future__ import annotations

import typing

from pydrake.geometry import Meshcat, MeshcatVisualizer, MeshcatVisualizerParams, Role, SceneGraph
from pydrake.systems.framework import Context, DiagramBuilder

from wbimp_drake.scenario.simulation_config import SimulationConfig

# Meshcat's frame period (s), before recording_period rounds it to the step.
VISUALIZER_PERIOD = 1 / 30
# A period (s) beyond any run: events that never fire.
NEVER = 1e12


def add_visualizer(builder: DiagramBuilder, scene_graph: typing.Optional[SceneGraph],
                   meshcat: typing.Optional[Meshcat]) -> typing.Optional[MeshcatVisualizer]:
    """A MeshcatVisualizer for a recording (None without a meshcat), published by
    ``RecordingFrames`` only.

    Its own periodic publish events would fall between the integrator's fixed steps
    and split them (E2's q moved by 7e-7 rad with a recording): their period lies
    beyond any run. The recording's frame rate is set where it starts (simulate).
    """
    if meshcat is None:
        return None
    params = MeshcatVisualizerParams(role=Role.kIllustration, publish_period=NEVER)
    return MeshcatVisualizer.AddToBuilder(builder, scene_graph, meshcat, params)


def recording_period(config: SimulationConfig) -> float:
    """About VISUALIZER_PERIOD, a whole multiple of the control period (of the log
    period when the controller runs continuously), so frames land on step ends."""
    base = config.control_period if config.control_period > 0 else config.log_period
    return max(1, round(VISUALIZER_PERIOD / base)) * base


class RecordingFrames:
    """A RunMonitor observer: the visualizer's frame at the first step end of each period,
    and each of ``drawings`` (``drawing(root_context)``: what the visualizer does not
    draw, such as the contact force's arrow)."""

    def __init__(self, visualizer: MeshcatVisualizer, period: float,
                 drawings: typing.Sequence[typing.Callable[[Context], None]] = ()) -> None:
        self._visualizer, self._period, self._next = visualizer, period, 0.0
        self._drawings = tuple(drawings)

    def __call__(self, root_context: Context) -> None:
        time_now = root_context.get_time()
        if time_now < self._next - 1e-3 * self._period:
            return
        self._visualizer.ForcedPublish(self._visualizer.GetMyContextFromRoot(root_context))
        for drawing in self._drawings:
            drawing(root_context)
        self._next = (round(time_now / self._period) + 1) * self._period
