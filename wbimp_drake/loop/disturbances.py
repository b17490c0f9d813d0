"""The forces a simulation applies to the robot: the push at the TCP or E2's operator
hand, and the push on the base, each wired to the body's named ports (BodyPorts)."""

import typing

import numpy as np

from pydrake.systems.framework import DiagramBuilder

from wbimp_drake.control.momentum_observer import BasePush, BasePushConfig
from wbimp_drake.control.operator_hand import OperatorHand, OperatorHandConfig
from wbimp_drake.control.tcp_commands import PointForce, PushConfig, TcpPush
from wbimp_drake.platforms.ports import BodyPorts
from wbimp_drake.robot.model import RobotPlants


def add_tcp_force(builder: DiagramBuilder, *, push: PushConfig, operator_hand: OperatorHandConfig,
                  robot_plants: RobotPlants, body: BodyPorts,
                  start_pose: np.ndarray) -> typing.Optional[PointForce]:
    """Adds the push at the TCP ("tcp_push") or else E2's operator hand ("operator_hand",
    gripping at ``start_pose``), wired to ``body`` as its BodyPorts.tcp_force says;
    returns it, or None when neither is active (nothing to evaluate at every stage)."""
    robot = robot_plants.model
    if push.is_active():
        force = builder.AddNamedSystem("tcp_push", TcpPush(robot_plants.float_plant, robot.tcp_frame, push))
    elif operator_hand.is_active():
        force = builder.AddNamedSystem("operator_hand", OperatorHand(
            robot_plants.float_plant, robot.tcp_frame, operator_hand, start_pose[:3]))
        builder.Connect(body.state, force.get_state_input_port())
    else:
        return None
    output, inputs = body.tcp_force
    for port in inputs:
        builder.Connect(force.GetOutputPort(output), port)
    return force


def add_base_push(builder: DiagramBuilder, *, config: BasePushConfig, robot_plants: RobotPlants,
                  body: BodyPorts) -> typing.Optional[BasePush]:
    """Adds a BasePush named "base_push" acting on ``body`` (its plant, and its platform
    when that reads the pushes: its velocity loop then rejects the push); returns it,
    or None when ``config`` is inactive."""
    if not config.is_active():
        return None
    push = builder.AddNamedSystem("base_push", BasePush(robot_plants.float_plant, robot_plants.config, config))
    for port in body.base_force:
        builder.Connect(push.GetOutputPort("spatial_forces"), port)
    return push
