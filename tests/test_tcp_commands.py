"""The commanded TCP motion and the push: their shapes, and what they refuse."""

import numpy as np
import pytest

from wbimp_drake.common.errors import ConfigError
from wbimp_drake.control.tcp_commands import PushConfig, TcpMotionConfig, minimum_jerk


def test_minimum_jerk_ends_at_rest():
    np.testing.assert_allclose([minimum_jerk(-1.0), minimum_jerk(0.5), minimum_jerk(2.0)],
                               [0.0, 0.5, 1.0], atol=1e-15)
    h = 1e-6
    assert abs(minimum_jerk(h) - minimum_jerk(0.0)) / h < 1e-9  # zero velocity at the start


def test_the_push_reaches_its_force_between_the_ramps():
    push = PushConfig(force=[80.0, 0.0, 0.0], start=0.5, duration=0.8, ramp=0.2)
    push.validate()
    np.testing.assert_allclose(push.force_at(0.9), [80.0, 0.0, 0.0], atol=1e-12)
    np.testing.assert_allclose(push.force_at(0.6), [40.0, 0.0, 0.0], atol=1e-9)  # sin^2(pi/4)
    np.testing.assert_allclose(push.force_at(0.5), 0.0, atol=0)
    np.testing.assert_allclose(push.force_at(1.3), 0.0, atol=0)


def test_a_ramp_of_exactly_half_the_push_still_peaks():
    push = PushConfig(force=[0.05, 0.0, 0.0], start=0.0, duration=1.0, ramp=0.5)
    push.validate()
    np.testing.assert_allclose(push.force_at(0.5), [0.05, 0.0, 0.0], rtol=1e-12)


@pytest.mark.parametrize("changes, message", [
    ({"ramp": 1000.0}, r"push.ramp must be at most half of push.duration \(1.0 s\), got 1000.0"),
    ({"ramp": 0.51}, r"push.ramp must be at most half of push.duration \(1.0 s\), got 0.51"),
    ({"ramp": 0.0}, r"push.ramp must be a finite number > 0, got 0.0"),
    ({"start": -0.1}, r"push.start must be a finite number >= 0, got -0.1"),
    ({"duration": float("nan")}, r"push.duration must be a finite number >= 0, got nan"),
    ({"force": [1.0, float("inf"), 0.0]}, r"push.force\[1\] must be finite, got inf"),
])
def test_bad_pushes_are_refused(changes, message):
    push = PushConfig(force=[0.05, 0.0, 0.0], start=0.5, duration=1.0, ramp=0.2)
    for key, value in changes.items():
        setattr(push, key, value)
    with pytest.raises(ConfigError, match=message):
        push.validate()


@pytest.mark.parametrize("changes, message", [
    ({"start": -1.0}, r"tcp_motion.start must be a finite number >= 0, got -1.0"),
    ({"duration": -2.0}, r"tcp_motion.duration must be a finite number >= 0, got -2.0"),
    ({"displacement": [0.1, 0.0]}, r"tcp_motion.displacement must have 3 entries, got 2"),
])
def test_bad_motions_are_refused(changes, message):
    motion = TcpMotionConfig(displacement=[0.3, 0.0, 0.0], start=0.5, duration=2.0)
    motion.validate()
    for key, value in changes.items():
        setattr(motion, key, value)
    with pytest.raises(ConfigError, match=message):
        motion.validate()
