"""wbimp_drake.platforms.type12.fast_platform: the one-system type (1,2) platform."""

import numpy as np
import pytest
from numpy.testing import assert_allclose

from wbimp_drake.common.errors import ConfigError
from wbimp_drake.platforms.type12.config import Type12Config
from wbimp_drake.platforms.type12.fast_platform import FastType12Platform

DAMPING = np.array([400.0, 300.0, 20.0])
NPOS = 5  # a planar base and two more joints


def _context(platform, plant_state, admittance=np.zeros(9)):
    context = platform.CreateDefaultContext()
    platform.get_plant_state_input_port().FixValue(context, plant_state)
    platform.get_admittance_input_port().FixValue(context, admittance)
    return context


def test_ports_and_the_initial_state():
    config = Type12Config(initial_twist_direction=[0.0, 1.0, 0.0])
    platform = FastType12Platform(config, NPOS, DAMPING)
    n = config.geometry.num_wheels
    assert platform.get_plant_state_input_port().size() == 2 * NPOS
    assert platform.get_admittance_input_port().size() == 9
    assert platform.get_f_r_output_port().size() == 3
    x0 = platform.CreateDefaultContext().get_continuous_state_vector().CopyToVector()
    assert x0.size == 4 + 4 * n
    assert_allclose(x0[1:4], config.initial_direction(), rtol=0, atol=0)
    assert_allclose(x0[4:4 + n], config.initial_steering_angles(), rtol=0, atol=0)
    assert_allclose(x0[0], 0.0, rtol=0, atol=0)
    assert_allclose(x0[4 + n:], 0.0, rtol=0, atol=0)


def test_at_rest_on_target_nothing_moves():
    platform = FastType12Platform(Type12Config(), NPOS, DAMPING)
    context = _context(platform, np.zeros(2 * NPOS))
    assert_allclose(platform.get_f_r_output_port().Eval(context), 0.0, rtol=0, atol=0)
    assert_allclose(platform.EvalTimeDerivatives(context).CopyToVector(), 0.0, rtol=0, atol=1e-15)


def test_the_servo_force_opposes_a_base_moving_while_the_wheels_stand():
    platform = FastType12Platform(Type12Config(), NPOS, DAMPING)
    plant_state = np.zeros(2 * NPOS)
    plant_state[NPOS:NPOS + 3] = [0.2, -0.1, 0.05]  # base velocities, wheels at rest
    context = _context(platform, plant_state)
    assert_allclose(platform.get_f_r_output_port().Eval(context),
                    -DAMPING * np.array([0.2, -0.1, 0.05]), rtol=1e-14, atol=1e-14)


def test_a_target_ahead_accelerates_along_it():
    platform = FastType12Platform(Type12Config(), NPOS, DAMPING)
    admittance = np.zeros(9)
    admittance[0] = 0.1  # r_des ahead in x, the wheels already pointing along x
    context = _context(platform, np.zeros(2 * NPOS), admittance)
    eta_dot = platform.EvalTimeDerivatives(context).CopyToVector()[0]
    assert_allclose(eta_dot, Type12Config().K_P[0] * 0.1, rtol=1e-14, atol=0)


def test_the_config_is_validated():
    with pytest.raises(ConfigError, match=r"^platform.K_P must have 3 entries"):
        FastType12Platform(Type12Config(K_P=[1.0]), NPOS, DAMPING)
