"""Adds the type (1,2) platform to a Diagram: :func:`add_type12_platform` (one PlatformPorts).

Also :func:`add_type12_base_body`, the 145 kg base body for a plant of one's own,
and the platform kind ``type12`` of the registry (simulated only: the feedback
linearization is singular at rest, so the loop is not linearized).
"""

import functools

import numpy as np

from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import PlanarJoint, SpatialInertia
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import MatrixGain

from wbimp_drake.common.errors import ConfigError
from wbimp_drake.robot.model import RobotPlants, add_robot
from wbimp_drake.platforms.body import add_plant_body
from wbimp_drake.platforms.ports import BodyPorts, FastVariant, PlatformKind, PlatformPorts, PlatformTraits
from wbimp_drake.platforms.type12.config import Type12Config
from wbimp_drake.platforms.type12.fast_platform import FastType12Platform
from wbimp_drake.platforms.type12.kinematics import WheelTwistEstimator
from wbimp_drake.platforms.type12.systems import (
    BaseVelocityServo,
    Type12VelocityController,
    WheelVelocityLoops,
)

# The body of Rollin' Justin's platform, modelled as a uniform box: 145 kg on a
# 0.79 m x 0.45 m footprint. The height only sets I_xx and I_yy, which a planar joint
# never feels; 0.4 m is our assumption.
PLATFORM_MASS = 145.0
PLATFORM_LENGTH = 0.79
PLATFORM_WIDTH = 0.45
PLATFORM_HEIGHT = 0.4

TRAITS = PlatformTraits(linearizable=False, feeds_back_r_des=True, observable=True)


def add_type12_platform(builder: DiagramBuilder, *, config: Type12Config,
                        plant: MultibodyPlant,
                        name: str = "type12_platform") -> PlatformPorts:
    """Adds the type (1,2) platform's controller, wheel loops and base servo.

    Nothing is connected to the plant: the caller connects ``plant_state`` (the
    plant's full state, base planar joint first) and the inputs ``r_des``,
    ``rd_des``, ``rdd_des`` (3 each, world frame), and adds ``f_r`` (3) to the
    plant's applied generalized force. ``outputs``, for logging: per wheel
    ``steering_angles``, ``steering_rates``, ``wheel_angles`` (rad, rad/s, rad),
    ``drive_speeds``, ``steering_rate_cmd``, ``drive_speed_cmd`` (rad/s);
    ``slip_speed`` (1, m/s, the largest sliding speed over the wheels);
    ``wheel_twist`` (3, the body twist the wheels produce, platform frame);
    ``mobility`` (4, the controller's (eta, s)). ``subsystems``: ``controller``,
    ``wheel_loops``, ``twist_estimator``, ``base_servo``, ``base_state_selector``.

    Args:
        builder: where the systems go (names start with ``name``).
        config: the platform settings; validated here (ConfigError on bad input).
        plant: the finalized plant whose first joint is the base's PlanarJoint, so
            that q[0:3] = (x, y, theta) and v[0:3] = (v_x, v_y, omega) in the world
            frame. Read only: its size, and the base's mass and yaw inertia in its
            default context, which scale the servo damping.
        name: prefix of the added systems' names.
    """
    config.validate()
    if not plant.is_finalized():
        raise ValueError("add_type12_platform needs a finalized plant")
    num_positions, num_velocities = plant.num_positions(), plant.num_velocities()
    if num_positions < 3 or num_velocities < 3:
        raise ValueError(
            f"add_type12_platform needs a plant with a planar base joint first, got "
            f"{num_positions} positions and {num_velocities} velocities")

    servo_damping = _servo_damping(config, plant)
    selection = np.zeros((6, num_positions + num_velocities))
    selection[0:3, 0:3] = np.eye(3)
    selection[3:6, num_positions:num_positions + 3] = np.eye(3)
    systems = {
        "base_state_selector": MatrixGain(selection),
        "controller": Type12VelocityController(config),
        "wheel_loops": WheelVelocityLoops(config),
        "twist_estimator": WheelTwistEstimator(config.geometry),
        "base_servo": BaseVelocityServo(servo_damping),
    }
    names = {"base_state_selector": "base_state", "controller": "velocity_controller"}
    for key, system in systems.items():
        builder.AddNamedSystem(f"{name}_{names.get(key, key)}", system)
    _connect(builder, **systems)
    return _ports(**systems)


def _servo_damping(config, plant):
    # M_rr's diagonal (total mass twice, yaw inertia) does not depend on theta.
    return config.servo_bandwidth * np.diag(plant.CalcMassMatrix(plant.CreateDefaultContext()))[0:3]


def _connect(builder, *, base_state_selector, controller, wheel_loops, twist_estimator,
             base_servo):
    builder.Connect(base_state_selector.get_output_port(),
                    controller.get_base_state_input_port())
    builder.Connect(base_state_selector.get_output_port(),
                    base_servo.get_base_state_input_port())
    for output, target in (
            (wheel_loops.get_steering_angles_output_port(),
             controller.get_steering_angles_input_port()),
            (controller.get_steering_rate_cmd_output_port(),
             wheel_loops.get_steering_rate_cmd_input_port()),
            (controller.get_drive_speed_cmd_output_port(),
             wheel_loops.get_drive_speed_cmd_input_port()),
            (controller.get_drive_accel_ff_output_port(),
             wheel_loops.get_drive_accel_ff_input_port()),
            (wheel_loops.get_steering_angles_output_port(),
             twist_estimator.get_steering_angles_input_port()),
            (wheel_loops.get_drive_speeds_output_port(),
             twist_estimator.get_drive_speeds_input_port()),
            (twist_estimator.get_wheel_twist_output_port(),
             base_servo.get_wheel_twist_input_port())):
        builder.Connect(output, target)


def _ports(*, base_state_selector, controller, wheel_loops, twist_estimator, base_servo):
    return PlatformPorts(
        kind="type12",
        traits=TRAITS,
        system=base_servo,
        plant_state=base_state_selector.get_input_port(),
        f_r=base_servo.get_f_r_output_port(),
        inputs={
            "r_des": controller.get_r_des_input_port(),
            "rd_des": controller.get_rd_des_input_port(),
            "rdd_des": controller.get_rdd_des_input_port(),
        },
        outputs={
            "steering_angles": wheel_loops.get_steering_angles_output_port(),
            "steering_rates": wheel_loops.get_steering_rates_output_port(),
            "wheel_angles": wheel_loops.get_wheel_angles_output_port(),
            "drive_speeds": wheel_loops.get_drive_speeds_output_port(),
            "steering_rate_cmd": controller.get_steering_rate_cmd_output_port(),
            "drive_speed_cmd": controller.get_drive_speed_cmd_output_port(),
            "slip_speed": twist_estimator.get_slip_speed_output_port(),
            "wheel_twist": twist_estimator.get_wheel_twist_output_port(),
            "mobility": controller.get_mobility_output_port(),
        },
        subsystems={
            "controller": controller,
            "wheel_loops": wheel_loops,
            "twist_estimator": twist_estimator,
            "base_servo": base_servo,
            "base_state_selector": base_state_selector,
        },
    )


def add_type12_base_body(plant: MultibodyPlant, *, name: str = "platform",
                         mass: float = PLATFORM_MASS) -> PlanarJoint:
    """Adds the platform body on a PlanarJoint to the world, for a plant of one's own.

    The body is a uniform solid box of ``PLATFORM_LENGTH x PLATFORM_WIDTH x
    PLATFORM_HEIGHT`` (0.79 x 0.45 x 0.4 m, the height assumed), centre of mass at the
    joint frame: for 145 kg, I_xx = 4.38, I_yy = 9.47, I_zz = m (l^2 + w^2) / 12 =
    9.99 kg m^2. Add it before any other joint so that q[0:3], v[0:3] are the base's.

    Args:
        plant: a plant not yet finalized.
        name: the body's name; the joint is ``f"{name}_planar"``.
        mass: body mass (kg).

    Returns:
        the PlanarJoint (q = (x, y, theta), v in the world frame).
    """
    body = plant.AddRigidBody(name, SpatialInertia.SolidBoxWithMass(
        mass, PLATFORM_LENGTH, PLATFORM_WIDTH, PLATFORM_HEIGHT))
    return plant.AddJoint(PlanarJoint(f"{name}_planar", plant.world_frame(),
                                      body.body_frame()))


def _planar_base_problem(robot_plants):
    """None if the whole-body loop's robot stands on a PlanarJoint, else why not."""
    base = robot_plants.config.base_joints
    if len(base) != 1 or not isinstance(robot_plants.float_plant.GetJointByName(base[0]), PlanarJoint):
        return (f"platform.kind 'type12' needs a planar base: robot.base_joints must be one "
                f"PlanarJoint, got {base!r}")
    return None


def add_type12_for_loop(builder: DiagramBuilder, *, config: Type12Config, robot_plants: RobotPlants,
                        plant: MultibodyPlant) -> PlatformPorts:
    """The registry's ``add``: the whole-body loop's robot must stand on a PlanarJoint."""
    problem = _planar_base_problem(robot_plants)
    if problem:
        raise ConfigError(problem)
    return add_type12_platform(builder, config=config, plant=plant)


def _fast_platform(plant, *, builder, config):
    system = builder.AddNamedSystem("type12_platform", FastType12Platform(
        config, plant.num_positions(), _servo_damping(config, plant)))
    return PlatformPorts(
        kind="type12", traits=TRAITS, system=system,
        plant_state=system.get_plant_state_input_port(), f_r=system.get_f_r_output_port(),
        inputs={"references": system.get_admittance_input_port()})


def _fast_unsupported(config, robot_plants):
    return _planar_base_problem(robot_plants)


def add_fast_type12_body(builder: DiagramBuilder, *, config: Type12Config, robot_plants: RobotPlants,
                         pushed: bool, visualized: bool) -> BodyPorts:
    """The fast variant: the plant, its platform's velocity law, wheel loops and base
    servo in one FastType12Platform."""
    config.validate()
    return add_plant_body(
        builder, populate=functools.partial(add_robot, config=robot_plants.config),
        platform=functools.partial(_fast_platform, builder=builder, config=config),
        robot=robot_plants.model)


KIND = PlatformKind(
    name="type12",
    config_type=Type12Config,
    add=add_type12_for_loop,
    traits=TRAITS,
    summary="wheels, feedback linearization and wheel loops; simulated only",
    fast=FastVariant(add=add_fast_type12_body, unsupported=_fast_unsupported),
)
