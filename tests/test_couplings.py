"""wbimp_drake.robot.couplings: coupled passive joints as a stiff spring-damper."""

import types

import numpy as np
import pytest
from numpy.testing import assert_allclose

from wbimp_drake.common.errors import ConfigError
from wbimp_drake.robot.couplings import (
    active_torque_map,
    coupling_error,
    coupling_force_matrix,
    coupling_gradients,
    coupling_matrix,
    joint_couplings,
)
from wbimp_drake.robot.config import JointCouplingConfig, RobotConfig


class _Joint:
    def __init__(self, start, nv=1):
        self._start, self._nv = start, nv

    def velocity_start(self):
        return self._start

    def num_velocities(self):
        return self._nv


# Coordinates: base r (0), a (1), b (2), passive p (3) = 0.5 a + 2 b; a ball joint w.
JOINTS = {"r": _Joint(0), "a": _Joint(1), "b": _Joint(2), "p": _Joint(3), "w": _Joint(4, nv=3)}
COUPLING = JointCouplingConfig(joint="p", leaders=["a", "b"], ratios=[0.5, 2.0], stiffness=100.0, damping=3.0)


def _config(*couplings):
    return RobotConfig(couplings=list(couplings))


def test_coupling_matrix_by_hand():
    independent, S, dependent = coupling_matrix(_config(COUPLING), JOINTS, 1, 4)
    assert independent.tolist() == [0, 1, 2] and dependent == [3]
    assert_allclose(S, [[1, 0, 0], [0, 1, 0], [0, 0, 1], [0, 0.5, 2.0]], rtol=0, atol=0)
    independent, S, dependent = coupling_matrix(_config(), JOINTS, 1, 4)
    assert dependent == [] and S.shape == (4, 4)


@pytest.mark.parametrize(
    "coupling, message",
    [
        (JointCouplingConfig(joint="r", leaders=["a"], ratios=[1.0]), r"robot.couplings\[0\].joint: 'r' is a base joint"),
        (JointCouplingConfig(joint="x", leaders=["a"], ratios=[1.0]), r"robot.couplings\[0\].joint: no joint 'x' in the model"),
        (JointCouplingConfig(joint="p", leaders=["a"], ratios=[1.0, 2.0]), r"needs one ratio per leader, got 1 leaders and 2 ratios"),
        (JointCouplingConfig(joint="p", leaders=["a"], ratios=[1.0], stiffness=0.0), r"stiffness and damping must be > 0, got 0.0 and 300.0"),
        (JointCouplingConfig(joint="p", leaders=["w"], ratios=[1.0]), r"robot.couplings\[0\].leaders: joint 'w' must have one coordinate"),
        (JointCouplingConfig(joint="p", leaders=["a"], ratios=[float("nan")]), r"robot.couplings\[0\].ratios\[0\] must be finite"),
    ],
)
def test_bad_couplings_name_the_field(coupling, message):
    with pytest.raises(ConfigError, match=message):
        coupling_matrix(_config(coupling), JOINTS, 1, 4)


def test_a_passive_joint_may_not_follow_another():
    second = JointCouplingConfig(joint="b", leaders=["p"], ratios=[1.0])
    with pytest.raises(ConfigError, match=r"^robot.couplings: a passive joint may only follow independent joints$"):
        coupling_matrix(_config(COUPLING, second), JOINTS, 1, 4)


def _robot():
    independent, S, dependent = coupling_matrix(_config(COUPLING), JOINTS, 1, 4)
    return types.SimpleNamespace(
        num_base=1, num_positions=4, num_velocities=4, num_upper=2, num_plant_upper=3,
        independent=independent, coupling_matrix=S, coupled=dependent, config=_config(COUPLING))


def test_gradient_error_and_force_by_hand():
    robot = _robot()
    assert_allclose(coupling_gradients(robot), [[0.0, -0.5, -2.0, 1.0]], rtol=0, atol=0)
    x = np.array([9.0, 1.0, 1.0, 3.0, 0.0, 0.0, 0.0, 0.0])
    assert_allclose(coupling_error(robot, x), [0.5], rtol=0, atol=0)  # 3 - (0.5 + 2)
    G = coupling_force_matrix(robot)
    assert G.shape == (3, 8)
    # Force -(k phi) dphi/dq on (a, b, p): phi = 0.5, k = 100.
    assert_allclose(G @ x, -100.0 * 0.5 * np.array([-0.5, -2.0, 1.0]), rtol=0, atol=1e-12)
    xd = np.zeros(8)
    xd[7] = 1.0  # phi' = 1, d = 3
    assert_allclose(G @ xd, -3.0 * np.array([-0.5, -2.0, 1.0]), rtol=0, atol=1e-12)
    system = joint_couplings(robot)
    assert system.get_input_port().size() == 8 and system.get_output_port().size() == 3


def test_active_torque_map_skips_the_passive_joint():
    assert_allclose(active_torque_map(_robot()), [[1, 0], [0, 1], [0, 0]], rtol=0, atol=0)
