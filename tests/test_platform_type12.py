"""The type (1,2) platform: config, each LeafSystem on its own, and closed-loop runs.

The closed-loop tests build their own small Diagram: a continuous MultibodyPlant with
only the 145 kg base on a PlanarJoint, the platform, and an analytic r_des(t) source.
"""

from __future__ import annotations

from dataclasses import dataclass, field
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from pydrake.autodiffutils import AutoDiffXd
from pydrake.common.yaml import yaml_dump_typed, yaml_load_typed
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import RevoluteJoint, RotationalInertia, SpatialInertia
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import (
    DiagramBuilder,
    InputPortIndex,
    LeafSystem,
    OutputPortSelection,
)
from pydrake.systems.primitives import (
    Linearize,
    LogVectorOutput,
    Multiplexer,
)

from wbimp_drake.platforms.base_trajectories import (
    BaseTrajectorySource,
    Circle,
    FigureEightThereAndBack,
    PointToPoint,
    RotationAboutPoint,
)
from wbimp_drake.common.errors import ConfigError
from wbimp_drake.platforms.type12.builder import (
    PLATFORM_MASS,
    add_type12_base_body,
    add_type12_platform,
)
from wbimp_drake.platforms.type12.config import Type12Config
from wbimp_drake.platforms.type12.systems import (
    BaseVelocityServo,
    Type12VelocityController,
    WheelVelocityLoops,
)
from wbimp_drake.platforms.type12.kinematics import (
    Type12Geometry,
    characteristic_length,
    fold_steering_angle,
    mobility_from_twist,
    wheel_states_from_twist,
)

DEFAULT = Type12Config()
RADIUS = DEFAULT.geometry.wheel_radius
LENGTH = characteristic_length(DEFAULT.geometry.positions())


# ---------------------------------------------------------------------------------
# The closed loop.


@dataclass
class BaseOnlyLoop:
    """The platform alone on its base body (not the library's whole-body ClosedLoop)."""

    diagram: object
    plant: MultibodyPlant
    ports: object
    loggers: dict = field(default_factory=dict)


def build_base_only_loop(config: Type12Config, trajectory, upper_body_torque=None):
    """Plant (base, optionally an upper-body link on a revolute joint), platform,
    trajectory source; `upper_body_torque` (a LeafSystem output of size 1) drives the
    upper-body joint through a Multiplexer with f_r."""
    builder = DiagramBuilder()
    plant = builder.AddNamedSystem("plant", MultibodyPlant(time_step=0.0))
    base_joint = add_type12_base_body(plant)
    if upper_body_torque is not None:
        # 20 kg at 0.3 m from a vertical axis through the base: swinging it shakes
        # the base sideways and in yaw.
        link = plant.AddRigidBody("upper_body", SpatialInertia.MakeFromCentralInertia(
            20.0, [0.3, 0.0, 0.0], RotationalInertia(0.02, 0.02, 0.02)))
        plant.AddJoint(RevoluteJoint("torso", base_joint.child_body().body_frame(),
                                     link.body_frame(), [0.0, 0.0, 1.0]))
    plant.Finalize()
    ports = add_type12_platform(builder, config=config, plant=plant)
    source = builder.AddNamedSystem("trajectory", BaseTrajectorySource(trajectory))
    builder.Connect(source.GetOutputPort("r_des"), ports.r_des)
    builder.Connect(source.GetOutputPort("rd_des"), ports.rd_des)
    builder.Connect(source.GetOutputPort("rdd_des"), ports.rdd_des)
    builder.Connect(plant.get_state_output_port(), ports.plant_state)
    if upper_body_torque is None:
        builder.Connect(ports.f_r, plant.get_applied_generalized_force_input_port())
    else:
        torque = builder.AddNamedSystem("upper_body_torque", upper_body_torque)
        mux = builder.AddNamedSystem("generalized_force", Multiplexer([3, 1]))
        builder.Connect(ports.f_r, mux.get_input_port(0))
        builder.Connect(torque.get_output_port(), mux.get_input_port(1))
        builder.Connect(mux.get_output_port(), plant.get_applied_generalized_force_input_port())
    loggers = {
        "state": LogVectorOutput(plant.get_state_output_port(), builder),
        "r_des": LogVectorOutput(source.GetOutputPort("r_des"), builder),
    }
    for name in ("steering_angles", "drive_speeds", "steering_rate_cmd", "drive_speed_cmd",
                 "slip_speed", "wheel_twist", "mobility"):
        loggers[name] = LogVectorOutput(ports.outputs[name], builder)
    return BaseOnlyLoop(builder.Build(), plant, ports, loggers)


@dataclass
class Run:
    """Logged signals of one simulation: times and data (rows = signal entries)."""

    logs: dict

    def times(self, name):
        return self.logs[name][0]

    def data(self, name):
        return self.logs[name][1]

    def position_error(self):
        return np.linalg.norm(self.data("state")[0:2] - self.data("r_des")[0:2], axis=0)

    def yaw_error(self):
        return np.abs(self.data("state")[2] - self.data("r_des")[2])

    def max_slip(self, after=0.0):
        times = self.times("slip_speed")
        return float(np.max(self.data("slip_speed")[0][times >= after]))


def simulate(loop: BaseOnlyLoop, duration: float, context=None) -> Run:
    context = context if context is not None else loop.diagram.CreateDefaultContext()
    simulator = Simulator(loop.diagram, context)
    simulator.AdvanceTo(duration)
    return Run({name: (logger.FindLog(context).sample_times().copy(),
                       logger.FindLog(context).data().copy())
                for name, logger in loop.loggers.items()})


def assert_finite_and_within_limits(run: Run, config: Type12Config):
    for name in run.logs:
        assert np.all(np.isfinite(run.data(name))), name
    assert np.max(np.abs(run.data("steering_rate_cmd"))) <= config.steering_rate_limit
    assert np.max(np.abs(run.data("drive_speed_cmd"))) <= config.wheel_speed_limit


# ---------------------------------------------------------------------------------
# Config.


def test_default_config_is_valid():
    DEFAULT.validate()
    np.testing.assert_allclose(DEFAULT.initial_direction(), [1.0, 0.0, 0.0])
    np.testing.assert_allclose(DEFAULT.initial_steering_angles(), np.zeros(4))
    # The steering-angle loop is damped with ratio sqrt(omega_s / (4 k)) >= 0.7.
    assert DEFAULT.steering_angle_gain <= DEFAULT.steering_bandwidth / 2


@pytest.mark.parametrize("changes, field_name, value", [
    (dict(geometry=Type12Geometry(wheel_radius=-0.1)), "platform.geometry.wheel_radius",
     "-0.1"),
    (dict(geometry=Type12Geometry(wheel_positions=[[0.4, 0.2]])),
     "platform.geometry.wheel_positions", "got 1"),
    (dict(geometry=Type12Geometry(wheel_positions=[[0.4, 0.0], [0.0, 0.0], [-0.4, 0.0]])),
     "platform.geometry.wheel_positions", "one line"),
    (dict(geometry=Type12Geometry(
        wheel_positions=[[0.4, 0.2], [0.4, 0.2], [-0.4, 0.2], [-0.4, -0.2]])),
     "platform.geometry.wheel_positions", "coincide"),
    (dict(K_P=[25.0, -1.0, 25.0]), r"platform.K_P\[1\]", "-1.0"),
    (dict(K_D=[10.0, 10.0]), "platform.K_D", "3 entries"),
    (dict(K_D=[10.0, 10.0, 0.0]), r"platform.K_D\[2\]", "0.0"),
    (dict(steering_bandwidth=0.0), "platform.steering_bandwidth", "0.0"),
    (dict(drive_bandwidth=-5.0), "platform.drive_bandwidth", "-5.0"),
    (dict(steering_angle_gain=float("inf")), "platform.steering_angle_gain", "inf"),
    (dict(servo_bandwidth=0.0), "platform.servo_bandwidth", "0.0"),
    (dict(steering_rate_limit=-1.0), "platform.steering_rate_limit", "-1.0"),
    (dict(wheel_speed_limit=0.0), "platform.wheel_speed_limit", "0.0"),
    (dict(eta_epsilon=0.0), "platform.eta_epsilon", "0.0"),
    (dict(icr_epsilon=-0.05), "platform.icr_epsilon", "-0.05"),
    (dict(initial_twist_direction=[0.0, 0.0, 0.0]), "platform.initial_twist_direction",
     "all zero"),
    (dict(initial_twist_direction=[1.0, 0.0]), "platform.initial_twist_direction",
     "3 entries"),
])
def test_bad_config_raises_config_error_naming_the_field(changes, field_name, value):
    config = Type12Config(**changes)
    with pytest.raises(ConfigError, match=f"^{field_name}") as error:
        config.validate()
    assert value in str(error.value) and "\n" not in str(error.value)
    # Every way in refuses it too, before adding anything.
    with pytest.raises(ConfigError, match=field_name):
        Type12VelocityController(config)
    with pytest.raises(ConfigError, match=field_name):
        WheelVelocityLoops(config)
    builder = DiagramBuilder()
    plant = builder.AddSystem(MultibodyPlant(time_step=0.0))
    add_type12_base_body(plant)
    plant.Finalize()
    with pytest.raises(ConfigError, match=field_name):
        add_type12_platform(builder, config=config, plant=plant)
    assert len(builder.GetSystems()) == 1


def test_config_round_trips_through_yaml():
    config = Type12Config(geometry=Type12Geometry(
        wheel_positions=[[0.5, 0.3], [0.5, -0.3], [-0.4, 0.0]], wheel_radius=0.08),
        K_P=[16.0, 16.0, 9.0], steering_bandwidth=80.0)
    text = yaml_dump_typed(config)
    assert yaml_load_typed(schema=Type12Config, data=text) == config
    partial = yaml_load_typed(schema=Type12Config, data="geometry: {wheel_radius: 0.2}")
    assert partial.geometry.wheel_radius == 0.2
    assert partial.geometry.wheel_positions == DEFAULT.geometry.wheel_positions


def test_config_error_is_a_value_error_with_the_issue_wording():
    with pytest.raises(ValueError, match=r"platform\.geometry\.wheel_radius must be .*> 0, "
                                         r"got -0\.1$"):
        Type12Config(geometry=Type12Geometry(wheel_radius=-0.1)).validate()


# ---------------------------------------------------------------------------------
# Type12VelocityController on its own.


def controller_context(controller, *, eta=0.0, direction=(1.0, 0.0, 0.0),
                       base_state=(0, 0, 0, 0, 0, 0), r_des=None, rd_des=None,
                       rdd_des=(0, 0, 0), steering_angles=None):
    context = controller.CreateDefaultContext()
    base_state = np.asarray(base_state, dtype=float)
    controller.get_base_state_input_port().FixValue(context, base_state)
    controller.get_r_des_input_port().FixValue(
        context, base_state[0:3] if r_des is None else np.asarray(r_des))
    controller.get_rd_des_input_port().FixValue(
        context, base_state[3:6] if rd_des is None else np.asarray(rd_des, dtype=float))
    controller.get_rdd_des_input_port().FixValue(context, np.asarray(rdd_des, dtype=float))
    controller.get_steering_angles_input_port().FixValue(
        context, np.zeros(4) if steering_angles is None else steering_angles)
    context.SetContinuousState(np.r_[eta, direction])
    return context


def evaluate(controller, context):
    return (controller.get_steering_rate_cmd_output_port().Eval(context),
            controller.get_drive_speed_cmd_output_port().Eval(context),
            controller.get_drive_accel_ff_output_port().Eval(context),
            controller.EvalTimeDerivatives(context).CopyToVector())


def test_controller_ports_and_default_state():
    controller = Type12VelocityController(DEFAULT)
    sizes = {controller.get_input_port(i).get_name(): controller.get_input_port(i).size()
             for i in range(controller.num_input_ports())}
    assert sizes == {"r_des": 3, "rd_des": 3, "rdd_des": 3, "base_state": 6,
                     "steering_angles": 4}
    outputs = {controller.get_output_port(i).get_name(): controller.get_output_port(i).size()
               for i in range(controller.num_output_ports())}
    assert outputs == {"steering_rate_cmd": 4, "drive_speed_cmd": 4, "drive_accel_ff": 4,
                       "mobility": 4}
    context = controller.CreateDefaultContext()
    np.testing.assert_array_equal(context.get_continuous_state_vector().CopyToVector(),
                                  [0.0, 1.0, 0.0, 0.0])
    assert context.num_numeric_parameter_groups() == 3


@pytest.mark.parametrize("theta", [0.0, math.pi / 2, -2.0])
def test_controller_straight_forward_by_hand(theta):
    # Driving forward at 0.5 m/s, 1 cm behind, asked to accelerate at 0.2 m/s^2:
    # rdd = 0.2 + K_P 0.01 = 0.45 along the heading; no steering.
    controller = Type12VelocityController(DEFAULT)
    heading = np.array([math.cos(theta), math.sin(theta)])
    context = controller_context(
        controller, eta=0.5, base_state=np.r_[0.0, 0.0, theta, 0.5 * heading, 0.0],
        r_des=np.r_[0.01 * heading, theta], rd_des=np.r_[0.5 * heading, 0.0],
        rdd_des=np.r_[0.2 * heading, 0.0])
    steering_rates, drive_speeds, drive_accels, derivatives = evaluate(controller, context)
    np.testing.assert_allclose(steering_rates, 0.0, atol=1e-14)
    np.testing.assert_allclose(drive_speeds, 0.5 / RADIUS, rtol=1e-14)
    np.testing.assert_allclose(drive_accels, 0.45 / RADIUS, rtol=1e-12)
    np.testing.assert_allclose(derivatives, [0.45, 0.0, 0.0, 0.0], atol=1e-12)


def test_controller_turns_the_direction_of_motion_by_hand():
    # Forward at eta = 0.5 m/s, asked for 0.3 m/s^2 sideways: w = 0, s_dot = 0.3 / 0.5
    # along y; every wheel's u = (1, 0), u_dot = (0, 0.6): steering rate
    # 0.6 / (1 + icr_epsilon^2) for all of them.
    controller = Type12VelocityController(DEFAULT)
    context = controller_context(controller, eta=0.5, base_state=[0, 0, 0, 0.5, 0, 0],
                                 rdd_des=[0.0, 0.3, 0.0])
    steering_rates, drive_speeds, drive_accels, derivatives = evaluate(controller, context)
    np.testing.assert_allclose(steering_rates, 0.6 / (1 + DEFAULT.icr_epsilon**2),
                               rtol=1e-12)
    np.testing.assert_allclose(drive_speeds, 0.5 / RADIUS, rtol=1e-14)
    np.testing.assert_allclose(drive_accels, 0.0, atol=1e-12)
    np.testing.assert_allclose(derivatives, [0.0, 0.0, 0.6, 0.0], atol=1e-12)


def test_controller_at_standstill_reorients_at_a_bounded_rate():
    # eta = 0 and a sideways request: s_dot = 0.3 / eta_epsilon = 15 is capped so the
    # wheels turn at 80 % of the steering-rate limit; nothing drives yet.
    controller = Type12VelocityController(DEFAULT)
    context = controller_context(controller, rdd_des=[0.0, 0.3, 0.0])
    steering_rates, drive_speeds, drive_accels, derivatives = evaluate(controller, context)
    allowed = 0.8 * DEFAULT.steering_rate_limit
    np.testing.assert_allclose(steering_rates, allowed, rtol=1e-12)
    np.testing.assert_allclose(drive_speeds, 0.0, atol=1e-15)
    np.testing.assert_allclose(drive_accels, 0.0, atol=1e-15)
    np.testing.assert_allclose(
        derivatives, [0.0, 0.0, allowed * (1 + DEFAULT.icr_epsilon**2), 0.0], rtol=1e-12)


def test_controller_evaluates_its_law_once_per_context(monkeypatch):
    from wbimp_drake.platforms.type12 import systems as platform_type12
    calls = []
    law = platform_type12.velocity_law

    def counted(*args):
        calls.append(1)
        return law(*args)

    monkeypatch.setattr(platform_type12, "velocity_law", counted)
    controller = Type12VelocityController(DEFAULT)
    context = controller_context(controller, eta=0.5, base_state=[0, 0, 0, 0.5, 0, 0],
                                 rdd_des=[0.0, 0.3, 0.0])
    first = evaluate(controller, context)
    assert len(calls) == 1  # three outputs and the derivatives share one evaluation
    controller.get_rdd_des_input_port().FixValue(context, np.array([0.0, -0.3, 0.0]))
    second = evaluate(controller, context)
    assert len(calls) == 2  # a new input invalidates it
    np.testing.assert_allclose(second[3][2], -first[3][2], rtol=1e-12)


def test_controller_at_standstill_and_at_rest_does_nothing():
    controller = Type12VelocityController(DEFAULT)
    context = controller_context(controller, base_state=[0.3, -0.2, 1.0, 0, 0, 0])
    for value in evaluate(controller, context):
        np.testing.assert_array_equal(value, 0.0)


def test_controller_with_the_icr_on_a_wheel_is_finite():
    # Rotation about the front-left wheel, with that wheel at an arbitrary angle.
    x_0, y_0 = DEFAULT.geometry.positions()[0]
    twist = np.array([0.4 * y_0, -0.4 * x_0, 0.4])
    eta, direction = mobility_from_twist(twist, LENGTH)
    angles, _ = wheel_states_from_twist(DEFAULT.geometry.positions(), RADIUS, twist,
                                        reference_angles=[1.1, 0, 0, 0])
    assert angles[0] == 1.1
    controller = Type12VelocityController(DEFAULT)
    c, s = math.cos(0.3), math.sin(0.3)
    velocity_W = [c * twist[0] - s * twist[1], s * twist[0] + c * twist[1], twist[2]]
    context = controller_context(controller, eta=eta, direction=direction,
                                 base_state=np.r_[0.0, 0.0, 0.3, velocity_W],
                                 rdd_des=[0.1, -0.2, 0.3], steering_angles=angles)
    steering_rates, drive_speeds, drive_accels, derivatives = evaluate(controller, context)
    for value in (steering_rates, drive_speeds, drive_accels, derivatives):
        assert np.all(np.isfinite(value))
    # The wheel at the ICR neither needs steering nor drive to stay put.
    np.testing.assert_allclose(drive_speeds[0], 0.0, atol=1e-12)
    assert abs(steering_rates[0]) < abs(steering_rates[1:]).max()


@settings(max_examples=300, deadline=None)
@given(
    eta=st.one_of(st.just(0.0), st.floats(-3.0, 3.0)),
    direction=st.tuples(*[st.floats(-1, 1)] * 3).filter(
        lambda v: np.linalg.norm(v) > 1e-3).map(lambda v: np.array(v) / np.linalg.norm(v)),
    pose_error=st.tuples(*[st.floats(-50, 50)] * 3).map(np.array),
    velocity=st.tuples(*[st.floats(-5, 5)] * 3).map(np.array),
    accel=st.tuples(*[st.floats(-100, 100)] * 3).map(np.array),
    theta=st.floats(-10, 10),
    angles=st.lists(st.floats(-7, 7), min_size=4, max_size=4).map(np.array),
)
def test_controller_commands_are_finite_and_bounded_everywhere(
        eta, direction, pose_error, velocity, accel, theta, angles):
    controller = Type12VelocityController(DEFAULT)
    context = controller_context(
        controller, eta=eta, direction=direction, base_state=np.r_[0, 0, theta, velocity],
        r_des=pose_error + [0, 0, theta], rd_des=np.zeros(3), rdd_des=accel,
        steering_angles=angles)
    steering_rates, drive_speeds, drive_accels, derivatives = evaluate(controller, context)
    for value in (steering_rates, drive_speeds, drive_accels, derivatives):
        assert np.all(np.isfinite(value))
    assert np.max(np.abs(steering_rates)) <= DEFAULT.steering_rate_limit
    assert np.max(np.abs(drive_speeds)) <= DEFAULT.wheel_speed_limit
    # The direction of motion turns no faster than the steering-rate limit.
    assert np.linalg.norm(derivatives[1:4]) <= DEFAULT.steering_rate_limit * (1 + 1e-12)


def test_controller_autodiff_matches_finite_differences():
    config = DEFAULT
    twist = np.array([0.3, 0.1, 0.4])
    eta, direction = mobility_from_twist(twist, LENGTH)
    angles, _ = wheel_states_from_twist(config.geometry.positions(), RADIUS, twist)
    angles = angles + np.array([0.01, -0.02, 0.015, 0.0])

    def outputs(r_des, controller):
        context = controller_context(
            controller, eta=eta, direction=direction,
            base_state=np.r_[0, 0, 0.2, 0.3, 0.1, 0.4], r_des=r_des, rd_des=[0.3, 0.1, 0.4],
            rdd_des=[0.05, -0.1, 0.02], steering_angles=angles)
        return np.concatenate([value.reshape(-1) for value in evaluate(controller, context)])

    r_des = np.array([0.01, -0.005, 0.21])
    controller_ad = Type12VelocityController(config).ToAutoDiffXd()
    r_des_ad = np.array([AutoDiffXd(value, row) for value, row in zip(r_des, np.eye(3))])
    jacobian = np.array([entry.derivatives() if entry.derivatives().size else np.zeros(3)
                         for entry in outputs(r_des_ad, controller_ad)])
    controller = Type12VelocityController(config)
    step = 1e-6
    numeric = np.stack([(outputs(r_des + step * e, controller)
                         - outputs(r_des - step * e, controller)) / (2 * step)
                        for e in np.eye(3)], axis=1)
    np.testing.assert_allclose(jacobian, numeric, rtol=1e-6, atol=1e-6)
    assert np.abs(jacobian).max() > 1.0


# ---------------------------------------------------------------------------------
# WheelVelocityLoops and BaseVelocityServo on their own.


def test_wheel_loops_linearize_to_first_order_lags():
    config = Type12Config(steering_bandwidth=40.0, drive_bandwidth=70.0)
    loops = WheelVelocityLoops(config)
    context = loops.CreateDefaultContext()
    n = 4
    for port in range(loops.num_input_ports()):
        loops.get_input_port(port).FixValue(context, np.zeros(n))
    zero, eye = np.zeros((n, n)), np.eye(n)
    expected_A = np.block([[zero, eye, zero, zero], [zero, -40 * eye, zero, zero],
                           [zero, zero, zero, eye], [zero, zero, zero, -70 * eye]])
    expected_B = {
        "steering_rate_cmd": np.vstack([zero, 40 * eye, zero, zero]),
        "drive_speed_cmd": np.vstack([zero, zero, zero, 70 * eye]),
        "drive_accel_ff": np.vstack([zero, zero, zero, eye]),
    }
    for port_name, B in expected_B.items():
        linear = Linearize(loops, context,
                           input_port_index=loops.GetInputPort(port_name).get_index(),
                           output_port_index=OutputPortSelection.kNoOutput)
        np.testing.assert_allclose(linear.A(), expected_A, atol=1e-12)
        np.testing.assert_allclose(linear.B(), B, atol=1e-12)


def test_wheel_loops_start_at_the_configured_direction_and_expose_their_state():
    config = Type12Config(initial_twist_direction=[0.0, 0.0, 1.0])  # spin in place
    loops = WheelVelocityLoops(config)
    context = loops.CreateDefaultContext()
    angles = loops.get_steering_angles_output_port().Eval(context)
    positions = config.geometry.positions()
    # Each wheel is perpendicular to its position vector.
    np.testing.assert_allclose(
        fold_steering_angle(angles - np.arctan2(positions[:, 1], positions[:, 0])
                            - math.pi / 2), 0.0, atol=1e-12)
    state = np.arange(16.0)
    context.SetContinuousState(state)
    for block, port in enumerate((loops.get_steering_angles_output_port(),
                                  loops.get_steering_rates_output_port(),
                                  loops.get_wheel_angles_output_port(),
                                  loops.get_drive_speeds_output_port())):
        np.testing.assert_array_equal(port.Eval(context), state[4 * block:4 * block + 4])


def test_base_servo_by_hand():
    damping = np.array([100.0, 200.0, 30.0])
    servo = BaseVelocityServo(damping)
    context = servo.CreateDefaultContext()
    theta = 0.4
    servo.get_base_state_input_port().FixValue(context, [1.0, 2.0, theta, 0.1, -0.2, 0.3])
    servo.get_wheel_twist_input_port().FixValue(context, [0.5, 0.2, -0.1])
    c, s = math.cos(theta), math.sin(theta)
    wheel_velocity_W = [c * 0.5 - s * 0.2, s * 0.5 + c * 0.2, -0.1]
    np.testing.assert_allclose(servo.get_f_r_output_port().Eval(context),
                               damping * (np.array(wheel_velocity_W) - [0.1, -0.2, 0.3]),
                               rtol=1e-14)
    linear = Linearize(servo, context, input_port_index=InputPortIndex(1))
    rotation = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    np.testing.assert_allclose(linear.D(), np.diag(damping) @ rotation, atol=1e-12)


@pytest.mark.parametrize("make", [
    lambda: Type12VelocityController(DEFAULT),
    lambda: WheelVelocityLoops(DEFAULT),
    lambda: BaseVelocityServo([1.0, 2.0, 3.0]),
])
def test_systems_convert_to_autodiff(make):
    system = make().ToAutoDiffXd()
    context = system.CreateDefaultContext()
    for index in range(system.num_input_ports()):
        port = system.get_input_port(index)
        port.FixValue(context, [AutoDiffXd(0.1 * (k + 1), [1.0]) for k in range(port.size())])
    for index in range(system.num_output_ports()):
        values = system.get_output_port(index).Eval(context)
        assert all(np.isfinite(v.value()) for v in values)
    if system.num_continuous_states():
        derivatives = system.EvalTimeDerivatives(context).CopyToVector()
        assert all(np.isfinite(d.value()) and np.all(np.isfinite(d.derivatives()))
                   for d in derivatives)


# ---------------------------------------------------------------------------------
# add_type12_platform.


def test_add_type12_platform_ports_and_servo_damping():
    builder = DiagramBuilder()
    plant = builder.AddNamedSystem("plant", MultibodyPlant(time_step=0.0))
    add_type12_base_body(plant)
    plant.Finalize()
    ports = add_type12_platform(builder, config=DEFAULT, plant=plant, name="base")
    assert (ports.kind, ports.plant_state.size(), ports.f_r.size()) == ("type12", 6, 3)
    assert {name: port.size() for name, port in ports.inputs.items()} == {
        "r_des": 3, "rd_des": 3, "rdd_des": 3}
    assert {name: port.size() for name, port in ports.outputs.items()} == {
        "steering_angles": 4, "steering_rates": 4, "wheel_angles": 4, "drive_speeds": 4,
        "steering_rate_cmd": 4, "drive_speed_cmd": 4, "slip_speed": 1, "wheel_twist": 3,
        "mobility": 4}
    assert not ports.traits.linearizable and ports.traits.feeds_back_r_des
    names = sorted(system.get_name() for system in builder.GetSystems())
    assert names == sorted(["plant", "base_base_state", "base_velocity_controller",
                            "base_wheel_loops", "base_twist_estimator", "base_base_servo"])
    # Damping = bandwidth * (mass, mass, I_zz) of a 0.79 x 0.45 m uniform box.
    inertia_zz = PLATFORM_MASS * (0.79**2 + 0.45**2) / 12
    context = ports.subsystems["base_servo"].CreateDefaultContext()
    np.testing.assert_allclose(
        context.get_numeric_parameter(0).CopyToVector(),
        DEFAULT.servo_bandwidth * np.array([PLATFORM_MASS, PLATFORM_MASS, inertia_zz]),
        rtol=1e-12)


def test_add_type12_platform_needs_a_finalized_plant():
    builder = DiagramBuilder()
    plant = builder.AddSystem(MultibodyPlant(time_step=0.0))
    add_type12_base_body(plant)
    with pytest.raises(ValueError, match="finalized"):
        add_type12_platform(builder, config=DEFAULT, plant=plant)


# ---------------------------------------------------------------------------------
# Closed loop.


FIGURE_EIGHT = FigureEightThereAndBack()


@pytest.fixture(scope="module")
def figure_eight_run():
    config = Type12Config(initial_twist_direction=FIGURE_EIGHT.initial_direction())
    return config, simulate(build_base_only_loop(config, FIGURE_EIGHT),
                            2 * FIGURE_EIGHT.period + 1.0)


@pytest.fixture(scope="module")
def circle_run():
    return simulate(build_base_only_loop(DEFAULT, Circle()), 10.0)


def test_standstill_stays_exactly_at_rest():
    run = simulate(build_base_only_loop(DEFAULT, PointToPoint((0.0, 0.0, 0.0))), 2.0)
    for name in ("state", "steering_rate_cmd", "drive_speed_cmd", "slip_speed", "mobility"):
        data = run.data(name)
        if name == "mobility":
            data = data[0]
        np.testing.assert_array_equal(data, 0.0, err_msg=name)


SINGULAR_STARTS = {
    "forward from rest": PointToPoint((1.0, 0.0, 0.0)),
    "backward from rest": PointToPoint((-0.5, 0.0, 0.0)),
    "sideways from rest": PointToPoint((0.0, 0.5, 0.0)),
    "spin in place from rest": PointToPoint((0.0, 0.0, 1.5)),
    "diagonal with turn from rest": PointToPoint((0.3, -0.5, 1.0)),
    "ICR on the front-left wheel": RotationAboutPoint(
        tuple(DEFAULT.geometry.positions()[0])),
}


@pytest.mark.parametrize("trajectory", SINGULAR_STARTS.values(), ids=SINGULAR_STARTS.keys())
def test_singular_starts_reach_the_target(trajectory):
    duration = trajectory.start + trajectory.duration + 2.0
    run = simulate(build_base_only_loop(DEFAULT, trajectory), duration)
    assert_finite_and_within_limits(run, DEFAULT)
    final_error = run.data("state")[0:3, -1] - trajectory.final()
    np.testing.assert_allclose(final_error, 0.0, atol=1e-4)
    assert run.position_error().max() < 0.01
    assert run.max_slip() < 1.5e-3


def test_sideways_start_reorients_the_wheels_before_driving():
    trajectory = SINGULAR_STARTS["sideways from rest"]
    run = simulate(build_base_only_loop(DEFAULT, trajectory), 2.0)
    angles = run.data("steering_angles")
    # Wheels start straight and end across, all four alike.
    np.testing.assert_allclose(angles[:, 0], 0.0)
    np.testing.assert_allclose(fold_steering_angle(angles[:, -1] - math.pi / 2), 0.0,
                               atol=1e-2)
    np.testing.assert_allclose(angles[:, -1], angles[0, -1], atol=1e-12)
    # While the wheels are more than 30 degrees off, the platform creeps at under a
    # tenth of the trajectory's top speed (1.875 * 0.5 m / 3 s).
    misaligned = np.abs(fold_steering_angle(angles[0] - math.pi / 2)) > math.radians(30)
    speeds = np.linalg.norm(run.data("state")[3:5], axis=0)
    assert misaligned.any()
    assert speeds[misaligned].max() < 0.1 * 1.875 * 0.5 / 3.0


def test_figure_eight_with_reversal_reaches_its_target(figure_eight_run):
    config, run = figure_eight_run
    assert_finite_and_within_limits(run, config)
    eta = run.data("mobility")[0]
    assert eta.max() > 0.5 and eta.min() < -0.5  # forwards, then backwards
    np.testing.assert_allclose(run.data("state")[0:3, -1], FIGURE_EIGHT.final(), atol=1e-4)
    assert run.position_error().max() < 2e-3
    # Reversing does not turn the wheels around: they barely steer at the reversal.
    times = run.times("steering_rate_cmd")
    at_reversal = np.abs(times - FIGURE_EIGHT.period) < 0.3
    assert np.abs(run.data("steering_rate_cmd")[:, at_reversal]).max() < 0.5


def test_circle_tracking_and_slip_at_default_gains(circle_run):
    run = circle_run
    assert_finite_and_within_limits(run, DEFAULT)
    converged = run.times("state") >= 4.0
    assert run.position_error()[converged].max() <= 5e-3
    assert run.yaw_error()[converged].max() <= 5e-3
    assert run.max_slip() <= 1e-3


def test_smooth_trajectories_barely_slip(figure_eight_run, circle_run):
    _, figure_eight = figure_eight_run
    assert figure_eight.max_slip() <= 1e-3
    assert circle_run.max_slip() <= 1e-3
    line = simulate(build_base_only_loop(DEFAULT, PointToPoint((1.0, 0.0, 0.0))), 4.0)
    assert line.max_slip() <= 1e-3


def test_tracking_error_shrinks_as_wheel_loop_bandwidth_grows():
    loop = build_base_only_loop(DEFAULT, Circle())
    errors, slips = [], []
    for bandwidth in (5.0, 15.0, 50.0):
        context = loop.diagram.CreateDefaultContext()
        loops_context = loop.ports.subsystems["wheel_loops"].GetMyMutableContextFromRoot(context)
        loops_context.get_mutable_numeric_parameter(0).SetFromVector([bandwidth, bandwidth])
        controller_context = loop.ports.subsystems["controller"].GetMyMutableContextFromRoot(context)
        controller_context.get_mutable_numeric_parameter(2).SetFromVector([bandwidth / 2])
        run = simulate(loop, 8.0, context)
        assert_finite_and_within_limits(run, DEFAULT)
        errors.append(run.position_error()[run.times("state") >= 4.0].max())
        slips.append(run.max_slip())
    assert errors[0] > errors[1] > errors[2]
    assert slips[0] > slips[1] > slips[2]


class SwingingTorque(LeafSystem):
    """tau(t) = amplitude sin(2 pi t / period), N m."""

    def __init__(self, amplitude, period):
        LeafSystem.__init__(self)
        self._amplitude, self._period = amplitude, period
        self.DeclareVectorOutputPort("tau", 1, self._calc,
                                     prerequisites_of_calc={self.time_ticket()})

    def _calc(self, context, output):
        output.SetFromVector(
            [self._amplitude * math.sin(2 * math.pi * context.get_time() / self._period)])


def test_upper_body_disturbance_is_rejected():
    # A 20 kg upper body swung about the vertical axis pushes the base around; the
    # stiff servo and the feedback keep the base on the circle.
    loop = build_base_only_loop(DEFAULT, Circle(), upper_body_torque=SwingingTorque(20.0, 1.0))
    assert loop.ports.plant_state.size() == 8
    run = simulate(loop, 8.0)
    assert_finite_and_within_limits(run, DEFAULT)
    converged = run.times("state") >= 4.0
    assert run.position_error()[converged].max() <= 5e-3
    assert np.abs(run.data("state")[3, converged]).max() > 0.1  # the torso did swing
