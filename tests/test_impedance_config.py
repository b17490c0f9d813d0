"""wbimp_drake.control.impedance_config: impedance gains, null-space tasks, the law's setup."""

import subprocess
import sys

import numpy as np
import pytest
from numpy.testing import assert_allclose

import linear3dof_analytic as analytic

from wbimp_drake.common.errors import ConfigError
from wbimp_drake.common.jit import argument_layout
from wbimp_drake.control.impedance_config import (
    CompensationScalesConfig,
    ImpedanceConfig,
    ImpedanceLawSetup,
    NullspaceConfig,
)
from wbimp_drake.control.nullspace import SingularityAvoidance, TorsoTask
from wbimp_drake.robot.config import RobotConfig
from wbimp_drake.robot.model import RobotPlants
from wbimp_drake.scenario.loading import load_scenario, shipped_scenario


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


@pytest.mark.parametrize("field, value", [
    ("inertia", float("nan")), ("coriolis", float("inf")), ("gravity", "half"), ("inertia", True),
])
def test_bad_compensation_scales(field, value):
    with pytest.raises(ConfigError, match=rf"^impedance.compensation_scales.{field} must be a "
                                          rf"finite number, got {value!r}$"):
        ImpedanceConfig(compensation_scales=CompensationScalesConfig(**{field: value})).validate()


def test_compensation_scales_reach_the_setup():
    model = RobotPlants(RobotConfig()).model
    assert ImpedanceLawSetup.from_config(model, ImpedanceConfig()).compensation_scales == (1, 1, 1)
    config = ImpedanceConfig(compensation_scales=CompensationScalesConfig(0.5, 0, -1))
    config.validate()
    scales = ImpedanceLawSetup.from_config(model, config).compensation_scales
    assert (scales.inertia, scales.coriolis, scales.gravity) == (0.5, 0.0, -1.0)
    assert all(isinstance(scale, float) for scale in scales)


def test_a_compensation_scale_from_the_command_line(tmp_path):
    """--set impedance.compensation_scales.inertia=0.5: the 3-DOF robot's compensated
    map point is the hand-derived loop's with half of M_qr rdd compensated; the
    uncompensated one does not change. A bad value is one line naming the field."""
    def polemap(*overrides):
        return subprocess.run(
            [sys.executable, "-m", "wbimp_drake.cli", "polemap", *overrides, "--m-adm", "0.3:0.3:1",
             "--d-adm", "0.4:0.4:1", "--out", str(tmp_path / "map")],
            capture_output=True, text=True, timeout=600)

    result = polemap("--set", "impedance.compensation_scales.inertia=0.5")
    assert result.returncode == 0, result.stderr
    with np.load(tmp_path / "map" / "polemap.npz") as data:
        half, off = analytic.max_real(0.3, 0.4, 1.0, 0.5), analytic.max_real(0.3, 0.4, 1.0, False)
        assert abs(half - analytic.max_real(0.3, 0.4, 1.0, True)) > 1e-3
        assert_allclose(data["max_real_compensated"], [[half]], atol=1e-9)
        assert_allclose(data["max_real_uncompensated"], [[off]], atol=1e-9)
    result = polemap("--set", "impedance.compensation_scales.gravity=.nan")
    assert result.returncode == 2
    assert result.stderr.strip() == ("wbimp polemap: error: impedance.compensation_scales.gravity "
                                     "must be a finite number, got nan")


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


def test_the_law_setup_of_the_whole_stack_has_a_layout():
    # Without one, every compiled step goes through numba's typing in Python (3.5x slower).
    scenario = load_scenario(shipped_scenario("justin_stack.yaml"))
    model = RobotPlants(scenario.robot).model
    setup = ImpedanceLawSetup.from_config(model, scenario.impedance)
    assert setup.collision.is_active() and setup.collision.bodies.size >= 3
    assert argument_layout(setup) is not None


def test_law_setup_of_the_3dof_robot():
    model = RobotPlants(RobotConfig()).model
    setup = ImpedanceLawSetup.from_config(model, ImpedanceConfig())
    assert setup.nr == 1 and not setup.has_couplings and not setup.rotation
    assert setup.axes.tolist() == [0]
    assert not setup.uses_mbar and not setup.has_nullspace_tasks
    assert setup.limited  # the URDF's effort limits
    collision, torso, avoidance = setup.nullspace_tasks
    assert collision.bodies.size == setup.collision.bodies.size == 0 and not collision.is_active()
    assert isinstance(torso, TorsoTask) and avoidance is setup.avoidance
    assert isinstance(avoidance, SingularityAvoidance) and not avoidance.is_active()
    assert not torso.is_active()
    assert_allclose(torso.posture, [0.0, 0.5, 0.5], rtol=0, atol=0)
    config = ImpedanceConfig(
        damping="double_diagonalization",
        nullspace=NullspaceConfig(torso_joints=["q2"], torso_stiffness=[5.0], torso_damping=[1.0]))
    setup = ImpedanceLawSetup.from_config(model, config)
    torso = setup.nullspace_tasks[1]
    assert torso.joints.tolist() == [2] and setup.uses_mbar and setup.double_diagonalization
    assert setup.has_nullspace_tasks
    assert_allclose(torso.stiffness, [5.0], rtol=0, atol=0)
    config.nullspace.torso_joints = ["r"]
    with pytest.raises(ConfigError, match=r"^nullspace.torso_joints: 'r' is not a controlled upper-body joint$"):
        ImpedanceLawSetup.from_config(model, config)
    assert np.isfinite(setup.damping_ratio)
