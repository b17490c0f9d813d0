import numpy as np
import pytest

from pydrake.autodiffutils import AutoDiffXd

import planar_arm
from wbimp_drake.common.errors import ConfigError
from wbimp_drake.platforms.ideal import IdealPlatform, IdealPlatform_, IdealPlatformConfig
from wbimp_drake.robot.config import RobotConfig
from wbimp_drake.robot.model import RobotPlants


def test_ports_and_sizes(arm_robot):
    platform = IdealPlatform(arm_robot, IdealPlatformConfig())
    sizes = {platform.get_input_port(i).get_name(): platform.get_input_port(i).size()
             for i in range(platform.num_input_ports())}
    assert sizes == {"state": 10, "tau_q": 2, "r_des": 3, "rd_des": 3, "rdd_des": 3,
                     "external_forces": 0}  # an abstract port
    assert platform.get_f_r_output_port().size() == 3
    assert isinstance(platform.ToAutoDiffXd(), IdealPlatform_[AutoDiffXd])


@pytest.mark.parametrize("push", [np.zeros(3), np.array([20.0, -10.0, 5.0])])
def test_base_force_makes_the_plant_follow_the_admittance(arm_robot, push):
    """With f_r applied, Lagrange's equations of the symbolic model give rdd = a,
    also when a force pushes at the TCP."""
    config = IdealPlatformConfig(kp=25.0, kd=7.0)
    platform = IdealPlatform(arm_robot, config)
    context = platform.CreateDefaultContext()
    q = np.array([0.3, -0.2, 0.7, 0.4, -0.5])
    v = np.array([0.5, 1.0, -1.5, 1.0, 1.4])
    tau_q = np.array([2.0, -3.0])
    r_des, rd_des, rdd_des = np.array([0.2, 0.1, 0.5]), np.array([0.4, 0.8, -1.0]), np.array([1.0, 2.0, -0.5])
    platform.get_state_input_port().FixValue(context, np.concatenate([q, v]))
    platform.get_tau_q_input_port().FixValue(context, tau_q)
    platform.get_r_des_input_port().FixValue(context, r_des)
    platform.get_rd_des_input_port().FixValue(context, rd_des)
    platform.get_rdd_des_input_port().FixValue(context, rdd_des)
    platform.get_external_forces_input_port().FixValue(context, planar_arm.tcp_push(arm_robot, push))
    f_r = platform.get_f_r_output_port().Eval(context)

    vdot = planar_arm.accelerations(q, v, np.concatenate([f_r, tau_q]), push)
    a = rdd_des + config.kd * (rd_des - v[:3]) + config.kp * (r_des - q[:3])
    np.testing.assert_allclose(vdot[:3], a, rtol=1e-7, atol=1e-7)


def test_tracking_poles_are_the_roots_of_the_error_dynamics():
    poles = np.sort(IdealPlatformConfig(kp=400.0, kd=50.0).tracking_poles())
    np.testing.assert_allclose(poles, [-40.0, -10.0])


@pytest.mark.parametrize("kp, kd, match", [(0.0, 1.0, r"platform\.ideal\.kp"), (1.0, -2.0, r"platform\.ideal\.kd")])
def test_bad_gains_are_named(kp, kd, match):
    with pytest.raises(ConfigError, match=match):
        IdealPlatformConfig(kp=kp, kd=kd).validate()


def test_linearize_matches_the_analytic_jacobian():
    """3-DOF robot: f_r = S a + M_rq M_qq^-1 tau_q, with S = M_rr - M_rq M_qq^-1 M_qr = m1."""
    from pydrake.systems.primitives import Linearize

    from linear3dof_analytic import M_QQ, M_QR

    robot = RobotPlants(RobotConfig())
    kp, kd = 9.0, 4.0
    platform = IdealPlatform(robot, IdealPlatformConfig(kp=kp, kd=kd))
    context = platform.CreateDefaultContext()
    for name in ("state", "tau_q", "r_des", "rd_des", "rdd_des"):
        port = platform.GetInputPort(name)
        port.FixValue(context, np.zeros(port.size()))
    schur = 3.0 - M_QR @ np.linalg.solve(M_QQ, M_QR)
    assert schur == pytest.approx(1.0)  # the platform's own mass m1
    expected = {
        "state": schur * np.array([[-kp, 0, 0, -kd, 0, 0]]),
        "tau_q": np.linalg.solve(M_QQ, M_QR)[None, :],
        "r_des": [[schur * kp]],
        "rd_des": [[schur * kd]],
        "rdd_des": [[schur]],
    }
    for name, jacobian in expected.items():
        port = platform.GetInputPort(name)
        linear = Linearize(platform, context, input_port_index=port.get_index(),
                           output_port_index=platform.get_f_r_output_port().get_index())
        np.testing.assert_allclose(linear.D(), jacobian, atol=1e-12, err_msg=name)
