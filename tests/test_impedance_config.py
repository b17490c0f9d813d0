"""wbimp_drake.control.impedance_config: impedance gains, null-space tasks, the law's setup."""

import numpy as np
import pytest
from numpy.testing import assert_allclose

from wbimp_drake.common.errors import ConfigError
from wbimp_drake.control.impedance_config import ImpedanceConfig, ImpedanceLawSetup, NullspaceConfig
from wbimp_drake.robot.model import RobotConfig, RobotPlants


def test_task_dimension():
    assert ImpedanceConfig().task_dimension() == 1
    assert ImpedanceConfig(translation_axes="xz", rotation=True).task_dimension() == 5


@pytest.mark.parametrize("change, message", [
    ({"translation_axes": "zx"}, r"^impedance.translation_axes must be distinct letters of 'xyz' in order, got 'zx'$"),
    ({"translation_axes": "xx"}, r"got 'xx'$"),
    ({"translation_axes": ""}, r"^impedance: the task is empty \(no translation axes, no rotation\)$"),
    ({"stiffness": [1.0, 2.0]}, r"^impedance.stiffness must have 1 entries, got 2"),
    ({"damping": "critical"}, r"^impedance.damping must be one of constant, double_diagonalization, got 'critical'$"),
    ({"damping_ratio": 0.0}, r"^impedance.damping_ratio must be a finite number > 0, got 0.0$"),
])
def test_bad_impedance_settings(change, message):
    with pytest.raises(ConfigError, match=message):
        ImpedanceConfig(**change).validate()


def test_joint_damping_size_is_checked_when_known():
    ImpedanceConfig().validate(num_upper=2)
    with pytest.raises(ConfigError, match=r"^impedance.joint_damping must have 3 entries, got 2"):
        ImpedanceConfig().validate(num_upper=3)


@pytest.mark.parametrize("change, message", [
    ({"torso_joints": ["q1"], "torso_stiffness": [0.0], "torso_damping": [1.0]}, r"^nullspace.torso_stiffness\[0\] must be > 0"),
    ({"torso_joints": ["q1"], "torso_stiffness": [1.0], "torso_damping": []}, r"^nullspace.torso_damping must have 1 entries, got 0"),
    ({"manipulability_gain": -1.0}, r"^nullspace.manipulability_gain must be >= 0, got -1.0$"),
    ({"manipulability_gain": 1.0}, r"^nullspace.manipulability_joints must name the arm joints$"),
    ({"manipulability_threshold": float("nan")}, r"^nullspace.manipulability_threshold must be >= 0, got nan$"),
])
def test_bad_nullspace_settings(change, message):
    with pytest.raises(ConfigError, match=message):
        NullspaceConfig(**change).validate()


def test_law_setup_of_the_3dof_robot():
    model = RobotPlants(RobotConfig()).model
    setup = ImpedanceLawSetup.from_config(model, ImpedanceConfig())
    assert setup.nr == 1 and not setup.has_couplings and not setup.rotation
    assert setup.axes.tolist() == [0]
    assert not setup.uses_mbar and not setup.has_nullspace_tasks
    assert setup.limited  # the URDF's effort limits
    assert_allclose(setup.posture, [0.0, 0.5, 0.5], rtol=0, atol=0)
    config = ImpedanceConfig(
        damping="double_diagonalization",
        nullspace=NullspaceConfig(torso_joints=["q2"], torso_stiffness=[5.0], torso_damping=[1.0]))
    setup = ImpedanceLawSetup.from_config(model, config)
    assert setup.torso.tolist() == [2] and setup.uses_mbar and setup.double_diagonalization
    assert_allclose(setup.torso_stiffness, [5.0], rtol=0, atol=0)
    config.nullspace.torso_joints = ["r"]
    with pytest.raises(ConfigError, match=r"^nullspace.torso_joints: 'r' is not a controlled upper-body joint$"):
        ImpedanceLawSetup.from_config(model, config)
    assert np.isfinite(setup.damping_ratio)
