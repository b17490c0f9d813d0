import numpy as np
import pytest

from pydrake.autodiffutils import AutoDiffXd, ExtractValue, InitializeAutoDiff
from pydrake.systems.primitives import Linearize

import planar_arm
from impedance_at_state import LawAtState
from linear3dof_analytic import D_QQ, M_QR
from wbimp_drake.common import jit, jit_cache
from wbimp_drake.common.errors import ConfigError
from wbimp_drake.common.jit import FloatKernel
from wbimp_drake.control import impedance_numerics as numerics
from wbimp_drake.control.fast_controller import FastImpedanceController
from wbimp_drake.control.impedance import (
    WholeBodyImpedanceController,
    WholeBodyImpedanceController_,
    pose_vector,
)
from wbimp_drake.control.impedance_config import CompensationScalesConfig, ImpedanceConfig
from wbimp_drake.robot.config import RobotConfig
from wbimp_drake.robot.model import RobotPlants


@pytest.fixture(scope="module")
def linear_robot():
    return RobotPlants(RobotConfig())


def make_linear_controller(robot, stiffness=2.0, compensation=True, x_des=1.2):
    config = ImpedanceConfig(stiffness=[stiffness], compensation=compensation)
    controller = WholeBodyImpedanceController(
        robot, config, tcp_target=[x_des, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0]
    )
    return controller, controller.CreateDefaultContext()


def test_ports_and_sizes(linear_robot):
    controller, _ = make_linear_controller(linear_robot)
    assert controller.get_state_input_port().size() == 6
    assert controller.get_rdd_des_input_port().size() == 1
    assert controller.get_tcp_des_input_port().size() == 7
    assert controller.get_tau_virt_output_port().size() == 1
    assert controller.get_tau_q_output_port().size() == 2
    assert controller.get_tau_virt_output_port().get_name() == "tau_virt"
    assert controller.get_tau_q_output_port().get_name() == "tau_q"


@pytest.mark.parametrize("compensation", [True, False])
def test_linear_robot_torques_by_hand(linear_robot, compensation):
    K, x_des = 2.0, 1.2
    controller, context = make_linear_controller(linear_robot, K, compensation, x_des)
    q, qd = np.array([0.1, 0.5, 0.9]), np.array([0.3, -0.2, 0.4])
    rdd = 0.7
    controller.get_state_input_port().FixValue(context, np.concatenate([q, qd]))
    controller.get_rdd_des_input_port().FixValue(context, [rdd])
    error = q.sum() - x_des  # x = r + q1 + q2
    np.testing.assert_allclose(
        controller.get_tau_virt_output_port().Eval(context), [-K * error], rtol=1e-14
    )
    expected_q = -K * error * np.ones(2) - D_QQ @ qd[1:]
    if compensation:
        expected_q += M_QR * rdd  # C_qr = 0 and no gravity along the axis
    np.testing.assert_allclose(
        controller.get_tau_q_output_port().Eval(context), expected_q, rtol=1e-14
    )
    at_state = LawAtState(linear_robot, ImpedanceConfig(stiffness=[K]), np.concatenate([q, qd]),
                          pose_des=[x_des, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0])
    np.testing.assert_allclose(at_state.task_error(), [error], rtol=1e-14)
    assert at_state.potential_energy() == pytest.approx(0.5 * K * error**2)


def test_tcp_des_input_overrides_the_parameter(linear_robot):
    controller, context = make_linear_controller(linear_robot, 1.0, True, 1.2)
    controller.get_state_input_port().FixValue(context, [0.0, 0.5, 0.5, 0, 0, 0])
    controller.get_tcp_des_input_port().FixValue(context, [2.0, 0, 0, 1, 0, 0, 0])
    np.testing.assert_allclose(controller.get_tau_virt_output_port().Eval(context), [1.0])


def test_linearize_matches_the_analytic_jacobian(linear_robot):
    K = 3.0
    controller, context = make_linear_controller(linear_robot, K, True, 1.0)
    controller.get_state_input_port().FixValue(context, [0.0, 0.5, 0.5, 0, 0, 0])
    controller.get_rdd_des_input_port().FixValue(context, [0.0])
    by_state = Linearize(
        controller,
        context,
        input_port_index=controller.get_state_input_port().get_index(),
        output_port_index=controller.get_tau_q_output_port().get_index(),
    )
    expected = np.zeros((2, 6))
    expected[:, 0:3] = -K
    expected[:, 4:6] = -D_QQ
    np.testing.assert_allclose(by_state.D(), expected, atol=1e-14)
    by_rdd = Linearize(
        controller,
        context,
        input_port_index=controller.get_rdd_des_input_port().get_index(),
        output_port_index=controller.get_tau_q_output_port().get_index(),
    )
    np.testing.assert_allclose(by_rdd.D(), M_QR[:, None], atol=1e-14)


def test_scalar_conversion(arm_robot):
    config = ImpedanceConfig(translation_axes="xyz", rotation=True, stiffness=[1.0] * 6,
                             joint_damping=[1.0, 1.0])
    controller = WholeBodyImpedanceController(arm_robot, config)
    converted = controller.ToAutoDiffXd()
    assert isinstance(converted, WholeBodyImpedanceController_[AutoDiffXd])


@pytest.mark.parametrize("ready", [True, False])
def test_the_float_path_is_compiled_where_it_needs_no_compiling(arm_robot, monkeypatch, ready):
    """Where numba's cache is not ready (common/jit_cache.py) the controller runs the law
    in numpy and compiles nothing, also after a conversion to AutoDiffXd and back; where
    it is, the law's kernels run compiled. The torques are the same either way."""
    monkeypatch.setattr(jit_cache, "compiled_path_ready", lambda: ready)
    kernels = {name: FloatKernel(getattr(numerics, name).python)
               for name in ("STEP_TERMS", "UPPER_BODY_TORQUE")}
    for name, kernel in kernels.items():
        monkeypatch.setattr(numerics, name, kernel)
    q, v, rdd = _arm_state()
    controller = WholeBodyImpedanceController(arm_robot, _arm_config())
    tau_q = []
    for system in (controller, controller.ToAutoDiffXd().ToScalarType[float]()):
        context = system.CreateDefaultContext()
        system.get_state_input_port().FixValue(context, np.concatenate([q, v]))
        system.get_rdd_des_input_port().FixValue(context, rdd)
        tau_q.append(system.get_tau_q_output_port().Eval(context))
    for kernel in kernels.values():
        assert bool(kernel.compiled().signatures) == (ready and jit.COMPILED)
    reference = WholeBodyImpedanceController(arm_robot, _arm_config(), compiled=not ready)
    context = reference.CreateDefaultContext()
    reference.get_state_input_port().FixValue(context, np.concatenate([q, v]))
    reference.get_rdd_des_input_port().FixValue(context, rdd)
    for values in tau_q:
        np.testing.assert_allclose(values, reference.get_tau_q_output_port().Eval(context),
                                   rtol=1e-12, atol=1e-12)


def _arm_config(compensation=True, stiffness=None):
    return ImpedanceConfig(
        translation_axes="xyz",
        rotation=True,
        stiffness=stiffness or [300.0, 200.0, 100.0, 30.0, 20.0, 10.0],
        joint_damping=[2.0, 3.0],
        compensation=compensation,
    )


def _arm_controller(arm_robot, q, v, rdd, compensation, stiffness=None, target=None):
    config = _arm_config(compensation, stiffness)
    controller = WholeBodyImpedanceController(arm_robot, config, tcp_target=target)
    context = controller.CreateDefaultContext()
    controller.get_state_input_port().FixValue(context, np.concatenate([q, v]))
    controller.get_rdd_des_input_port().FixValue(context, rdd)
    return controller, context


def _arm_state():
    q = np.array([0.3, -0.2, 0.7, 0.4, -0.5])
    v = np.array([0.5, 1.0, -1.5, 1.0, 1.4])
    rdd = np.array([0.4, -0.6, 0.9])
    return q, v, rdd


def _tcp_pose(arm_robot, q):
    plant = arm_robot.float_plant
    context = plant.CreateDefaultContext()
    plant.SetPositions(context, q)
    return pose_vector(plant.GetFrameByName("tcp").CalcPoseInWorld(context))


def test_compensation_matches_lagrange(arm_robot):
    """tau_comp = M_qr rdd + C_qr rd, eq. (17), against the symbolic model."""
    q, v, rdd = _arm_state()
    on, on_context = _arm_controller(arm_robot, q, v, rdd, True)
    off, off_context = _arm_controller(arm_robot, q, v, rdd, False)
    difference = (
        on.get_tau_q_output_port().Eval(on_context) - off.get_tau_q_output_port().Eval(off_context)
    )
    M = planar_arm.mass_matrix(q, v)
    v_arm_only = np.concatenate([np.zeros(3), v[3:]])
    # C_qr rd: the part of the arm's Coriolis force that vanishes when the base is still.
    coriolis_coupling = planar_arm.coriolis(q, v)[3:] - planar_arm.coriolis(q, v_arm_only)[3:]
    assert np.abs(coriolis_coupling).max() > 0.05  # the check is not vacuous
    np.testing.assert_allclose(difference, M[3:, :3] @ rdd + coriolis_coupling, atol=1e-12)


def test_gravity_is_compensated_either_way(arm_robot):
    q, _, rdd = _arm_state()
    target = _tcp_pose(arm_robot, q)  # no spring force
    for compensation in (True, False):
        controller, context = _arm_controller(
            arm_robot, q, np.zeros(5), np.zeros(3), compensation, target=target
        )
        np.testing.assert_allclose(
            controller.get_tau_q_output_port().Eval(context), planar_arm.gravity(q)[3:], atol=1e-12
        )
        np.testing.assert_allclose(controller.get_tau_virt_output_port().Eval(context), 0, atol=1e-12)
    assert abs(planar_arm.gravity(q)[4]) > 1.0


def _scaled_torques(arm_robot, scales, path):
    """(tau_q, tau_comp) at _arm_state with the compensation's scales, on one path:
    "numpy", "compiled", "autodiff" (WholeBodyImpedanceController) or "fast"."""
    q, v, rdd = _arm_state()
    config = _arm_config()
    config.compensation_scales = CompensationScalesConfig(*scales)
    x = np.concatenate([q, v])
    if path == "fast":
        controller = FastImpedanceController(arm_robot, config, [1.0, 1.0, 1.0])
        context = controller.CreateDefaultContext()
        controller.get_state_input_port().FixValue(context, x)
        controller.get_admittance_input_port().FixValue(context, np.concatenate([np.zeros(6), rdd]))
        controller.get_tcp_des_input_port().FixValue(context, _tcp_pose(arm_robot, np.zeros(5)))
        commands = controller.get_commands_output_port().Eval(context)
        return commands[3:5], commands[5:]
    controller = WholeBodyImpedanceController(arm_robot, config, compiled=path == "compiled",
                                              tcp_target=_tcp_pose(arm_robot, np.zeros(5)))
    if path == "autodiff":
        controller = controller.ToAutoDiffXd()
        x = InitializeAutoDiff(x).ravel()
    context = controller.CreateDefaultContext()
    controller.get_state_input_port().FixValue(context, x)
    controller.get_rdd_des_input_port().FixValue(context, rdd)
    return tuple(ExtractValue(port.Eval(context)).ravel() for port in (
        controller.get_tau_q_output_port(), controller.get_tau_comp_output_port()))


@pytest.mark.parametrize("path", ["numpy", "compiled", "autodiff", "fast"])
def test_each_compensation_scale_changes_exactly_its_term(arm_robot, path):
    """impedance.compensation_scales (inertia, coriolis, gravity) = 0.5 one at a time:
    tau_q changes by -0.5 times M_qr rdd, C_qr rd or g_q of the symbolic model of
    tests/planar_arm.py, and nothing else; tau_comp by the first two only."""
    q, v, rdd = _arm_state()
    v_arm_only = np.concatenate([np.zeros(3), v[3:]])
    terms = {
        "inertia": planar_arm.mass_matrix(q, v)[3:, :3] @ rdd,
        "coriolis": planar_arm.coriolis(q, v)[3:] - planar_arm.coriolis(q, v_arm_only)[3:],
        "gravity": planar_arm.gravity(q)[3:],
    }
    assert all(np.abs(term).max() > 0.03 for term in terms.values())  # none is vacuous
    tau_q, tau_comp = _scaled_torques(arm_robot, (1.0, 1.0, 1.0), path)
    for k, (name, term) in enumerate(terms.items()):
        scales = [1.0, 1.0, 1.0]
        scales[k] = 0.5
        scaled_q, scaled_comp = _scaled_torques(arm_robot, scales, path)
        np.testing.assert_allclose(scaled_q - tau_q, -0.5 * term, rtol=0, atol=1e-12)
        expected_comp = 0.0 * term if name == "gravity" else -0.5 * term
        np.testing.assert_allclose(scaled_comp - tau_comp, expected_comp, rtol=0, atol=1e-12)


def test_impedance_torque_is_minus_the_potential_gradient(arm_robot):
    """tau_imp = -(dV_imp/dy)^T, eq. (13), by central differences of V_imp (6-D task)."""
    q, _, _ = _arm_state()
    target = _tcp_pose(arm_robot, q + np.array([0.05, -0.04, 0.3, -0.2, 0.25]))
    config = _arm_config()

    def law_at(q):
        return LawAtState(arm_robot, config, np.concatenate([q, np.zeros(5)]), pose_des=target)

    tau = law_at(q).impedance_torque()
    step = 1e-6
    gradient = np.zeros(5)
    for i in range(5):
        for sign in (1.0, -1.0):
            shifted = q.copy()
            shifted[i] += sign * step
            gradient[i] += sign * law_at(shifted).potential_energy() / (2 * step)
    assert np.abs(tau).max() > 1.0
    np.testing.assert_allclose(tau, -gradient, rtol=1e-6, atol=1e-6)
    # The controller outputs the same spring (no velocity: no damping).
    controller, context = _arm_controller(arm_robot, q, np.zeros(5), np.zeros(3), True, target=target)
    np.testing.assert_allclose(controller.get_tau_virt_output_port().Eval(context), tau[:3], rtol=1e-14)


def test_rotation_potential_has_the_configured_small_angle_stiffness(arm_robot):
    q, _, _ = _arm_state()
    stiffness = [1, 1, 1, 40.0, 40.0, 40.0]
    controller, context = _arm_controller(
        arm_robot, q, np.zeros(5), np.zeros(3), True, stiffness=stiffness,
        target=_tcp_pose(arm_robot, q),
    )
    # Turn the target by a small angle about the TCP's own z axis.
    from pydrake.math import RigidTransform, RollPitchYaw, RotationMatrix
    from pydrake.common.eigen_geometry import Quaternion

    pose = _tcp_pose(arm_robot, q)
    R_WT = RotationMatrix(Quaternion(pose[3:]))
    angle = 1e-3
    R_WD = R_WT.multiply(RotationMatrix(RollPitchYaw(0, 0, angle)))
    target = pose_vector(RigidTransform(R_WD, pose[:3]))
    at_state = LawAtState(arm_robot, _arm_config(stiffness=stiffness),
                          np.concatenate([q, np.zeros(5)]), pose_des=target)
    assert at_state.potential_energy() == pytest.approx(0.5 * 40.0 * angle**2, rel=1e-5)
    # set_tcp_des moves the controller's target to the same pose.
    controller.set_tcp_des(context, target)
    np.testing.assert_allclose(controller.get_tau_virt_output_port().Eval(context),
                               at_state.impedance_torque()[:3], rtol=1e-12, atol=1e-15)
    assert np.abs(at_state.impedance_torque()[3:]).max() > 1e-3


@pytest.mark.parametrize(
    "config, match",
    [
        (ImpedanceConfig(stiffness=[-1.0]), r"impedance.stiffness\[0\] must be > 0, got -1.0"),
        (ImpedanceConfig(stiffness=[0.0]), r"impedance.stiffness\[0\] must be > 0, got 0.0"),
        (ImpedanceConfig(stiffness=[1.0, 2.0]), r"impedance.stiffness must have 1 entries"),
        (ImpedanceConfig(joint_damping=[1.0]), r"impedance.joint_damping must have 2 entries"),
        (ImpedanceConfig(translation_axes="xw"), r"impedance.translation_axes must be"),
        (ImpedanceConfig(stiffness=[float("nan")]), r"impedance.stiffness\[0\] must be finite"),
    ],
)
def test_bad_gains_are_named(linear_robot, config, match):
    with pytest.raises(ConfigError, match=match):
        WholeBodyImpedanceController(linear_robot, config)
