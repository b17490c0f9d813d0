"""``wbimp run`` for platform-only studies: the type (1,2) base alone on a trajectory.

A platform study (``study: platform``) simulates the 145 kg base on a PlanarJoint in a
continuous MultibodyPlant, driven by the type (1,2) platform (docs/architecture.md, section 6) that
tracks ``base_trajectory``: an analytic r_des(t) (:class:`BaseTrajectorySource`), or
for ``kind: admittance`` the admittance of eq. (3) pushed by a constant tau_ext with
tau_virt = 0 (the platform as a pure admittance). No upper body, no controller
sampling: this is the platform's own tracking, slip and steering behaviour.

:func:`run_platform_scenario` writes summary.json, log.npz, path.png, steering.png,
wheel_speeds.png, recording.html (a Meshcat animation of the wheels) and the resolved
scenario.yaml, all together once complete.
"""

import dataclasses
import functools
import json
import math
import time
from pathlib import Path

import numpy as np

from pydrake.geometry import Box, Cylinder, Meshcat, MeshcatAnimation, Rgba
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.multibody.plant import MultibodyPlant
from pydrake.systems.analysis import ApplySimulatorConfig, Simulator
from pydrake.systems.framework import Context, Diagram, DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource, LogVectorOutput, VectorLogSink

from wbimp_drake.output import platform_plots
from wbimp_drake.control.admittance import AdmittanceSystem
from wbimp_drake.platforms.base_trajectories import BaseTrajectorySource
from wbimp_drake.platforms.body import add_plant_body
from wbimp_drake.platforms.ports import PlatformPorts
from wbimp_drake.common.errors import ConfigError
from wbimp_drake.platforms.type12.builder import (
    PLATFORM_LENGTH, PLATFORM_WIDTH, add_type12_base_body, add_type12_platform)
from wbimp_drake.output.files import atomic_directory, check_replaceable, output_directory, write_atomically
from wbimp_drake.loop.monitor import RunMonitor, port_value
from wbimp_drake.scenario.loading import dump_scenario
from wbimp_drake.scenario.schema import PlatformScenario
from wbimp_drake.studies.whole_body_run import RUN_FILES

# Frames per second of the Meshcat recording.
_RECORDING_FPS = 30


@dataclasses.dataclass
class PlatformSystems:
    """What :func:`build_platform_simulation` put in its Diagram."""

    plant: MultibodyPlant
    platform: PlatformPorts
    reference: BaseTrajectorySource | AdmittanceSystem
    loggers: dict[str, VectorLogSink]


@dataclasses.dataclass
class PlatformLog:
    """One platform run: signals sampled every simulation.log_period, rows = samples,
    and extremes taken at every integrator step (so no peak falls between samples)."""

    time: np.ndarray  # (N,) s
    q: np.ndarray  # (N, 3) base pose (x, y, theta), world (m, m, rad)
    v: np.ndarray  # (N, 3) its rate, world (m/s, m/s, rad/s)
    r_des: np.ndarray  # (N, 3)
    rd_des: np.ndarray  # (N, 3)
    steering_angles: np.ndarray  # (N, n_w) rad
    steering_rates: np.ndarray  # (N, n_w) rad/s
    wheel_angles: np.ndarray  # (N, n_w) rad, wheel spin
    drive_speeds: np.ndarray  # (N, n_w) rad/s
    steering_rate_cmd: np.ndarray  # (N, n_w) rad/s
    drive_speed_cmd: np.ndarray  # (N, n_w) rad/s
    slip_speed: np.ndarray  # (N,) m/s
    mobility: np.ndarray  # (N,) eta, m/s
    wheel_positions: np.ndarray  # (n_w, 2) contact points in the platform frame, m
    step_max_slip_speed: float  # m/s
    step_max_steering_rate: float  # rad/s
    step_max_wheel_speed: float  # rad/s
    step_tracking_error_max: float  # m
    step_tracking_error_max_converged: float  # m, t >= settle
    step_yaw_error_max: float  # rad
    step_yaw_error_max_converged: float  # rad, t >= settle
    finite: bool  # every state stayed finite
    stopped_because: str  # "" when the run reached its duration
    sim_time: float  # s
    wall_time: float  # s

    def arrays(self) -> dict[str, np.ndarray]:
        return {field.name: np.asarray(getattr(self, field.name))
                for field in dataclasses.fields(self)}

    def position_error(self) -> np.ndarray:
        """|(x, y) - (x_des, y_des)| per sample (m)."""
        return np.linalg.norm(self.q[:, 0:2] - self.r_des[:, 0:2], axis=1)


def build_platform_simulation(scenario: PlatformScenario) -> tuple[Diagram, PlatformSystems]:
    """The platform-only Diagram of a ``study: platform`` scenario, with loggers.

    Returns (diagram, PlatformSystems).
    """
    _require_platform_study(scenario)
    trajectory = scenario.base_trajectory
    builder = DiagramBuilder()
    body = add_plant_body(builder, populate=add_type12_base_body, platform=functools.partial(
        _add_platform, builder=builder, config=scenario.platform.type12))
    plant, ports = body.plant, body.platform

    if trajectory.kind == "admittance":
        reference = builder.AddNamedSystem(
            "admittance", AdmittanceSystem(trajectory.mass, trajectory.damping))
        tau_virt = builder.AddNamedSystem("tau_virt", ConstantVectorSource(np.zeros(3)))
        tau_ext = builder.AddNamedSystem(
            "tau_ext", ConstantVectorSource(np.asarray(trajectory.tau_ext, dtype=float)))
        builder.Connect(tau_virt.get_output_port(), reference.get_tau_virt_input_port())
        builder.Connect(tau_ext.get_output_port(), reference.get_tau_ext_input_port())
    else:
        reference = builder.AddNamedSystem(
            "base_trajectory", BaseTrajectorySource(trajectory.make_trajectory()))
    builder.Connect(reference.get_r_des_output_port(), ports.r_des)
    builder.Connect(reference.get_rd_des_output_port(), ports.rd_des)
    builder.Connect(reference.get_rdd_des_output_port(), ports.rdd_des)

    period = scenario.simulation.log_period
    outputs = {
        "state": plant.get_state_output_port(),
        "r_des": reference.get_r_des_output_port(),
        "rd_des": reference.get_rd_des_output_port(),
        "steering_angles": ports.outputs["steering_angles"],
        "steering_rates": ports.outputs["steering_rates"],
        "wheel_angles": ports.outputs["wheel_angles"],
        "drive_speeds": ports.outputs["drive_speeds"],
        "steering_rate_cmd": ports.outputs["steering_rate_cmd"],
        "drive_speed_cmd": ports.outputs["drive_speed_cmd"],
        "slip_speed": ports.outputs["slip_speed"],
        "mobility": ports.outputs["mobility"],
    }
    loggers = {name: LogVectorOutput(port, builder, period) for name, port in outputs.items()}
    diagram = builder.Build()
    diagram.set_name("type12_platform_simulation")
    return diagram, PlatformSystems(plant, ports, reference, loggers)


def _add_platform(plant, *, builder, config):
    return add_type12_platform(builder, config=config, plant=plant)


def simulate_platform(scenario: PlatformScenario) -> PlatformLog:
    """Simulates a platform study for simulation.duration; returns a PlatformLog.

    A run whose state stops being finite ends there (finite = False), cleanly.
    """
    diagram, systems = build_platform_simulation(scenario)
    simulator = Simulator(diagram)
    ApplySimulatorConfig(scenario.simulation.simulator, simulator)
    context = simulator.get_mutable_context()
    extremes = dict.fromkeys(("slip", "steering_rate", "wheel_speed", "error",
                              "error_converged", "yaw", "yaw_converged"), 0.0)
    monitor = RunMonitor(diagram, checks=[_finite_state], observers=[
        _extremes_observer(systems, scenario.base_trajectory.settle, extremes)])
    simulator.set_monitor(monitor)
    stopped = ""
    wall_start = time.perf_counter()
    try:
        simulator.Initialize()
        simulator.AdvanceTo(scenario.simulation.duration)
    except RuntimeError as error:  # e.g. the integrator fails on a diverging state
        stopped = f"the simulation stopped: {str(error).splitlines()[0]}"
    wall_time = time.perf_counter() - wall_start
    because = monitor.because or stopped

    logs = {name: logger.FindLog(context) for name, logger in systems.loggers.items()}
    data = {name: log.data().T.copy() for name, log in logs.items()}
    state = data["state"]
    arrays = dict(
        time=logs["state"].sample_times().copy(), q=state[:, 0:3], v=state[:, 3:6],
        r_des=data["r_des"], rd_des=data["rd_des"],
        steering_angles=data["steering_angles"], steering_rates=data["steering_rates"],
        wheel_angles=data["wheel_angles"], drive_speeds=data["drive_speeds"],
        steering_rate_cmd=data["steering_rate_cmd"], drive_speed_cmd=data["drive_speed_cmd"],
        slip_speed=data["slip_speed"][:, 0], mobility=data["mobility"][:, 0])
    finite = not because and all(np.all(np.isfinite(a)) for a in arrays.values())
    return PlatformLog(
        **arrays,
        wheel_positions=scenario.platform.type12.geometry.positions(),
        step_max_slip_speed=extremes["slip"],
        step_max_steering_rate=extremes["steering_rate"],
        step_max_wheel_speed=extremes["wheel_speed"],
        step_tracking_error_max=extremes["error"],
        step_tracking_error_max_converged=extremes["error_converged"],
        step_yaw_error_max=extremes["yaw"],
        step_yaw_error_max_converged=extremes["yaw_converged"],
        finite=bool(finite),
        stopped_because=because or ("" if finite else "a logged signal is not finite"),
        sim_time=float(context.get_time()),
        wall_time=float(wall_time),
    )


def _finite_state(root_context):
    """A RunMonitor check: stop once the state is not finite."""
    if not np.all(np.isfinite(root_context.get_continuous_state_vector().CopyToVector())):
        return "the state is not finite"
    return ""


def _extremes_observer(systems, settle, extremes):
    """A RunMonitor observer: the largest errors, slip and rates at every step."""
    ports = systems.platform

    def observe(root_context: Context) -> None:
        q = port_value(systems.plant.get_state_output_port(), root_context)[0:3]
        r_des = port_value(systems.reference.get_r_des_output_port(), root_context)
        error = float(np.linalg.norm(q[0:2] - r_des[0:2]))
        yaw = abs(float(q[2] - r_des[2]))
        rates = port_value(ports.outputs["steering_rates"], root_context)
        speeds = port_value(ports.outputs["drive_speeds"], root_context)
        updates = {"slip": float(port_value(ports.outputs["slip_speed"], root_context)[0]),
                   "steering_rate": float(np.abs(rates).max()),
                   "wheel_speed": float(np.abs(speeds).max()), "error": error, "yaw": yaw}
        if root_context.get_time() >= settle:
            updates.update(error_converged=error, yaw_converged=yaw)
        for key, number in updates.items():
            extremes[key] = max(extremes[key], number)

    return observe


def summarize_platform(scenario: PlatformScenario, log: PlatformLog) -> dict:
    """The numbers a reader judges a platform run by (JSON-ready; null for NaN)."""
    trajectory = scenario.base_trajectory
    error = log.position_error()
    goal = None
    if trajectory.kind != "admittance":
        final = trajectory.make_trajectory().final()
        goal = None if final is None else np.asarray(final, dtype=float)
    final_pose = log.q[-1] if len(log.time) else np.full(3, np.nan)
    summary = {
        "description": scenario.description,
        "study": scenario.study,
        "kind": trajectory.kind,
        "tracking_error_rms": float(np.sqrt(np.mean(error**2))) if error.size else math.nan,
        "tracking_error_max": log.step_tracking_error_max,
        "tracking_error_max_converged": log.step_tracking_error_max_converged,
        "settle": float(trajectory.settle),
        "yaw_error_max": log.step_yaw_error_max,
        "yaw_error_max_converged": log.step_yaw_error_max_converged,
        "max_slip_speed": log.step_max_slip_speed,
        "max_steering_rate": log.step_max_steering_rate,
        "max_wheel_speed": log.step_max_wheel_speed,
        "final_pose": final_pose.tolist(),
        "goal": None if goal is None else goal.tolist(),
        "goal_error": None if goal is None else float(np.linalg.norm(final_pose[0:2] - goal[0:2])),
        "goal_error_yaw": None if goal is None else float(abs(final_pose[2] - goal[2])),
        "all_finite": log.finite,
        "stopped_because": log.stopped_because,
        "sim_time": log.sim_time,
        "wall_time": log.wall_time,
        "real_time_factor": log.sim_time / max(log.wall_time, 1e-9),
    }
    return _json_ready(summary)


def platform_result_line(summary: dict) -> str:
    """The one line the CLI prints for a platform run."""

    def mm(key: str) -> str:
        value = summary[key]
        return "n/a" if value is None else f"{1000 * value:.2f} mm"

    slip = summary["max_slip_speed"]
    line = (f"tracking error max {mm('tracking_error_max')} "
            f"({mm('tracking_error_max_converged')} after {summary['settle']:g} s), "
            f"max slip {'n/a' if slip is None else f'{slip:.1e} m/s'}, "
            f"real-time factor {summary['real_time_factor']:.2f}")
    if not summary["all_finite"]:
        line += f"; NOT finite: {summary['stopped_because']}"
    return line


def run_platform_scenario(scenario: PlatformScenario, out_dir: str | Path, *, html: bool = True) -> dict:
    """Simulates a platform study and writes its files into out_dir as a whole (see
    wbimp_drake.output.files.atomic_directory); out_dir is checked first. Returns the
    summary."""
    _require_platform_study(scenario)
    out_dir = output_directory(out_dir)
    check_replaceable(out_dir, RUN_FILES, "wbimp run")
    log = simulate_platform(scenario)
    summary = summarize_platform(scenario, log)
    page = _recording(scenario, log) if html else None
    with atomic_directory(out_dir, RUN_FILES, "wbimp run") as tmp:
        _write_platform_run(tmp, scenario, log, summary, page)
    return summary


def _write_platform_run(out_dir, scenario, log, summary, page):
    title = scenario.description
    config = scenario.platform.type12

    def save_npz(tmp: str) -> None:
        with open(tmp, "wb") as stream:
            np.savez(stream, **log.arrays())

    write_atomically(out_dir / "log.npz", save_npz)
    write_atomically(out_dir / "path.png", lambda tmp: platform_plots.plot_path(
        log, tmp, title=title, settle=scenario.base_trajectory.settle))
    write_atomically(out_dir / "steering.png", lambda tmp: platform_plots.plot_steering(
        log, tmp, title=title, rate_limit=config.steering_rate_limit))
    write_atomically(out_dir / "wheel_speeds.png", lambda tmp: platform_plots.plot_wheel_speeds(
        log, tmp, title=title, speed_limit=config.wheel_speed_limit))
    if page is not None:
        write_atomically(out_dir / "recording.html", lambda tmp: Path(tmp).write_text(page))
    write_atomically(out_dir / "scenario.yaml", lambda tmp: dump_scenario(scenario, tmp))
    write_atomically(out_dir / "summary.json",
                     lambda tmp: Path(tmp).write_text(json.dumps(summary, indent=2) + "\n"))


def _require_platform_study(scenario):
    if not isinstance(scenario, PlatformScenario):
        raise ConfigError(f"study must be 'platform' for a platform run, got {scenario.study!r}")
    scenario.validate()


def _json_ready(value):
    """NaN and inf become null (JSON has neither); numpy scalars become Python's."""
    if isinstance(value, dict):
        return {key: _json_ready(item) for key, item in value.items()}
    if isinstance(value, (list, tuple)):
        return [_json_ready(item) for item in value]
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    if isinstance(value, (float, np.floating)):
        return float(value) if math.isfinite(value) else None
    return value


# ---------------------------------------------------------------------------------
# The Meshcat recording.


def _recording(scenario, log):
    """A self-contained HTML page animating the run: the base (translucent box), its
    wheels steering (about z at each wheel position) and spinning (about the axle,
    a bar across each tyre shows it), the desired pose and path."""
    geometry = scenario.platform.type12.geometry
    radius = geometry.wheel_radius
    positions = geometry.positions()
    meshcat = Meshcat()
    body_height = 0.25
    meshcat.SetObject("/platform/body", Box(PLATFORM_LENGTH, PLATFORM_WIDTH, body_height),
                      Rgba(0.55, 0.62, 0.75, 0.45))
    meshcat.SetTransform("/platform/body",
                         RigidTransform([0.0, 0.0, 2 * radius + 0.02 + body_height / 2]))
    # The body's front, so its heading shows.
    meshcat.SetObject("/platform/front", Box(0.04, PLATFORM_WIDTH * 0.8, 0.04),
                      Rgba(0.85, 0.2, 0.15, 1.0))
    meshcat.SetTransform("/platform/front", RigidTransform(
        [PLATFORM_LENGTH / 2, 0.0, 2 * radius + 0.02 + body_height]))
    for i in range(len(positions)):
        hub = f"/platform/wheel_{i}/hub"
        meshcat.SetObject(f"{hub}/tyre", Cylinder(radius, 0.05), Rgba(0.12, 0.12, 0.12, 1.0))
        # Cylinders lie along z: turn the tyre's axis onto the axle, the wheel's y.
        meshcat.SetTransform(f"{hub}/tyre",
                             RigidTransform(RotationMatrix.MakeXRotation(math.pi / 2)))
        meshcat.SetObject(f"{hub}/spoke", Box(1.9 * radius, 0.056, 0.025),
                          Rgba(0.95, 0.75, 0.1, 1.0))
    meshcat.SetObject("/desired_pose", Box(0.3, 0.06, 0.01), Rgba(0.1, 0.7, 0.2, 0.8))
    if len(log.time) > 1:
        vertices = np.vstack([log.r_des[:, 0:2].T, np.full(len(log.time), 0.003)])
        meshcat.SetLine("/desired_path", vertices, 2.0, Rgba(0.1, 0.7, 0.2, 1.0))

    animation = MeshcatAnimation(_RECORDING_FPS)
    if len(log.time):
        frame_times = np.arange(0.0, log.time[-1] + 1e-9, 1.0 / _RECORDING_FPS)

        def frames(signal: np.ndarray) -> np.ndarray:
            return np.stack([np.interp(frame_times, log.time, signal[:, k])
                             for k in range(signal.shape[1])], axis=1)

        pose, pose_des = frames(log.q), frames(log.r_des)
        steering, spin = frames(log.steering_angles), frames(log.wheel_angles)
        finite = np.all(np.isfinite(np.hstack([pose, pose_des, steering, spin])), axis=1)
        # A run that stopped on a non-finite state is shown up to its last finite frame.
        num_frames = int(np.argmin(finite)) if not finite.all() else len(frame_times)
        for frame in range(num_frames):
            x, y, theta = pose[frame]
            animation.SetTransform(frame, "/platform", RigidTransform(
                RotationMatrix.MakeZRotation(theta), [x, y, 0.0]))
            x_des, y_des, theta_des = pose_des[frame]
            animation.SetTransform(frame, "/desired_pose", RigidTransform(
                RotationMatrix.MakeZRotation(theta_des), [x_des, y_des, 0.005]))
            for i, (x_i, y_i) in enumerate(positions):
                animation.SetTransform(frame, f"/platform/wheel_{i}", RigidTransform(
                    RotationMatrix.MakeZRotation(steering[frame, i]), [x_i, y_i, radius]))
                animation.SetTransform(frame, f"/platform/wheel_{i}/hub", RigidTransform(
                    RotationMatrix.MakeYRotation(spin[frame, i]), [0.0, 0.0, 0.0]))
    meshcat.SetAnimation(animation)
    return meshcat.StaticHtml()
