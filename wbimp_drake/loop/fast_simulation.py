"""The simulation's float-only Diagram: the same closed loop as build_simulation's, faster.

Equal to today's loop (loop/closed_loop.py sampled at the control period) to
rounding, tests/test_fast_simulation.py checks that on E1-E3; what changes is the
cost per step:

- the impedance controller has one fused output through one zero-order hold and a
  Demultiplexer (control/fast_controller.py), the law being control/impedance_law.py's;
- the admittance, linear without a force limit, is a Drake LinearSystem (C++);
  with one, today's AdmittanceSystem with its outputs joined;
- on the ideal and lag platforms the base acceleration is prescribed
  (platforms/prescribed_base.py) instead of realized by a base force through
  MultibodyPlant's forward dynamics;
- on the type (1,2) platform the plant stays, and the platform's velocity law,
  wheel loops and base servo are one system (platforms/type12/fast_platform.py) on
  numba kernels of velocity_law.py (velocity_law_kernels.py);
- on the prescribed base, the plant evaluations run on the robot with its welded
  groups merged (robot/merged_welds.py);
- the desired TCP path is a C++ TrajectorySource of TcpTrajectory's poses.

What it does not simulate, ``fast_path_unsupported`` names, and build_simulation
then builds the Drake loop. Linearize and the pole maps keep the scalar-convertible
systems of closed_loop.py.
"""

import dataclasses

import numpy as np

from pydrake.geometry import SceneGraph
from pydrake.multibody.plant import AddMultibodyPlantSceneGraph, MultibodyPlant
from pydrake.multibody.tree import PlanarJoint
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import (
    Demultiplexer,
    LinearSystem,
    LogVectorOutput,
    Multiplexer,
    TrajectorySource,
    ZeroOrderHold,
)
from pydrake.systems.rendering import MultibodyPositionToGeometryPose
from pydrake.polynomial import Polynomial
from pydrake.trajectories import PiecewisePolynomial

from wbimp_drake.control.admittance import AdmittanceSystem, validate_admittance
from wbimp_drake.control.fast_controller import FastImpedanceController
from wbimp_drake.control.impedance import pose_vector
from wbimp_drake.control.operator_hand import OperatorHand
from wbimp_drake.control.tcp_commands import TcpPush, TcpTrajectory
from wbimp_drake.loop.closed_loop import add_upper_body_force
from wbimp_drake.loop.recording import add_visualizer
from wbimp_drake.loop.simulation import check_workspace
from wbimp_drake.platforms.prescribed_base import PRESCRIBED_PLATFORMS, PrescribedBase, supports_prescribed_base
from wbimp_drake.platforms.type12.fast_platform import FastType12Platform
from wbimp_drake.robot.model import RobotPlants, add_robot
from wbimp_drake.robot.tcp_check import check_tcp_moves

FAST_PLATFORMS = PRESCRIBED_PLATFORMS + ("type12",)


def fast_path_unsupported(scenario, robot_plants=None):
    """None if build_fast_simulation can simulate the scenario, else why not.

    ``robot_plants``: the scenario's RobotPlants, if already loaded.
    """
    if scenario.simulation.control_period <= 0:
        return "the fast path samples the controller (simulation.control_period > 0)"
    if scenario.platform.kind not in FAST_PLATFORMS:
        return f"platform.kind {scenario.platform.kind!r}"
    if scenario.impedance.model_error.is_active():
        return "impedance.model_error (the fast controller shares the true plant's terms)"
    if scenario.base_push.is_active() or scenario.momentum_observer.is_active():
        return "base_push or momentum_observer (in the Drake loop only)"
    if scenario.platform.observer.is_active():
        return "platform.observer (the disturbance observer is in the Drake loop only)"
    robot_plants = robot_plants or RobotPlants(scenario.robot)
    if scenario.platform.kind in PRESCRIBED_PLATFORMS:
        return supports_prescribed_base(robot_plants.float_plant, robot_plants.model)
    base = scenario.robot.base_joints
    if len(base) != 1 or not isinstance(robot_plants.float_plant.GetJointByName(base[0]), PlanarJoint):
        return "the type (1,2) platform needs a planar base (today's loop says so)"
    return None


@dataclasses.dataclass
class FastLoopSystems:
    """What build_fast_simulation added, with the names simulate() reads."""

    plant: object  # PrescribedBase (ideal, lag) or the MultibodyPlant (type12)
    scene_graph: object  # None for a prescribed base without Meshcat
    admittance: object  # LinearSystem or saturated_admittance, output (r_des, rd_des, rdd_des)
    controller: FastImpedanceController
    robot: object  # RobotModel
    robot_plants: object
    tau_q: object  # output port of the held tau_q
    tau_comp: object
    r_des: object
    rd_des: object
    # The one hold, twice: simulate() starts each hold at its input, and the second
    # pass gives tau_q the rdd_des of the first pass's tau_virt, as the three holds
    # of the scalar-convertible loop are started one after the other.
    holds: tuple = ()


def admittance_system(mass, damping, initial_position):
    """M rdd + D rd = tau_virt as a LinearSystem with state (r_des, rd_des) and output
    (r_des, rd_des, rdd_des), starting at rest at ``initial_position``."""
    mass, damping, _ = validate_admittance(mass, damping)
    n = mass.size
    zero, eye = np.zeros((n, n)), np.eye(n)
    rate, gain = np.diag(-damping / mass), np.diag(1.0 / mass)
    system = LinearSystem(
        A=np.block([[zero, eye], [zero, rate]]),
        B=np.vstack([zero, gain]),
        C=np.block([[eye, zero], [zero, eye], [zero, rate]]),
        D=np.vstack([zero, zero, gain]),
    )
    system.configure_default_state(np.concatenate([initial_position, np.zeros(n)]))
    return system


def _add_admittance(builder, config, initial_position):
    """The admittance, its one output (r_des, rd_des, rdd_des): a LinearSystem, or
    with a force limit (admittance.max_force) saturated_admittance's Diagram."""
    if config.max_force:
        system = saturated_admittance(config, initial_position)
    else:
        system = admittance_system(config.mass, config.damping, initial_position)
    return builder.AddNamedSystem("admittance", system)


def saturated_admittance(config, initial_position):
    """Today's AdmittanceSystem with its force limit, as a Diagram with the
    LinearSystem's ports: input tau_virt, output (r_des, rd_des, rdd_des)."""
    builder = DiagramBuilder()
    admittance = builder.AddNamedSystem("admittance", AdmittanceSystem(
        config.mass, config.damping, config.max_force, initial_position=initial_position))
    n = admittance.num_axes()
    joined = builder.AddNamedSystem("references", Multiplexer([n, n, n]))
    outputs = (admittance.get_r_des_output_port(), admittance.get_rd_des_output_port(),
               admittance.get_rdd_des_output_port())
    for index, port in enumerate(outputs):
        builder.Connect(port, joined.get_input_port(index))
    builder.ExportInput(admittance.get_tau_virt_input_port(), "tau_virt")
    builder.ExportOutput(joined.get_output_port(0), "references")
    diagram = builder.Build()
    diagram.set_name("saturated_admittance")
    return diagram


def nominal_tcp_pose(robot_plants):
    """The TCP pose at the robot's nominal posture, as the controller's tcp_des."""
    plant = robot_plants.float_plant
    context = plant.CreateDefaultContext()
    plant.SetPositions(context, robot_plants.model.posture)
    return pose_vector(plant.GetFrameByName(robot_plants.model.tcp_frame).CalcPoseInWorld(context))


def tcp_trajectory_source(start_pose, config):
    """TcpTrajectory's desired TCP poses as a TrajectorySource, evaluated without a
    Python call per control step: exactly TcpTrajectory's before and after the motion
    and where it starts; along it, the quintic fitted to TcpTrajectory's own poses at
    five nodes, which is the minimum-jerk path to rounding (2e-15 m,
    tests/test_fast_simulation.py)."""
    python = TcpTrajectory(start_pose, config)
    context = python.CreateDefaultContext()

    def poses(times):
        columns = []
        for t in times:
            context.SetTime(t)
            columns.append(python.get_output_port().Eval(context))
        return np.column_stack(columns)

    def constant(pose):
        return np.array([[Polynomial(value)] for value in pose], dtype=object)

    if not config.is_active():
        return TrajectorySource(PiecewisePolynomial([constant(poses([0.0])[:, 0])], [0.0, 1.0]))
    begin, end = config.start, config.start + config.duration
    first, last = poses([begin])[:, 0], poses([end])[:, 0]
    tau = 0.5 * config.duration * (1.0 - np.cos(np.pi * np.arange(1, 6) / 5))  # Chebyshev
    # pose(begin + tau) - first = sum_k c_k tau^k, k = 1..5 (the quaternion's c_k are 0).
    c = np.linalg.solve(np.vander(tau, 6, increasing=True)[:, 1:], (poses(begin + tau).T - first))
    path = np.array([[Polynomial(np.r_[first[i], c[:, i]])] for i in range(first.size)], dtype=object)
    segments, breaks = [path, constant(last)], [begin, end, end + 1.0]
    if begin > 0:
        segments, breaks = [constant(first)] + segments, [0.0] + breaks
    return TrajectorySource(PiecewisePolynomial(segments, breaks))


def build_fast_simulation(scenario, *, meshcat=None):
    """build_simulation's (diagram, systems, loggers, visualizer), on the fast path;
    None where ``fast_path_unsupported`` says why not."""
    robot_plants = RobotPlants(scenario.robot)
    check_tcp_moves(robot_plants, scenario.impedance)
    if fast_path_unsupported(scenario, robot_plants) is not None:
        return None
    builder = DiagramBuilder()
    robot = robot_plants.model
    loop = _add_controller_and_admittance(builder, scenario, robot_plants)
    if scenario.platform.kind in PRESCRIBED_PLATFORMS:
        plant, scene_graph = _add_prescribed_base(
            builder, scenario, robot_plants, loop.tau_q, loop.admittance, loop.controller, meshcat)
    else:
        plant, scene_graph = _add_type12(builder, scenario, robot, loop.tau_q, loop.admittance)
    state = plant.get_state_output_port()
    builder.Connect(state, loop.controller.get_state_input_port())
    loop.plant, loop.scene_graph = plant, scene_graph

    start_pose = nominal_tcp_pose(robot_plants)
    check_workspace(robot_plants, start_pose, scenario.tcp_motion)
    trajectory = builder.AddNamedSystem("tcp_trajectory", tcp_trajectory_source(start_pose, scenario.tcp_motion))
    builder.Connect(trajectory.get_output_port(), loop.controller.get_tcp_des_input_port())
    loggers = _add_loggers(builder, scenario.simulation.log_period, loop, state, trajectory)
    _add_push(builder, scenario, loop, state, start_pose, loggers)
    visualizer = add_visualizer(builder, scene_graph, meshcat)
    diagram = builder.Build()
    diagram.set_name("whole_body_impedance_fast_simulation")
    return diagram, loop, loggers, visualizer


def _add_controller_and_admittance(builder, scenario, robot_plants):
    """The admittance, the fused controller, its hold and the splits of both outputs
    (a FastLoopSystems without plant yet)."""
    robot = robot_plants.model
    scenario.admittance.validate(num_axes=robot.num_base)
    nr = robot.num_base
    admittance = _add_admittance(builder, scenario.admittance, robot.posture[:nr])
    references = builder.AddNamedSystem("admittance_split", Demultiplexer([nr, nr, nr]))
    builder.Connect(admittance.get_output_port(), references.get_input_port())
    # On the prescribed base, the law's plant evaluations as the base's: on the merged
    # plant. The type (1,2) loop magnifies their rounding past 1e-12 rad in a second.
    controller = builder.AddNamedSystem("impedance", FastImpedanceController(
        robot_plants, scenario.impedance, scenario.admittance.mass,
        merged=scenario.platform.kind in PRESCRIBED_PLATFORMS))
    hold = builder.AddNamedSystem("commands_hold", ZeroOrderHold(
        scenario.simulation.control_period, controller.get_commands_output_port().size()))
    commands = builder.AddNamedSystem("commands_split", Demultiplexer(controller.split()))
    builder.Connect(controller.get_commands_output_port(), hold.get_input_port())
    builder.Connect(hold.get_output_port(), commands.get_input_port())
    builder.Connect(commands.get_output_port(0), admittance.get_input_port())
    builder.Connect(admittance.get_output_port(), controller.get_admittance_input_port())
    return FastLoopSystems(
        plant=None, scene_graph=None, admittance=admittance, controller=controller,
        robot=robot, robot_plants=robot_plants, tau_q=commands.get_output_port(1),
        tau_comp=commands.get_output_port(2), r_des=references.get_output_port(0),
        rd_des=references.get_output_port(1), holds=(hold, hold),
    )


def _add_loggers(builder, period, loop, state, trajectory):
    """The loggers simulate() reads, every ``period`` (s)."""
    return {
        "state": LogVectorOutput(state, builder, period),
        "r_des": LogVectorOutput(loop.r_des, builder, period),
        "rd_des": LogVectorOutput(loop.rd_des, builder, period),
        "tau_q": LogVectorOutput(loop.tau_q, builder, period),
        "tau_comp": LogVectorOutput(loop.tau_comp, builder, period),
        "tcp_des": LogVectorOutput(trajectory.get_output_port(), builder, period),
    }


def _add_push(builder, scenario, loop, state, start_pose, loggers):
    """The push at the TCP (or E2's operator hand), on the plant or the prescribed
    base, logged."""
    robot_plants, robot = loop.robot_plants, loop.robot
    push = None
    if scenario.push.is_active():
        push = builder.AddNamedSystem("tcp_push", TcpPush(robot_plants.float_plant, robot.tcp_frame, scenario.push))
    elif scenario.operator_hand.is_active():  # E2's hand, as in build_simulation
        push = builder.AddNamedSystem("operator_hand", OperatorHand(
            robot_plants.float_plant, robot.tcp_frame, scenario.operator_hand, start_pose[:3]))
        builder.Connect(state, push.get_state_input_port())
    if push is None:
        return
    if isinstance(loop.plant, PrescribedBase):
        builder.Connect(push.GetOutputPort("force_W"), loop.plant.get_push_force_input_port())
    else:
        builder.Connect(push.GetOutputPort("spatial_forces"), loop.plant.get_applied_spatial_force_input_port())
    loggers["push_force"] = LogVectorOutput(push.GetOutputPort("force_W"), builder, scenario.simulation.log_period)


def _add_prescribed_base(builder, scenario, robot_plants, tau_q, admittance, controller, meshcat):
    """The ideal or lag platform's PrescribedBase; with a Meshcat, a SceneGraph that
    shows its state through a plant of its own."""
    base = builder.AddNamedSystem(
        "prescribed_base", PrescribedBase(
            robot_plants, scenario.platform,
            pushed=scenario.push.is_active() or scenario.operator_hand.is_active()))
    builder.Connect(tau_q, base.get_tau_q_input_port())
    builder.Connect(admittance.get_output_port(), base.get_admittance_input_port())
    builder.Connect(base.get_rigid_body_terms_output_port(), controller.get_rigid_body_terms_input_port())
    if meshcat is None:
        return base, None
    scene_graph = builder.AddNamedSystem("scene_graph", SceneGraph())
    shown = MultibodyPlant(time_step=0.0)
    shown.RegisterAsSourceForSceneGraph(scene_graph)
    add_robot(shown, scenario.robot)
    shown.Finalize()
    to_pose = builder.AddNamedSystem(
        "robot_pose", MultibodyPositionToGeometryPose(shown, input_multibody_state=True))
    builder.Connect(base.get_state_output_port(), to_pose.get_input_port())
    builder.Connect(to_pose.get_output_port(), scene_graph.get_source_pose_port(shown.get_source_id()))
    return base, scene_graph


def _add_type12(builder, scenario, robot, tau_q, admittance):
    """The plant with the type (1,2) platform's wheels, servo and velocity law."""
    plant, scene_graph = AddMultibodyPlantSceneGraph(builder, time_step=0.0)
    add_robot(plant, scenario.robot)
    plant.Finalize()
    config = scenario.platform.type12
    # As add_type12_platform: M_rr's diagonal does not depend on theta.
    servo_damping = config.servo_bandwidth * np.diag(plant.CalcMassMatrix(plant.CreateDefaultContext()))[0:3]
    wheels = builder.AddNamedSystem(
        "type12_platform", FastType12Platform(config, plant.num_positions(), servo_damping))
    state = plant.get_state_output_port()
    builder.Connect(state, wheels.get_plant_state_input_port())
    builder.Connect(admittance.get_output_port(), wheels.get_admittance_input_port())
    upper = add_upper_body_force(builder, robot, tau_q, state)
    force = builder.AddNamedSystem("generalized_force", Multiplexer([robot.num_base, robot.num_plant_upper]))
    builder.Connect(wheels.get_f_r_output_port(), force.get_input_port(0))
    builder.Connect(upper, force.get_input_port(1))
    builder.Connect(force.get_output_port(0), plant.get_applied_generalized_force_input_port())
    return plant, scene_graph
