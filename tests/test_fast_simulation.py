"""The fast path (the loop sections' float-only variants) against the scalar-convertible loop.

Whole runs (E1-E3, short) must agree to 1e-12 rad with identical summaries; the
compiled kernels must agree with the numpy functions they mirror on random states.
"""

import copy

import numpy as np
import pytest

from pydrake.systems.analysis import Simulator

from wbimp_drake.analysis.energy import analyze_run
from wbimp_drake.analysis.run_summary import summarize
from wbimp_drake.common import jit
from wbimp_drake.control import impedance_law as law
from wbimp_drake.control.admittance import AdmittanceSystem
from wbimp_drake.control.fast_controller import FastImpedanceController
from wbimp_drake.control.impedance import WholeBodyImpedanceController
from wbimp_drake.control.impedance_config import ImpedanceLawSetup
from wbimp_drake.control.impedance_law import RigidBodyTerms
from wbimp_drake.control.manipulability import manipulability
from wbimp_drake.control.loop_parts import admittance_system, nominal_tcp_pose
from wbimp_drake.control.tcp_commands import TcpMotionConfig, TcpTrajectory, tcp_trajectory_source
from wbimp_drake.loop.closed_loop import fast_unsupported
from wbimp_drake.loop.simulation import build_simulation, simulate
from wbimp_drake.platforms import ideal, lag
from wbimp_drake.platforms.prescribed_base import PrescribedBase, cholesky_solve
from wbimp_drake.platforms.type12 import velocity_law as numpy_law
from wbimp_drake.platforms.type12 import velocity_law_kernels as kernels
from wbimp_drake.platforms.type12.config import Type12Config
from wbimp_drake.robot.model import RobotPlants
from wbimp_drake.scenario.loading import load_scenario, shipped_scenario

# Short runs that reach each experiment's disturbance (E1's trajectory starts at
# 0.5 s, E2's pull at 0.5 s, E3's touch at 0.3 s).
EXPERIMENTS = {"e1": ("justin_e1.yaml", 0.8), "e2": ("justin_e2.yaml", 0.8), "e3": ("justin_e3.yaml", 0.6)}


def experiment(name, platform, duration=None):
    file_name, short = EXPERIMENTS[name]
    scenario = load_scenario(shipped_scenario(file_name))
    scenario.platform.kind = platform
    scenario.simulation.duration = duration or short
    return scenario


def assert_same_summary(a, b):
    assert a.keys() == b.keys()
    for key in a:
        if "wall" in key or "real_time" in key:  # how long the run took
            continue
        if isinstance(a[key], dict):
            assert_same_summary(a[key], b[key])
        elif isinstance(a[key], float) or (isinstance(a[key], list) and a[key]
                                            and isinstance(a[key][0], float)):
            np.testing.assert_allclose(a[key], b[key], rtol=1e-9, atol=1e-12, err_msg=key)
        else:
            assert a[key] == b[key], key


@pytest.mark.parametrize("platform", ["ideal", "type12"])
@pytest.mark.parametrize("name", sorted(EXPERIMENTS))
def test_fast_path_runs_as_drake_loop(name, platform):
    scenario = experiment(name, platform)
    drake = simulate(scenario, fast=False)
    fast = simulate(scenario)
    np.testing.assert_array_equal(fast.time, drake.time)
    assert np.abs(drake.q - drake.q[0]).max() > 1e-4  # the run does move
    np.testing.assert_allclose(fast.q, drake.q, rtol=0, atol=1e-12)
    for field in ("v", "r_des", "rd_des", "tcp_des", "push_force"):
        np.testing.assert_allclose(getattr(fast, field), getattr(drake, field), rtol=0, atol=1e-9)
    np.testing.assert_allclose(fast.tau_q, drake.tau_q, rtol=0, atol=1e-9)
    np.testing.assert_allclose(fast.tau_comp, drake.tau_comp, rtol=0, atol=1e-9)
    assert (fast.diverged, fast.diverged_because) == (drake.diverged, drake.diverged_because)
    robot_plants = RobotPlants(scenario.robot)
    # Without the linearized prediction: it is the loop's, not either path's.
    assert_same_summary(
        summarize(scenario, fast, analyze_run(scenario, fast, robot_plants), predict=False),
        summarize(scenario, drake, analyze_run(scenario, drake, robot_plants), predict=False),
    )


def test_lag_platform_with_delay_runs_as_drake_loop():
    scenario = experiment("e2", "lag", duration=0.7)
    scenario.platform.lag.delay = 0.1
    drake, fast = simulate(scenario, fast=False), simulate(scenario)
    assert np.abs(drake.q[:, :3] - drake.q[0, :3]).max() > 1e-5
    np.testing.assert_allclose(fast.q, drake.q, rtol=0, atol=1e-12)


def test_a_run_stops_where_drake_loop_stops():
    scenario = experiment("e3", "ideal")
    torques = np.abs(simulate(scenario, fast=False).tau_q).max(axis=1)
    assert torques.max() > 1.01 * torques[0]  # the touch raises the torques
    scenario.simulation.max_torque = 0.5 * (torques[0] + torques.max())
    drake, fast = simulate(scenario, fast=False), simulate(scenario)
    assert drake.diverged and "max_torque" in drake.diverged_because
    assert (fast.diverged_because, fast.diverged_at) == (drake.diverged_because, drake.diverged_at)


def test_a_run_stops_at_the_kinetic_energy_limit_where_drake_loop_stops():
    """The energy check reads the prescribed base's M (RigidBodyTerms), the Drake loop the plant's."""
    scenario = experiment("e1", "ideal")
    scenario.simulation.max_kinetic_energy = 1e-3  # E1's motion, from 0.5 s, exceeds it
    drake, fast = simulate(scenario, fast=False), simulate(scenario)
    assert drake.diverged and "kinetic energy" in drake.diverged_because and drake.diverged_at > 0.5
    assert (fast.diverged_because, fast.diverged_at) == (drake.diverged_because, drake.diverged_at)


@pytest.mark.parametrize("platform", ["ideal", "type12"])
def test_a_saturated_admittance_runs_as_drake_loop(platform):
    """E2's velocity-limited run: the limit acts (the run differs from the unlimited one)."""
    scenario = experiment("e2", platform, duration=0.9)
    unlimited = simulate(scenario)
    scenario.admittance.max_force = [2.0, 2.0, 1.0]
    assert fast_unsupported(scenario, RobotPlants(scenario.robot)) is None
    drake, fast = simulate(scenario, fast=False), simulate(scenario)
    assert np.abs(fast.rd_des - unlimited.rd_des).max() > 1e-4
    np.testing.assert_allclose(fast.q, drake.q, rtol=0, atol=1e-12)
    np.testing.assert_allclose(fast.rd_des, drake.rd_des, rtol=0, atol=1e-12)


def test_what_the_fast_path_does_not_cover_falls_back():
    scenario = experiment("e1", "ideal")
    scenario.simulation.control_period = 0.0
    assert "control_period" in fast_unsupported(scenario, RobotPlants(scenario.robot))
    assert not build_simulation(scenario)[1].fast
    assert fast_unsupported(experiment("e1", "type12"), RobotPlants(experiment("e1", "type12").robot)) is None
    scenario = load_scenario(shipped_scenario("linear3dof_push.yaml"))
    scenario.platform.kind = "type12"
    assert "planar base" in fast_unsupported(scenario, RobotPlants(scenario.robot))


# --- the systems against the Drake loop's ------------------------------------------------------


@pytest.fixture(scope="module")
def justin():
    scenario = load_scenario(shipped_scenario("justin_e1.yaml"))
    return scenario, RobotPlants(scenario.robot)


def prescribed_law(platform):
    """The PrescribedLaw of the scenario's ideal or lag platform."""
    return {"ideal": ideal, "lag": lag}[platform.kind].prescribed_law(platform.settings())


def random_states(robot, count, seed):
    rng = np.random.default_rng(seed)
    for _ in range(count):
        q = robot.posture + rng.uniform(-0.3, 0.3, robot.num_positions)
        yield np.concatenate([q, rng.uniform(-1.0, 1.0, robot.num_velocities)]), rng


def test_admittance_system_is_the_drake_loops_admittance():
    mass, damping, start = [7.5, 7.5, 2.5], [24.0, 24.0, 8.0], [0.1, -0.2, 0.3]
    linear = admittance_system(mass, damping, start)
    drake = AdmittanceSystem(mass=mass, damping=damping, initial_position=start)
    rng = np.random.default_rng(1)
    for _ in range(10):
        x, tau = rng.normal(size=6), rng.normal(size=3) * 10
        contexts = []
        for system in (linear, drake):
            context = system.CreateDefaultContext()
            context.SetContinuousState(x)
            system.get_input_port(0).FixValue(context, tau)
            contexts.append(context)
        expected = np.concatenate([drake.GetOutputPort(name).Eval(contexts[1]) for name in ("r_des", "rd_des", "rdd_des")])
        np.testing.assert_allclose(linear.get_output_port().Eval(contexts[0]), expected, rtol=1e-14, atol=1e-14)
    np.testing.assert_array_equal(
        linear.CreateDefaultContext().get_continuous_state_vector().CopyToVector(),
        drake.CreateDefaultContext().get_continuous_state_vector().CopyToVector(),
    )


def singularity_avoidance(config, acting):
    """The impedance config, with the manipulability task acting at the nominal
    posture (m = 0.11 there) or, as in E1, not."""
    config = copy.deepcopy(config)
    config.nullspace.manipulability_threshold = 0.2 if acting else 0.05
    return config


def plant_contexts(fast, x, with_velocities=True):
    contexts = fast.create_plant_contexts()
    fast.load_state(contexts, x, with_velocities=with_velocities)
    return contexts


@pytest.mark.parametrize("merged", [False, True])
@pytest.mark.parametrize("acting", [False, True])
def test_fused_controller_equals_the_impedance_controller(justin, acting, merged):
    """Also on the plant with Justin's welded groups merged (robot/merged_welds.py)."""
    scenario, robot_plants = justin
    robot, config = robot_plants.model, singularity_avoidance(scenario.impedance, acting)
    fast = FastImpedanceController(robot_plants, config, scenario.admittance.mass, merged=merged)
    drake = WholeBodyImpedanceController(robot_plants, config)
    context = drake.CreateDefaultContext()
    drake.GetInputPort("m_adm").FixValue(context, scenario.admittance.mass)
    for x, rng in random_states(robot, 8, seed=2):
        rdd, pose = rng.normal(size=3), drake.default_tcp_des() + np.r_[rng.normal(size=3) * 0.05, np.zeros(4)]
        for port, value in (("state", x), ("rdd_des", rdd), ("tcp_des", pose)):
            drake.GetInputPort(port).FixValue(context, value)
        expected = np.concatenate([drake.GetOutputPort(name).Eval(context) for name in ("tau_virt", "tau_q", "tau_comp")])
        commands = fast.commands(plant_contexts(fast, x), x, rdd, pose)
        np.testing.assert_allclose(commands, expected, rtol=1e-13, atol=1e-11)


def test_shared_rigid_body_terms_give_the_controllers_own_commands(justin):
    """With M, C v and tau_g given, the controller loads no plant context at x (the
    one without base velocities has the TCP), and commands exactly what it computes
    from its own plant."""
    scenario, robot_plants = justin
    robot, plant = robot_plants.model, robot_plants.float_plant
    fast = FastImpedanceController(robot_plants, scenario.impedance, scenario.admittance.mass)
    context = plant.CreateDefaultContext()
    for x, rng in random_states(robot, 5, seed=3):
        rdd, pose = rng.normal(size=3), nominal_tcp_pose(robot_plants) + np.r_[rng.normal(size=3) * 0.05, np.zeros(4)]
        plant.SetPositionsAndVelocities(context, x)
        terms = RigidBodyTerms(plant.CalcMassMatrix(context), plant.CalcBiasTerm(context),
                               plant.CalcGravityGeneralizedForces(context))
        shared = plant_contexts(fast, x, with_velocities=False)
        np.testing.assert_array_equal(plant.GetPositionsAndVelocities(shared[0]),  # not loaded
                                      plant.GetPositionsAndVelocities(plant.CreateDefaultContext()))
        np.testing.assert_array_equal(fast.commands(shared, x, rdd, pose, terms),
                                      fast.commands(plant_contexts(fast, x), x, rdd, pose))


@pytest.mark.parametrize("acting", [False, True])
def test_compiled_commands_equal_the_numpy_path(justin, monkeypatch, acting):
    """commands_kernel compiled and as Python, with the singularity avoidance acting
    (a second call, with the gradient) or not, to 1e-14 of the largest torque. Both
    take the same manipulability gradient: its central differences magnify the
    determinants' rounding a millionfold (the next test compares the gradients)."""
    scenario, robot_plants = justin
    fast = FastImpedanceController(robot_plants, singularity_avoidance(scenario.impedance, acting),
                                   scenario.admittance.mass)
    gradient_of = law.manipulability_gradient
    for x, rng in random_states(robot_plants.model, 5, seed=9):
        rdd, pose = rng.normal(size=3), nominal_tcp_pose(robot_plants) + np.r_[rng.normal(size=3) * 0.05, np.zeros(4)]
        contexts = plant_contexts(fast, x)
        gradients = []
        monkeypatch.setattr(law, "manipulability_gradient",
                            lambda *a: gradients.append(gradient_of(*a)) or gradients[0])
        compiled = fast.commands(contexts, x, rdd, pose)
        with monkeypatch.context() as patch:
            patch.setattr(jit, "COMPILED", False)
            python = fast.commands(contexts, x, rdd, pose)
        assert len(gradients) == (2 if acting else 0)
        np.testing.assert_allclose(compiled, python, rtol=1e-14, atol=1e-14 * np.abs(python).max())


def test_the_compiled_manipulability_gradient_equals_the_numpy_one(justin, monkeypatch):
    """To the determinants' rounding over the central differences' 2 h: 1e-8 of m."""
    scenario, robot_plants = justin
    model, plant = robot_plants.model, robot_plants.float_plant
    setup = ImpedanceLawSetup.from_config(model, singularity_avoidance(scenario.impedance, True))
    scratch, tcp = plant.CreateDefaultContext(), plant.GetFrameByName(model.tcp_frame)
    for x, _ in random_states(model, 5, seed=11):
        q = x[: model.num_positions]
        compiled = law.manipulability_gradient(plant, scratch, q, tcp, setup)
        with monkeypatch.context() as patch:
            patch.setattr(jit, "COMPILED", False)
            python = law.manipulability_gradient(plant, scratch, q, tcp, setup)
        plant.SetPositions(scratch, q)
        J = law.plant_tcp_jacobian(plant, scratch, tcp) @ setup.S
        m = manipulability(J, setup.avoidance.arm)
        assert np.abs(python).max() > 1e-3 * m
        np.testing.assert_allclose(compiled, python, rtol=0, atol=1e-8 * m)


def test_prescribed_base_kinetic_energy_is_the_plants(justin):
    scenario, robot_plants = justin
    plant = robot_plants.float_plant
    base = PrescribedBase(robot_plants, prescribed_law(scenario.platform))
    context, plant_context = base.CreateDefaultContext(), plant.CreateDefaultContext()
    for x, _ in random_states(robot_plants.model, 3, seed=10):
        context.SetContinuousState(x)
        plant.SetPositionsAndVelocities(plant_context, x)
        assert base.kinetic_energy(context) == pytest.approx(plant.EvalKineticEnergy(plant_context), rel=1e-14)


@pytest.mark.parametrize("kind", ["ideal", "lag"])
def test_prescribed_base_accelerates_as_the_plant_with_the_platform_force(justin, kind):
    """xdot of PrescribedBase equals the plant's forward dynamics under the
    platform's force f_r (base_force_for_acceleration), with a push at the TCP."""
    from wbimp_drake.platforms.base_force import base_force_for_acceleration
    from wbimp_drake.platforms.ideal import ideal_acceleration
    from wbimp_drake.platforms.lag import lag_acceleration
    from wbimp_drake.robot.couplings import active_torque_map, coupling_force_matrix
    from pydrake.multibody.math import SpatialForce
    from pydrake.multibody.plant import ExternallyAppliedSpatialForce

    scenario, robot_plants = justin
    scenario.platform.kind = kind
    robot, plant = robot_plants.model, robot_plants.float_plant
    base = PrescribedBase(robot_plants, prescribed_law(scenario.platform), pushed=True)
    context = base.CreateDefaultContext()
    tcp = plant.GetFrameByName(robot.tcp_frame)
    plant_context = plant.CreateDefaultContext()
    nr, npos = robot.num_base, robot.num_positions
    for x, rng in random_states(robot, 5, seed=4):
        tau_q, adm, push = rng.normal(size=robot.num_upper) * 5, rng.normal(size=3 * nr), rng.normal(size=3) * 20
        context.SetContinuousState(x)
        for port, value in (("tau_q", tau_q), ("admittance", adm), ("push_force", push)):
            base.GetInputPort(port).FixValue(context, value)
        xdot = base.EvalTimeDerivatives(context).CopyToVector()
        if kind == "ideal":
            a = ideal_acceleration(x[:nr], x[npos : npos + nr], adm[:nr], adm[nr : 2 * nr], adm[2 * nr :],
                                   scenario.platform.ideal.kp, scenario.platform.ideal.kd)
        else:
            a = lag_acceleration(x[npos : npos + nr], adm[nr : 2 * nr], scenario.platform.lag.bandwidth)
        force = ExternallyAppliedSpatialForce()
        force.body_index = tcp.body().index()
        force.p_BoBq_B = tcp.GetFixedPoseInBodyFrame().translation()
        force.F_Bq_W = SpatialForce(np.zeros(3), push)
        upper = active_torque_map(robot) @ tau_q + coupling_force_matrix(robot) @ x
        plant.SetPositionsAndVelocities(plant_context, x)
        f_r = base_force_for_acceleration(plant, plant_context, nr, a, upper, [force])
        plant.get_applied_generalized_force_input_port().FixValue(plant_context, np.concatenate([f_r, upper]))
        plant.get_applied_spatial_force_input_port().FixValue(plant_context, [force])
        expected = plant.EvalTimeDerivatives(plant_context).CopyToVector()
        np.testing.assert_allclose(xdot, expected, rtol=1e-9, atol=1e-9)
        np.testing.assert_array_equal(xdot[npos : npos + nr], a)


def test_cholesky_solve():
    rng = np.random.default_rng(5)
    for n in (1, 3, 11):
        A = rng.normal(size=(n, n))
        A = A @ A.T + n * np.eye(n)
        b = rng.normal(size=n)
        np.testing.assert_allclose(cholesky_solve(A, b), np.linalg.solve(A, b), rtol=1e-12, atol=1e-14)


# --- the type (1,2) kernels against the type (1,2) systems ----------------------------


@pytest.fixture(scope="module")
def type12_law():
    config = Type12Config()
    settings = numpy_law.VelocityLawSettings.from_config(config)
    return config, settings


def random_law_inputs(seed, count=40):
    """Random law inputs, a quarter of them with eta below eta_epsilon (standstill)."""
    rng = np.random.default_rng(seed)
    for k in range(count):
        mobility = np.r_[rng.normal() * (0.01 if k % 4 == 0 else 1.0), rng.normal(size=3)]
        yield dict(
            K_P=rng.uniform(1, 50, 3), K_D=rng.uniform(1, 20, 3), gain=rng.uniform(1, 60),
            r_des=rng.normal(size=3), rd_des=rng.normal(size=3), rdd_des=rng.normal(size=3) * 3,
            base_state=rng.normal(size=6), steering_angles=rng.uniform(-2, 2, 4),
            mobility_state=mobility,
        )


def test_platform_kernels_equal_the_type12_systems(type12_law):
    """The wheel loops' derivatives and the servo force of FastType12Platform's
    kernels against WheelVelocityLoops, WheelTwistEstimator and BaseVelocityServo."""
    from wbimp_drake.platforms.type12.kinematics import WheelTwistEstimator, rolling_matrix
    from wbimp_drake.platforms.type12.systems import BaseVelocityServo, WheelVelocityLoops

    config, settings = type12_law
    loops, estimator = WheelVelocityLoops(config), WheelTwistEstimator(config.geometry)
    damping = np.array([40000.0, 40000.0, 3000.0])
    servo = BaseVelocityServo(damping)
    pinv = np.linalg.pinv(rolling_matrix(config.geometry.positions()))
    bandwidths = np.array([config.steering_bandwidth, config.drive_bandwidth])
    for k, inputs in enumerate(random_law_inputs(seed=8, count=10)):
        wheels = np.random.default_rng(k).normal(size=16)
        state = np.r_[inputs["mobility_state"], wheels]
        adm = np.r_[inputs["r_des"], inputs["rd_des"], inputs["rdd_des"]]
        xdot = kernels.platform_derivatives(settings, inputs["K_P"], inputs["K_D"], inputs["gain"],
                                            bandwidths, adm, inputs["base_state"], state)
        result = numpy_law.velocity_law(settings, inputs["K_P"], inputs["K_D"], inputs["gain"], inputs["r_des"],
                                        inputs["rd_des"], inputs["rdd_des"], inputs["base_state"], wheels[:4],
                                        inputs["mobility_state"])
        loop_context = loops.CreateDefaultContext()
        loop_context.SetContinuousState(wheels)
        for port, value in (("steering_rate_cmd", result.steering_rate_cmd),
                            ("drive_speed_cmd", result.drive_speed_cmd), ("drive_accel_ff", result.drive_accel_ff)):
            loops.GetInputPort(port).FixValue(loop_context, value)
        expected = np.r_[result.eta_dot, result.direction_dot, loops.EvalTimeDerivatives(loop_context).CopyToVector()]
        np.testing.assert_allclose(xdot, expected, rtol=1e-13, atol=1e-12)
        estimator_context = estimator.CreateDefaultContext()
        estimator.GetInputPort("steering_angles").FixValue(estimator_context, wheels[:4])
        estimator.GetInputPort("drive_speeds").FixValue(estimator_context, wheels[12:])
        servo_context = servo.CreateDefaultContext()
        servo.GetInputPort("base_state").FixValue(servo_context, inputs["base_state"])
        servo.GetInputPort("wheel_twist").FixValue(
            servo_context, estimator.GetOutputPort("wheel_twist").Eval(estimator_context))
        np.testing.assert_allclose(
            kernels.servo_force(pinv, settings.wheel_radius, wheels[:4], wheels[12:], inputs["base_state"], damping),
            servo.GetOutputPort("f_r").Eval(servo_context), rtol=1e-12, atol=1e-9)


def test_fast_diagram_starts_as_the_drake_loop(justin):
    """The simulation's initial state: the plant at the posture, the admittance at
    its r, the platform's own states as the Drake loop's systems start them."""
    scenario, _ = justin
    for kind in ("ideal", "type12"):
        scenario.platform.kind = kind
        diagram, systems, _, _ = build_simulation(scenario)
        assert systems.fast
        context = Simulator(diagram).get_context()
        body = systems.body
        if kind == "ideal":  # simulate() sets the plant's positions
            state = body.positions_and_velocities(body.system.GetMyContextFromRoot(context))
            np.testing.assert_array_equal(state, np.r_[systems.robot.posture, np.zeros(systems.robot.num_velocities)])
        r_des = systems.admittance_ports.outputs["r_des"]
        np.testing.assert_array_equal(
            r_des.Eval(r_des.get_system().GetMyContextFromRoot(context)), systems.robot.posture[:3])


# --- a new scenario field needs a decision on the fast path --------------------------

# The fields the fast path simulates as the Drake loop does, or refuses in
# fast_unsupported (falling back to the Drake loop).
FAST_PATH_DECIDED = {
    "Scenario": {"description", "extends", "study", "robot", "admittance", "impedance",
                 "platform", "polemap", "simulation", "tcp_motion", "push", "operator_hand",
                 "base_push", "momentum_observer", "environment"},
    "ImpedanceConfig": {"translation_axes", "rotation", "stiffness", "damping", "damping_ratio",
                        "damping_design",
                        "joint_damping", "compensation", "compensation_scales", "nullspace",
                        "model_error"},
    "PlatformConfig": {"kind", "ideal", "lag", "type12", "observer"},
    "AdmittanceConfig": {"mass", "damping", "max_force"},
}


def test_every_scenario_field_is_decided_on_the_fast_path():
    """A field added to the scenario changes the Drake loop; the fast path must then
    simulate it too or fall back (fast_unsupported), and this list says which."""
    import dataclasses

    from wbimp_drake.control.admittance import AdmittanceConfig
    from wbimp_drake.control.impedance_config import ImpedanceConfig
    from wbimp_drake.platforms.registry import PlatformConfig
    from wbimp_drake.scenario.schema import Scenario

    for schema in (Scenario, ImpedanceConfig, PlatformConfig, AdmittanceConfig):
        fields = {field.name for field in dataclasses.fields(schema)}
        assert fields == FAST_PATH_DECIDED[schema.__name__], (
            f"{schema.__name__}: new or removed fields {fields ^ FAST_PATH_DECIDED[schema.__name__]}; "
            "decide in the section's fast variant or in loop/closed_loop.py's fast_unsupported, "
            "then list them here")


@pytest.mark.parametrize("start, duration", [(0.5, 2.0), (0.0, 1.5), (0.3, 0.0)])
def test_tcp_trajectory_source_is_tcp_trajectory(start, duration):
    """The fast path's C++ source of the desired TCP pose equals TcpTrajectory: exactly
    before and after the motion and where it starts, to 2e-15 m along it (the
    minimum-jerk polynomial in t - start), the orientation exactly."""
    pose = np.r_[0.5, -0.3, 1.1, 0.8, 0.2, 0.4, np.sqrt(1 - 0.84)]
    motion = TcpMotionConfig(displacement=[0.3, -0.1, 0.05], start=start, duration=duration)
    systems = [TcpTrajectory(pose, motion), tcp_trajectory_source(pose, motion)]
    contexts = [system.CreateDefaultContext() for system in systems]
    rng = np.random.default_rng(11)
    for t in np.r_[np.arange(0.0, 3.0, 1e-3), rng.uniform(0.0, 5.0, 200)]:
        expected, actual = [], []
        for system, context, values in zip(systems, contexts, (expected, actual)):
            context.SetTime(t)
            values.extend(system.get_output_port().Eval(context))
        moving = motion.is_active() and start < t < start + duration
        np.testing.assert_allclose(actual[:3], expected[:3], rtol=0, atol=2e-15 if moving else 0.0)
        np.testing.assert_array_equal(actual[3:], expected[3:])
