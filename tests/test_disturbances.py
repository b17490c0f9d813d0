"""wbimp_drake.loop.disturbances: the forces a run applies, wired to the body's ports."""

import numpy as np
import pytest

from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder

from wbimp_drake.control.tcp_commands import add_tcp_command
from wbimp_drake.loop.closed_loop import add_closed_loop
from wbimp_drake.loop.disturbances import add_base_push, add_tcp_force
from wbimp_drake.scenario.loading import preset
from wbimp_drake.scenario.overrides import apply_overrides


def _built(overrides, fast=False):
    scenario = apply_overrides(preset("linear3dof"), overrides)
    builder = DiagramBuilder()
    systems = add_closed_loop(builder, scenario=scenario, control_period=0.001, fast=fast)
    command = add_tcp_command(builder, config=scenario.tcp_motion,
                              start_pose=systems.controller_ports.tcp_start, fast=fast)
    builder.Connect(command.get_output_port(), systems.controller_ports.inputs["tcp_des"])
    push = add_tcp_force(builder, push=scenario.push, operator_hand=scenario.operator_hand,
                         robot_plants=systems.robot_plants, body=systems.body,
                         start_pose=systems.controller_ports.tcp_start)
    return builder, systems, push


def test_nothing_is_added_without_a_push_a_hand_or_a_base_push():
    builder, systems, push = _built([])
    assert push is None
    assert add_base_push(builder, config=preset("linear3dof").base_push,
                         robot_plants=systems.robot_plants, body=systems.body) is None


@pytest.mark.parametrize("fast", [False, True])
def test_a_tcp_push_moves_the_robot_it_is_wired_to(fast):
    """A 5 N push along the 3-DOF robot's task axis for 0.2 s moves its TCP; the same
    loop without the push stays at rest (both body variants take the force)."""
    displaced = {}
    for force in (0.0, 5.0):
        builder, systems, push = _built(
            [f"push.force=[{force}, 0, 0]", "push.start=0.0", "push.duration=0.2", "push.ramp=0.05"],
            fast=fast)
        assert (push is None) == (force == 0.0)
        diagram = builder.Build()
        simulator = Simulator(diagram)
        context = simulator.get_mutable_context()
        body_context = systems.body.system.GetMyMutableContextFromRoot(context)
        systems.body.set_positions(body_context, systems.robot.posture)
        simulator.AdvanceTo(0.2)
        q = systems.body.positions_and_velocities(body_context)[: systems.robot.num_positions]
        displaced[force] = float(np.max(np.abs(q - systems.robot.posture)))
    assert displaced[0.0] < 1e-12
    assert displaced[5.0] > 1e-4
