"""Simulating the closed loop as on the robot: controller sampled at 1 kHz, logged."""

import copy
import dataclasses
import time
import typing

import numpy as np

from pydrake.systems.analysis import ApplySimulatorConfig, Simulator, SimulatorConfig
from pydrake.geometry import Meshcat, MeshcatVisualizer
from pydrake.common.eigen_geometry import Quaternion
from pydrake.math import RotationMatrix
from pydrake.systems.framework import Context, Diagram, DiagramBuilder, System
from pydrake.systems.primitives import LogVectorOutput, VectorLogSink

from wbimp_drake.loop.closed_loop import ClosedLoopSystems, add_closed_loop, build_closed_loop, fast_unsupported
from wbimp_drake.common import jit_cache
from wbimp_drake.common.errors import ConfigError
from wbimp_drake.common.interrupts import deferred_interrupt
from wbimp_drake.robot.model import RobotPlants, vertical_reach
from wbimp_drake.loop.disturbances import add_base_push, add_tcp_force
from wbimp_drake.environment.builder import ContactForceArrow, register_environment_visuals
from wbimp_drake.environment.wiping import meander_source
from wbimp_drake.control.tcp_commands import TcpMotionConfig, add_tcp_command
from wbimp_drake.loop.monitor import RunMonitor, divergence_check
from wbimp_drake.loop.recording import RecordingFrames, add_visualizer, recording_period
from wbimp_drake.scenario.schema import Scenario
from wbimp_drake.scenario.simulation_config import SimulationConfig


@dataclasses.dataclass
class SimulationLog:
    """The logged signals of one run, sampled every ``log_period``."""

    time: np.ndarray  # (N,)
    q: np.ndarray  # (N, nq) plant positions y = (r, q)
    v: np.ndarray  # (N, nv)
    r_des: np.ndarray  # (N, n_r) admittance
    rd_des: np.ndarray  # (N, n_r)
    tau_q: np.ndarray  # (N, n_q) commanded upper-body torques
    tau_comp: np.ndarray  # (N, n_q) their compensation part M_qr rdd + C_qr rd
    tcp_des: np.ndarray  # (N, 7)
    push_force: np.ndarray  # (N, 3) external force at the TCP (world)
    joint_names: list[str]  # of the upper-body joints, the columns of tau_q
    joint_positions: np.ndarray  # their columns in q
    diverged: bool
    diverged_at: float  # s; nan when the run did not diverge
    diverged_because: str
    wall_time: float  # s
    # How it ran, not what it logged (not in arrays()): "fast" (the sections'
    # float-only variants) or "drake" (common/jit_cache.py says when and why).
    path: str = ""

    def arrays(self) -> dict[str, np.ndarray]:
        return {
            field.name: np.asarray(getattr(self, field.name))
            for field in dataclasses.fields(self) if field.name != "path"
        }


def check_workspace(robot_plants: RobotPlants, start_pose: np.ndarray,
                    tcp_motion: TcpMotionConfig) -> None:
    """Refuses a TCP target path that leaves the robot's vertical reach or the floor."""
    if not tcp_motion.is_active():
        return
    shoulder_z, reach = vertical_reach(robot_plants)
    end = np.asarray(start_pose[:3]) + np.asarray(tcp_motion.displacement, dtype=float)
    if end[2] < 0.0 or abs(end[2] - shoulder_z) > reach:
        raise ConfigError(
            f"tcp_motion.displacement {list(tcp_motion.displacement)} leaves the workspace: "
            f"the target height {end[2]:.2f} m is outside [0, {shoulder_z + reach:.2f}] m"
        )


def build_simulation(scenario: Scenario, *, meshcat: typing.Optional[Meshcat] = None, fast: bool = True,
                     ) -> tuple[Diagram, ClosedLoopSystems, dict[str, VectorLogSink],
                            typing.Optional[MeshcatVisualizer]]:
    """The closed loop with its references, push and loggers, ready to simulate.

    Returns (diagram, ClosedLoopSystems, loggers, visualizer). ``fast``: the sections'
    float-only variants, equal to the Drake loop to rounding, wherever they apply
    (``fast_unsupported``) and numba's cache holds their kernels; until it does, the
    Drake loop, with the law in numpy, while a background process compiles them
    (common/jit_cache.py).
    """
    config = scenario.simulation
    robot_plants = RobotPlants(scenario.robot)
    fast = (fast and jit_cache.compiled_path_ready(start=True)
            and fast_unsupported(scenario, robot_plants) is None)
    builder = DiagramBuilder()
    systems = add_closed_loop(builder, scenario=scenario, control_period=config.control_period,
                              fast=fast, robot_plants=robot_plants, visualized=meshcat is not None,
                              simulated=True)
    start_pose = systems.controller_ports.tcp_start
    check_workspace(robot_plants, start_pose, scenario.tcp_motion)
    if scenario.environment.wipes():
        trajectory = builder.AddNamedSystem("tcp_trajectory", meander_source(start_pose, scenario.environment))
    else:
        trajectory = add_tcp_command(builder, config=scenario.tcp_motion, start_pose=start_pose, fast=fast)
    builder.Connect(trajectory.get_output_port(), systems.controller_ports.inputs["tcp_des"])
    push = add_tcp_force(builder, push=scenario.push, operator_hand=scenario.operator_hand,
                         robot_plants=robot_plants, body=systems.body, start_pose=start_pose)
    base_push = add_base_push(builder, config=scenario.base_push, robot_plants=robot_plants,
                              body=systems.body)
    loggers = add_loggers(builder, config.log_period, systems, trajectory, push, base_push)
    visualizer = add_visualizer(builder, systems.scene_graph, meshcat)
    if meshcat is not None and scenario.environment.is_active():
        register_environment_visuals(systems.scene_graph, systems.plant, robot_plants.model.tcp_frame,
                                     scenario.environment, RotationMatrix(Quaternion(start_pose[3:])))
    diagram = builder.Build()
    diagram.set_name("whole_body_impedance_simulation")
    return diagram, systems, loggers, visualizer


def add_loggers(builder: DiagramBuilder, period: float, systems: ClosedLoopSystems, trajectory: System,
                push: typing.Optional[System] = None, base_push: typing.Optional[System] = None,
                ) -> dict[str, VectorLogSink]:
    """The loggers simulate() reads, every ``period`` (s), by signal."""
    outputs = systems.admittance_ports.outputs
    ports = {"state": systems.body.state, "r_des": outputs["r_des"], "rd_des": outputs["rd_des"],
             "tau_q": systems.tau_q, "tau_comp": systems.tau_comp,
             "tcp_des": trajectory.get_output_port()}
    if push is not None:
        ports["push_force"] = push.GetOutputPort("force_W")
    if base_push is not None:
        ports["base_push_force"] = base_push.GetOutputPort("force_W")
    if systems.momentum_observer is not None:
        ports["tau_ext_r"] = systems.momentum_observer.get_tau_ext_r_output_port()
    if systems.environment is not None:  # the surface's force is the external force at the TCP
        ports["push_force"] = systems.environment.contact.GetOutputPort("force_W")
    return {name: LogVectorOutput(port, builder, period) for name, port in ports.items()}


def contact_rest_start(scenario: Scenario) -> typing.Optional[tuple[np.ndarray, np.ndarray]]:
    """(plant positions, admittance state (r_des, rd_des)) at the rest state in contact
    of a scenario with a surface on a linearizable platform, where a run starts; None
    otherwise (the run starts at the posture)."""
    if not (scenario.environment.is_active() and scenario.platform.registered().traits.linearizable):
        return None
    loop = build_closed_loop(scenario)
    context = loop.create_context()
    admittance = loop.admittance.GetMyContextFromRoot(context).get_continuous_state_vector()
    return loop.plant.GetPositions(loop.plant.GetMyContextFromRoot(context)), admittance.CopyToVector()


def simulate(scenario: Scenario, *, meshcat: typing.Optional[Meshcat] = None, show_progress: bool = False,
             fast: bool = True) -> SimulationLog:
    """Runs the scenario's simulation; a diverging run stops cleanly at a limit. With a
    surface (``environment``) it starts at rest in contact (``contact_rest_start``).

    Parameters
    ----------
    scenario : Scenario
    meshcat : Meshcat, optional
        With one, the run is recorded for StaticHtml().
    show_progress : bool
        A progress bar on a terminal.
    fast : bool
        The float-only fast path where it applies (see build_simulation).

    Returns
    -------
    SimulationLog
        The logged time, states and commands of the run, and which path ran it.

    Examples
    --------
    >>> from wbimp_drake import preset, simulate
    >>> scenario = preset("linear3dof")
    >>> scenario.simulation.duration = 0.01
    >>> log = simulate(scenario)
    >>> log.path in ("fast", "drake"), float(log.time[-1])
    (True, 0.01)
    """
    config = scenario.simulation
    diagram, systems, loggers, visualizer = build_simulation(scenario, meshcat=meshcat, fast=fast)
    simulator = Simulator(diagram)
    context = simulator.get_mutable_context()
    body = systems.body
    body.set_positions(body.system.GetMyMutableContextFromRoot(context), systems.robot.posture)
    in_contact = contact_rest_start(scenario)
    if in_contact is not None:
        body.set_positions(body.system.GetMyMutableContextFromRoot(context), in_contact[0])
        systems.admittance.GetMyMutableContextFromRoot(context).SetContinuousState(in_contact[1])
    apply_simulator_config(simulator, config.simulator, config.max_step_size())
    monitor = _run_monitor(diagram, systems, config, meshcat, visualizer)
    # Start the holds at the controller's first command, not at zero torque.
    for hold in systems.holds:
        hold_context = hold.GetMyMutableContextFromRoot(context)
        hold.SetVectorState(hold_context, hold.get_input_port().Eval(hold_context))
    simulator.set_monitor(monitor)
    if visualizer is not None:
        meshcat.StartRecording(1.0 / recording_period(config), set_visualizations_while_recording=False)
    simulator.Initialize()
    wall_start = time.perf_counter()
    _advance(simulator, config.duration, show_progress)
    wall_time = time.perf_counter() - wall_start
    log_final_sample(loggers, context)
    if visualizer is not None:
        visualizer.StopRecording()
        visualizer.PublishRecording()

    return _simulation_log(systems, loggers, context, monitor, wall_time)


def _run_monitor(diagram: Diagram, systems: ClosedLoopSystems, config: SimulationConfig,
                 meshcat: typing.Optional[Meshcat],
                 visualizer: typing.Optional[MeshcatVisualizer]) -> RunMonitor:
    """The divergence check, and with a visualizer the recording's frames (with the
    contact force's arrow where the TCP presses on a surface)."""
    drawings = [] if visualizer is None or systems.environment is None else [
        ContactForceArrow(meshcat, systems.environment.contact)]
    observers = [] if visualizer is None else [RecordingFrames(visualizer, recording_period(config), drawings)]
    return RunMonitor(diagram, checks=[divergence_check(systems, config)], observers=observers)


def _simulation_log(systems: ClosedLoopSystems, loggers: dict[str, VectorLogSink], context: Context,
                    monitor: RunMonitor, wall_time: float) -> SimulationLog:
    """The SimulationLog of a finished run, from its loggers and its monitor."""
    logs = {name: logger.FindLog(context) for name, logger in loggers.items()}
    state = logs["state"].data().T
    times = logs["state"].sample_times()
    npos = systems.robot.num_positions
    return SimulationLog(
        time=times,
        q=state[:, :npos],
        v=state[:, npos:],
        r_des=logs["r_des"].data().T,
        rd_des=logs["rd_des"].data().T,
        tau_q=logs["tau_q"].data().T,
        tau_comp=logs["tau_comp"].data().T,
        tcp_des=logs["tcp_des"].data().T,
        push_force=logs["push_force"].data().T if "push_force" in logs else np.zeros((times.size, 3)),
        joint_names=list(systems.robot.joint_names[systems.robot.num_base :]),
        joint_positions=systems.robot.independent[systems.robot.num_base :].copy(),
        diverged=monitor.stopped,
        diverged_at=float(monitor.stopped_at),
        diverged_because=monitor.because,
        wall_time=wall_time,
        path="fast" if systems.fast else "drake",
    )


def log_final_sample(loggers: dict[str, VectorLogSink], root_context: Context) -> None:
    """Logs the final time when the periodic samples missed it (a log_period that does
    not divide the duration, or a stop between samples), if the state there is finite."""
    state = loggers["state"]
    state_context = state.GetMyContextFromRoot(root_context)
    times = state.GetLog(state_context).sample_times()
    if (times.size and times[-1] >= root_context.get_time() - 1e-12) or not np.all(
            np.isfinite(state.get_input_port().Eval(state_context))):
        return
    for logger in loggers.values():
        logger.ForcedPublish(logger.GetMyContextFromRoot(root_context))


def apply_simulator_config(simulator: Simulator, config: SimulatorConfig, max_step_size: float) -> None:
    """ApplySimulatorConfig with the integrator's step capped at ``max_step_size``."""
    config = copy.copy(config)
    config.max_step_size = max_step_size
    ApplySimulatorConfig(config, simulator)


def _advance(simulator: Simulator, duration: float, show_progress: bool) -> None:
    """AdvanceTo in slices so a progress bar can follow; stops at a termination, and
    at a Ctrl+C (KeyboardInterrupt) within a slice of it."""
    from tqdm import tqdm

    slices = max(1, int(np.ceil(duration / 0.05)))
    with tqdm(total=duration, unit="s sim", disable=None if show_progress else True, leave=False,
              bar_format="{l_bar}{bar}| {n:.2f}/{total:.2f} s") as progress, \
            deferred_interrupt() as interrupted:
        for k in range(1, slices + 1):
            target = min(duration, k * duration / slices)
            status = simulator.AdvanceTo(target)
            if interrupted:
                raise KeyboardInterrupt
            progress.update(target - progress.n)
            if status.reason() == status.ReturnReason.kReachedTerminationCondition:
                break
