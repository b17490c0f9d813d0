"""The robot's MultibodyPlant in a Diagram, its base moved by a platform kind: BodyPorts.

The platform puts out the generalized force f_r on the base coordinates; the
controlled joints' torques (plus the coupling mechanism of passive joints) act on
the upper body; pushes act on the plant and on a platform that reads them.
"""

import typing

from pydrake.multibody.plant import AddMultibodyPlantSceneGraph, MultibodyPlant
from pydrake.systems.framework import DiagramBuilder, InputPort, OutputPort
from pydrake.systems.primitives import Adder, MatrixGain, Multiplexer

from wbimp_drake.platforms.ports import BodyPorts, PlatformPorts
from wbimp_drake.robot.couplings import active_torque_map, joint_couplings
from wbimp_drake.robot.config import RobotModel

# The loop signals a platform reads that the body passes on as its own inputs.
REFERENCE_SIGNALS = ("r_des", "rd_des", "rdd_des", "references")


def add_plant_body(builder: DiagramBuilder, *, populate: typing.Callable[[MultibodyPlant], None],
                   platform: typing.Callable[[MultibodyPlant], PlatformPorts],
                   robot: typing.Optional[RobotModel] = None,
                   before_platform: typing.Optional[typing.Callable[[], None]] = None) -> BodyPorts:
    """Adds a continuous MultibodyPlant (with its SceneGraph) driven by a platform.

    Args:
        populate: adds the robot's bodies and joints to the fresh plant.
        platform: adds the platform's systems for the finalized plant; returns its
            PlatformPorts.
        robot: the RobotModel, for the coupling mechanism of its passive joints.
        before_platform: adds what goes between the plant and the platform in the
            Diagram (the closed loop's admittance: the state vector then reads plant,
            admittance, platform, and a linearization's matrices keep that order).
    """
    plant, scene_graph = AddMultibodyPlantSceneGraph(builder, time_step=0.0)
    populate(plant)
    plant.Finalize()
    if before_platform is not None:
        before_platform()
    ports = platform(plant)
    state = plant.get_state_output_port()
    builder.Connect(state, ports.plant_state)
    num_upper = plant.num_velocities() - ports.f_r.size()
    upper = []
    applied = plant.get_applied_generalized_force_input_port()
    generalized_force = ports.f_r
    if num_upper:
        force = builder.AddNamedSystem("generalized_force", Multiplexer([ports.f_r.size(), num_upper]))
        builder.Connect(ports.f_r, force.get_input_port(0))
        upper.append(force.get_input_port(1))
        generalized_force = force.get_output_port(0)
    builder.Connect(generalized_force, applied)
    if ports.reads("tau_q"):  # the force on the upper-body coordinates
        upper.append(ports.inputs["tau_q"])
    tau_q = tuple(upper)
    if robot is not None and robot.has_couplings():
        tau_q, total = add_coupled_upper_body_force(builder, robot, state)
        for port in upper:
            builder.Connect(total, port)
    pushes = (plant.get_applied_spatial_force_input_port(),)
    if ports.reads("external_forces"):  # its velocity loop rejects the pushes
        pushes += (ports.inputs["external_forces"],)
    inputs = {"tau_q": tau_q}
    inputs.update({signal: (ports.inputs[signal],) for signal in REFERENCE_SIGNALS if ports.reads(signal)})
    return BodyPorts(
        system=plant, state=state, inputs=inputs, tcp_force=("spatial_forces", pushes),
        set_positions=plant.SetPositions,
        positions_and_velocities=plant.GetPositionsAndVelocities,
        kinetic_energy=plant.EvalKineticEnergy,
        base_force=pushes, generalized_force=generalized_force, plant=plant,
        scene_graph=scene_graph, platform=ports,
    )


def add_coupled_upper_body_force(builder: DiagramBuilder, robot: RobotModel,
                                 state: OutputPort) -> tuple[tuple[InputPort, ...], OutputPort]:
    """The force on the plant's upper-body coordinates of a robot with passive joints:
    the controlled joints' torques on their coordinates plus the coupling mechanism's.
    Returns (the torques' input ports, the force's output port)."""
    on_joints = builder.AddNamedSystem("active_joints", MatrixGain(active_torque_map(robot)))
    couplings = builder.AddNamedSystem("joint_couplings", joint_couplings(robot))
    total = builder.AddNamedSystem("upper_body_force", Adder(2, robot.num_plant_upper))
    builder.Connect(state, couplings.get_input_port())
    builder.Connect(on_joints.get_output_port(), total.get_input_port(0))
    builder.Connect(couplings.get_output_port(), total.get_input_port(1))
    return (on_joints.get_input_port(),), total.get_output_port()
