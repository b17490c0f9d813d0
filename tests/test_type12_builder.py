"""wbimp_drake.platforms.type12.builder: the type (1,2) platform's systems in a builder."""

import numpy as np
import pytest
from numpy.testing import assert_allclose
from pydrake.multibody.plant import MultibodyPlant
from pydrake.systems.framework import DiagramBuilder

from wbimp_drake.common.errors import ConfigError
from wbimp_drake.platforms.type12.builder import (
    KIND,
    PLATFORM_MASS,
    TRAITS,
    add_type12_base_body,
    add_type12_for_loop,
    add_type12_platform,
)
from wbimp_drake.platforms.type12.config import Type12Config


def _base_plant(mass=PLATFORM_MASS):
    plant = MultibodyPlant(0.0)
    joint = add_type12_base_body(plant, mass=mass)
    plant.Finalize()
    return plant, joint


def test_base_body_inertia_by_hand():
    plant, joint = _base_plant()
    assert joint.name() == "platform_planar"
    assert (plant.num_positions(), plant.num_velocities()) == (3, 3)
    M = plant.CalcMassMatrix(plant.CreateDefaultContext())
    # A solid 0.79 x 0.45 box of 145 kg: I_zz = m (l^2 + w^2) / 12.
    assert_allclose(np.diag(M), [145.0, 145.0, 145.0 * (0.79**2 + 0.45**2) / 12], rtol=1e-14, atol=0)


def test_the_platform_and_its_ports():
    plant, _ = _base_plant(mass=100.0)
    builder = DiagramBuilder()
    config = Type12Config(servo_bandwidth=50.0)
    ports = add_type12_platform(builder, config=config, plant=plant, name="p")
    assert ports.kind == "type12" and ports.traits is TRAITS
    assert not TRAITS.linearizable and TRAITS.feeds_back_r_des
    assert set(ports.inputs) == {"r_des", "rd_des", "rdd_des"} and not ports.reads("tau_q")
    assert ports.plant_state.size() == 6 and ports.f_r.size() == 3
    assert ports.outputs["mobility"].size() == 4
    names = {system.get_name() for system in builder.GetSystems()}
    assert names == {"p_base_state", "p_velocity_controller", "p_wheel_loops",
                     "p_twist_estimator", "p_base_servo"}
    # The servo damps with servo_bandwidth times the base's inertia.
    servo = ports.subsystems["base_servo"]
    context = servo.CreateDefaultContext()
    servo.get_base_state_input_port().FixValue(context, [0.0, 0.0, 0.0, 0.2, -0.1, 0.05])
    servo.get_wheel_twist_input_port().FixValue(context, np.zeros(3))
    inertia = np.array([100.0, 100.0, 100.0 * (0.79**2 + 0.45**2) / 12])
    assert_allclose(servo.get_f_r_output_port().Eval(context),
                    -50.0 * inertia * np.array([0.2, -0.1, 0.05]), rtol=1e-12, atol=1e-12)
    assert KIND.name == "type12" and KIND.config_type is Type12Config


def test_refusals():
    unfinished = MultibodyPlant(0.0)
    with pytest.raises(ValueError, match=r"^add_type12_platform needs a finalized plant$"):
        add_type12_platform(DiagramBuilder(), config=Type12Config(), plant=unfinished)
    with pytest.raises(ConfigError, match=r"^platform.K_D must have 3 entries"):
        add_type12_platform(DiagramBuilder(), config=Type12Config(K_D=[1.0]), plant=_base_plant()[0])
    empty = MultibodyPlant(0.0)
    empty.Finalize()
    with pytest.raises(ValueError, match=r"needs a plant with a planar base joint first, got 0 positions"):
        add_type12_platform(DiagramBuilder(), config=Type12Config(), plant=empty)


def test_the_whole_body_loop_needs_a_planar_base(arm_robot):
    from wbimp_drake.robot.config import RobotConfig
    from wbimp_drake.robot.model import RobotPlants

    linear = RobotPlants(RobotConfig())
    with pytest.raises(ConfigError, match=r"^platform.kind 'type12' needs a planar base: robot.base_joints must be one PlanarJoint, got \['r'\]$"):
        add_type12_for_loop(DiagramBuilder(), config=Type12Config(), robot_plants=linear,
                            plant=linear.float_plant)
    ports = add_type12_for_loop(DiagramBuilder(), config=Type12Config(), robot_plants=arm_robot,
                                plant=arm_robot.float_plant)
    assert ports.plant_state.size() == arm_robot.float_plant.num_multibody_states()
