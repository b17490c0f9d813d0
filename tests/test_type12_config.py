"""wbimp_drake.platforms.type12.config: the type (1,2) platform's settings."""

import numpy as np
import pytest
from numpy.testing import assert_allclose

from wbimp_drake.common.errors import ConfigError
from wbimp_drake.platforms.type12.config import Type12Config
from wbimp_drake.platforms.type12.kinematics import characteristic_length


def test_defaults_validate_and_describe_nothing():
    config = Type12Config()
    config.validate()
    assert config.describe() == ""


@pytest.mark.parametrize("change, message", [
    ({"K_P": [1.0, 1.0]}, r"^platform.K_P must have 3 entries, got 2"),
    ({"K_D": [1.0, 0.0, 1.0]}, r"^platform.K_D\[1\] must be > 0, got 0.0$"),
    ({"servo_bandwidth": -5.0}, r"^platform.servo_bandwidth must be a finite number > 0, got -5.0$"),
    ({"initial_twist_direction": [0.0, 0.0, 0.0]}, r"^platform.initial_twist_direction must not be all zero"),
])
def test_bad_settings_name_the_field(change, message):
    with pytest.raises(ConfigError, match=message):
        Type12Config(**change).validate()


def test_initial_direction_is_the_scaled_twist_normalized():
    config = Type12Config(initial_twist_direction=[3.0, 0.0, 0.0])
    assert_allclose(config.initial_direction(), [1.0, 0.0, 0.0], rtol=0, atol=0)
    length = characteristic_length(config.geometry.positions())
    config = Type12Config(initial_twist_direction=[1.0, 0.0, 1.0])
    expected = np.array([1.0, 0.0, length]) / np.hypot(1.0, length)
    assert_allclose(config.initial_direction(), expected, rtol=1e-15, atol=0)


def test_steering_angles_for_straight_ahead_and_sideways():
    assert_allclose(Type12Config().initial_steering_angles(), 0.0, rtol=0, atol=1e-15)
    sideways = Type12Config(initial_twist_direction=[0.0, 1.0, 0.0]).initial_steering_angles()
    assert_allclose(np.abs(sideways), np.pi / 2, rtol=0, atol=1e-12)
