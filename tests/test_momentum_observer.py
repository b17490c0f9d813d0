"""The momentum observer (docs/observers.md) and the push on the base."""

import numpy as np
import pytest

from pydrake.common.value import AbstractValue
from pydrake.autodiffutils import AutoDiffXd
from pydrake.multibody.math import SpatialForce
from pydrake.multibody.plant import AddMultibodyPlantSceneGraph, ExternallyAppliedSpatialForce
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantValueSource, ConstantVectorSource

from wbimp_drake.common.errors import ConfigError
from wbimp_drake.control.momentum_observer import (
    BasePushConfig,
    MomentumObserver,
    MomentumObserver_,
    base_body,
)
from wbimp_drake.robot.config import RobotConfig
from wbimp_drake.robot.model import RobotPlants, add_robot


def _pushed_robot(robot_plants, force, tau, gain):
    """The robot, free (no controller), a constant force on its base body and a
    constant applied tau, observed."""
    config = robot_plants.config
    builder = DiagramBuilder()
    plant, _ = AddMultibodyPlantSceneGraph(builder, time_step=0.0)
    add_robot(plant, config)
    plant.Finalize()
    push = ExternallyAppliedSpatialForce()
    push.body_index = base_body(plant, config).index()
    push.p_BoBq_B = np.zeros(3)
    push.F_Bq_W = SpatialForce(np.zeros(3), np.asarray(force, dtype=float))
    forces = builder.AddSystem(ConstantValueSource(AbstractValue.Make([push])))
    applied = builder.AddSystem(ConstantVectorSource(np.asarray(tau, dtype=float)))
    observer = builder.AddSystem(MomentumObserver(robot_plants, gain))
    builder.Connect(forces.get_output_port(), plant.get_applied_spatial_force_input_port())
    builder.Connect(applied.get_output_port(), plant.get_applied_generalized_force_input_port())
    builder.Connect(applied.get_output_port(), observer.get_tau_input_port())
    builder.Connect(plant.get_state_output_port(), observer.get_state_input_port())
    diagram = builder.Build()
    simulator = Simulator(diagram)
    context = simulator.get_mutable_context()
    plant_context = plant.GetMyMutableContextFromRoot(context)
    plant.SetPositions(plant_context, robot_plants.model.posture)
    return simulator, plant, observer, robot_plants


def test_ports_sizes_and_autodiff():
    observer = MomentumObserver(RobotPlants(RobotConfig()), 10.0)
    assert observer.get_state_input_port().size() == 6
    assert observer.get_tau_input_port().size() == 3
    assert observer.get_tau_ext_output_port().size() == 3
    assert observer.get_tau_ext_r_output_port().size() == 1
    assert isinstance(observer.ToAutoDiffXd(), MomentumObserver_[AutoDiffXd])


@pytest.mark.parametrize("gain", [5.0, 20.0])
def test_constant_force_on_the_base_is_estimated_with_first_order_convergence(arm_robot, gain):
    """r' = K_o (tau_ext - r) exactly, so from rest r(t) = J^T F (1 - e^(-K_o t)): on the
    planar base (force at its origin) J^T F = (F_x, F_y, 0), the arm's joints get
    nothing, while the arm swings under gravity and a constant joint torque (M(q)
    varies: the test sees C^T v)."""
    force, tau = [3.0, -2.0, 0.0], [0.0, 0.0, 0.0, 0.4, -0.3]
    simulator, plant, observer, _ = _pushed_robot(arm_robot, force, tau, gain)
    simulator.get_mutable_integrator().set_target_accuracy(1e-9)
    context = simulator.get_mutable_context()
    observer_context = observer.GetMyContextFromRoot(context)
    for t in (0.02, 0.1, 0.3):
        simulator.AdvanceTo(t)
        r = observer.get_tau_ext_output_port().Eval(observer_context)
        expected = np.array([3.0, -2.0, 0.0, 0.0, 0.0]) * (1.0 - np.exp(-gain * t))
        np.testing.assert_allclose(r, expected, rtol=0, atol=1e-5)
    v = plant.GetVelocities(plant.GetMyContextFromRoot(context))
    assert np.abs(v[3:]).max() > 0.1  # the robot did move: the test sees C^T v


def test_without_a_force_the_residual_stays_zero_while_the_robot_moves(arm_robot):
    simulator, plant, observer, _ = _pushed_robot(
        arm_robot, [0.0, 0.0, 0.0], [0.5, 1.0, -0.8, 2.0, 0.3], 10.0)
    simulator.get_mutable_integrator().set_target_accuracy(1e-9)
    simulator.AdvanceTo(0.5)
    context = observer.GetMyContextFromRoot(simulator.get_context())
    np.testing.assert_allclose(observer.get_tau_ext_output_port().Eval(context), np.zeros(5),
                               rtol=0, atol=1e-5)


def test_bad_base_push_names_the_field():
    with pytest.raises(ConfigError, match=r"base_push.ramp must be at most half"):
        BasePushConfig(force=[1.0, 0.0, 0.0], duration=0.1, ramp=0.1).validate()
    with pytest.raises(ConfigError, match=r"momentum_observer.gain must be > 0, got 0"):
        MomentumObserver(RobotPlants(RobotConfig()), 0.0)


def _justin_base_push(gain, duration):
    from wbimp_drake.scenario.loading import load_scenario, shipped_scenario

    scenario = load_scenario(shipped_scenario("justin_base_push.yaml"))
    scenario.momentum_observer.gain = gain
    scenario.simulation.duration = duration
    return scenario


def test_the_base_resists_without_the_observer_and_yields_with_it():
    """The 30 N push of justin_base_push.yaml, from 0.1 s (0.6 s): the platform's
    velocity loop rejects it; with the observer the admittance receives the estimate,
    the first-order filter of the push with time constant 1/K_o, and the base moves
    along the push."""
    from scipy.signal import lsim

    from wbimp_drake.studies.reproduce.observers import base_push_run

    runs = {}
    for gain in (0.0, 20.0):
        scenario = _justin_base_push(gain, 0.6)
        scenario.base_push.start, scenario.base_push.ramp = 0.1, 0.1
        runs[gain] = base_push_run(scenario)
    without, with_observer = runs[0.0], runs[20.0]
    assert without.base_travel() < 1e-6
    np.testing.assert_allclose(without.tau_ext_r, 0.0, atol=0)
    assert with_observer.base_travel() > 0.05
    assert with_observer.log.q[-1, 0] - with_observer.log.q[0, 0] > 0.05  # forward, along F
    time, force = with_observer.log.time, with_observer.force[:, 0]
    assert force.max() == pytest.approx(30.0)
    _, filtered, _ = lsim(([20.0], [1.0, 20.0]), force, time)
    np.testing.assert_allclose(with_observer.tau_ext_r[:, 0], filtered, rtol=0, atol=0.3)
    np.testing.assert_allclose(with_observer.tau_ext_r[:, 1:], 0.0, rtol=0, atol=0.3)


def test_the_storage_balance_holds_with_the_estimate():
    """Eq. (25) with tau_r^ext's estimate in the admittance: V(t) - V(0) = int
    (rd_des^T tau_ext_r - yd^T Dbar yd) dt, on the continuous loop of the proof (null
    space case (ii)); leaving the estimate's power out breaks it."""
    from scipy.integrate import cumulative_trapezoid

    from wbimp_drake.control.impedance_config import NullspaceConfig
    from wbimp_drake.studies.reproduce.observers import base_push_run, storage_balance

    scenario = _justin_base_push(20.0, 0.45)
    scenario.impedance.nullspace = NullspaceConfig()
    scenario.simulation.control_period = 0.0
    scenario.simulation.simulator.integration_scheme = "runge_kutta3"
    scenario.simulation.simulator.accuracy = 1e-7
    push = scenario.base_push
    push.force, push.start, push.duration, push.ramp = [15.0, 0.0, 0.0], 0.05, 0.25, 0.1
    scenario.validate()
    run = base_push_run(scenario)
    residual, V_max = storage_balance(scenario, run)
    assert V_max > 0.05
    np.testing.assert_allclose(residual, 0.0, rtol=0, atol=5e-3 * V_max)
    estimate_work = cumulative_trapezoid(
        np.sum(run.log.rd_des * run.tau_ext_r, axis=1), run.log.time, initial=0.0)
    assert np.abs(estimate_work).max() > 0.5 * V_max


def test_base_push_beside_a_tcp_push_is_refused():
    scenario = _justin_base_push(0.0, 1.0)
    scenario.push.force, scenario.push.duration = [5.0, 0.0, 0.0], 0.5
    with pytest.raises(ConfigError, match=r"base_push.force is \[30.0, 0.0, 0.0\] while the TCP"):
        scenario.validate()


def test_the_fast_builder_falls_back():
    from wbimp_drake.loop.closed_loop import fast_unsupported
    from wbimp_drake.loop.simulation import build_simulation

    for gain in (0.0, 20.0):
        scenario = _justin_base_push(gain, 1.0)
        assert "base_push or momentum_observer" in fast_unsupported(scenario, RobotPlants(scenario.robot))
        assert not build_simulation(scenario)[1].fast
