"""Posture kinematics of centred steerable wheels: round trips, rolling, slip, bad input."""

import math

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from pydrake.autodiffutils import AutoDiffXd

from wbimp_drake.common.errors import ConfigError
from wbimp_drake.platforms.type12.kinematics import (
    JUSTIN_TRACK_WIDTH,
    JUSTIN_WHEEL_RADIUS,
    JUSTIN_WHEELBASE,
    Type12Geometry,
    WheelTwistEstimator,
    characteristic_length,
    chart_from_direction,
    contact_point_velocities,
    direction_from_chart,
    fold_steering_angle,
    mobility_from_twist,
    rolling_matrix,
    slip_speed,
    twist_from_mobility,
    twist_from_wheel_states,
    wheel_contact_velocities,
    wheel_states_from_twist,
)

JUSTIN = Type12Geometry()

speeds = st.floats(-2.0, 2.0, allow_nan=False)
yaw_rates = st.floats(-3.0, 3.0, allow_nan=False)
twists = st.tuples(speeds, speeds, yaw_rates).map(np.array)
coordinates = st.floats(-1.0, 1.0, allow_nan=False)


@st.composite
def geometries(draw):
    """Valid, well-conditioned wheel layouts of 3 to 6 wheels."""
    count = draw(st.integers(3, 6))
    positions = [[draw(coordinates), draw(coordinates)] for _ in range(count)]
    points = np.array(positions)
    singular_values = np.linalg.svd(points - points.mean(axis=0), compute_uv=False)
    assume(singular_values[1] > 0.1)
    gaps = [np.linalg.norm(points[i] - points[j])
            for i in range(count) for j in range(i)]
    assume(min(gaps) > 0.05)
    radius = draw(st.floats(0.02, 0.5))
    return Type12Geometry(wheel_positions=positions, wheel_radius=radius)


def test_default_geometry_is_justins_footprint():
    points = JUSTIN.positions()
    assert points.shape == (4, 2)
    np.testing.assert_allclose(np.ptp(points[:, 0]), JUSTIN_WHEELBASE, rtol=0, atol=1e-15)
    np.testing.assert_allclose(np.ptp(points[:, 1]), JUSTIN_TRACK_WIDTH, rtol=0, atol=1e-15)
    np.testing.assert_allclose(points.mean(axis=0), [0.0, 0.0], atol=1e-15)
    assert JUSTIN.wheel_radius == JUSTIN_WHEEL_RADIUS == 0.1016
    JUSTIN.validate()


def test_rolling_matrix_matches_contact_point_velocities():
    twist = np.array([0.3, -0.2, 0.7])
    np.testing.assert_allclose(
        rolling_matrix(JUSTIN.positions()) @ twist,
        contact_point_velocities(JUSTIN.positions(), twist).reshape(-1), atol=1e-15)
    # Front-left wheel at (0.39475, 0.225): v = (v_x - omega y, v_y + omega x).
    np.testing.assert_allclose(
        contact_point_velocities(JUSTIN.positions(), twist)[0],
        [0.3 - 0.7 * 0.225, -0.2 + 0.7 * 0.39475], atol=1e-15)


@settings(max_examples=200, deadline=None)
@given(twist=twists)
def test_twist_to_wheels_to_twist_is_exact(twist):
    angles, drive_speeds = wheel_states_from_twist(
        JUSTIN.positions(), JUSTIN.wheel_radius, twist)
    recovered, slip = twist_from_wheel_states(
        JUSTIN.positions(), JUSTIN.wheel_radius, angles, drive_speeds)
    np.testing.assert_allclose(recovered, twist, rtol=0, atol=1e-12)
    np.testing.assert_allclose(slip, 0.0, atol=1e-12)


@settings(max_examples=100, deadline=None)
@given(geometry=geometries(), twist=twists)
def test_round_trip_holds_for_any_type12_geometry(geometry, twist):
    geometry.validate()
    angles, drive_speeds = wheel_states_from_twist(
        geometry.positions(), geometry.wheel_radius, twist)
    recovered, _ = twist_from_wheel_states(
        geometry.positions(), geometry.wheel_radius, angles, drive_speeds)
    np.testing.assert_allclose(recovered, twist, rtol=0, atol=1e-12)


@settings(max_examples=100, deadline=None)
@given(geometry=geometries(), twist=twists)
def test_contact_points_roll_without_lateral_velocity(geometry, twist):
    positions, radius = geometry.positions(), geometry.wheel_radius
    angles, drive_speeds = wheel_states_from_twist(positions, radius, twist)
    velocities = contact_point_velocities(positions, twist)
    headings = np.stack([np.cos(angles), np.sin(angles)], axis=1)
    laterals = np.stack([-np.sin(angles), np.cos(angles)], axis=1)
    np.testing.assert_allclose(np.sum(velocities * laterals, axis=1), 0.0, atol=1e-12)
    np.testing.assert_allclose(np.sum(velocities * headings, axis=1),
                               radius * drive_speeds, atol=1e-12)
    assert np.all(np.abs(angles) <= math.pi / 2 + 1e-15)


@settings(max_examples=100, deadline=None)
@given(twist=twists,
       references=st.lists(st.floats(-10, 10), min_size=4, max_size=4).map(np.array))
def test_reference_angles_pick_the_nearest_representative(twist, references):
    angles, drive_speeds = wheel_states_from_twist(
        JUSTIN.positions(), JUSTIN.wheel_radius, twist, reference_angles=references)
    assert np.all(np.abs(angles - references) <= math.pi / 2 + 1e-12)
    # Same wheel motion as the representative in [-pi/2, pi/2].
    np.testing.assert_allclose(
        wheel_contact_velocities(JUSTIN.wheel_radius, angles, drive_speeds),
        contact_point_velocities(JUSTIN.positions(), twist), atol=1e-12)


def test_standstill_and_icr_keep_the_reference_angle():
    references = np.array([0.1, 0.2, 0.3, 0.4])
    angles, drive_speeds = wheel_states_from_twist(
        JUSTIN.positions(), JUSTIN.wheel_radius, np.zeros(3), reference_angles=references)
    np.testing.assert_array_equal(angles, references)
    np.testing.assert_array_equal(drive_speeds, 0.0)

    # Rotation about the front-left wheel: that wheel is at the ICR.
    x_0, y_0 = JUSTIN.positions()[0]
    omega = 0.5
    angles, drive_speeds = wheel_states_from_twist(
        JUSTIN.positions(), JUSTIN.wheel_radius, np.array([omega * y_0, -omega * x_0, omega]),
        reference_angles=references)
    assert angles[0] == references[0] and drive_speeds[0] == 0.0
    assert np.all(np.isfinite(angles)) and np.all(np.abs(drive_speeds[1:]) > 0.1)


@pytest.mark.parametrize("angle, folded", [
    (0.0, 0.0), (0.3, 0.3), (1.5, 1.5), (-1.5, -1.5), (1.7, 1.7 - math.pi),
    (math.pi, 0.0), (3.0, 3.0 - math.pi), (-2.0, -2.0 + math.pi), (7.0, 7.0 - 2 * math.pi),
])
def test_fold_steering_angle(angle, folded):
    np.testing.assert_allclose(fold_steering_angle(angle), folded, atol=1e-12)


def test_fold_steering_angle_differentiates():
    folded = fold_steering_angle(AutoDiffXd(3.0, [1.0]))
    np.testing.assert_allclose(folded.value(), 3.0 - math.pi, atol=1e-12)
    np.testing.assert_allclose(folded.derivatives(), [1.0], atol=1e-12)


def test_skid_steering_least_squares_by_hand():
    # All wheels straight, left wheels roll at 1 m/s, right ones stand: no rigid
    # motion fits. Normal equations (sum x_i = sum y_i = 0, x = +-b, y = +-a):
    # v_x = (v_L + v_R) / 2, v_y = 0, omega = -a (v_L - v_R) / (2 (a^2 + b^2)).
    a, b = JUSTIN_TRACK_WIDTH / 2, JUSTIN_WHEELBASE / 2
    v_left = 1.0
    drive_speeds = np.array([v_left, 0.0, v_left, 0.0]) / JUSTIN.wheel_radius
    twist, slip = twist_from_wheel_states(
        JUSTIN.positions(), JUSTIN.wheel_radius, np.zeros(4), drive_speeds)
    omega = -a * v_left / (2 * (a**2 + b**2))
    np.testing.assert_allclose(twist, [v_left / 2, 0.0, omega], atol=1e-14)
    # Front-left wheel: rolls (1, 0), the platform moves it (v_x - omega a, omega b).
    np.testing.assert_allclose(
        slip[0], [v_left - (v_left / 2 - omega * a), -omega * b], atol=1e-14)
    np.testing.assert_allclose(slip_speed(slip), np.max(np.linalg.norm(slip, axis=1)))
    assert slip_speed(slip) > 0.1


@settings(max_examples=100, deadline=None)
@given(angles=st.lists(st.floats(-4, 4), min_size=4, max_size=4).map(np.array),
       drive_speeds=st.lists(st.floats(-20, 20), min_size=4, max_size=4).map(np.array))
def test_slip_is_orthogonal_to_every_rigid_motion(angles, drive_speeds):
    _, slip = twist_from_wheel_states(
        JUSTIN.positions(), JUSTIN.wheel_radius, angles, drive_speeds)
    np.testing.assert_allclose(rolling_matrix(JUSTIN.positions()).T @ slip.reshape(-1),
                               0.0, atol=1e-12)


def test_characteristic_length_is_rms_wheel_distance():
    a, b = JUSTIN_TRACK_WIDTH / 2, JUSTIN_WHEELBASE / 2
    np.testing.assert_allclose(characteristic_length(JUSTIN.positions()),
                               math.hypot(a, b), rtol=1e-15)


@settings(max_examples=100, deadline=None)
@given(twist=twists)
def test_mobility_is_rms_contact_speed_for_centred_wheels(twist):
    length = characteristic_length(JUSTIN.positions())
    eta, direction = mobility_from_twist(twist, length)
    speeds_of_wheels = np.linalg.norm(contact_point_velocities(JUSTIN.positions(), twist),
                                      axis=1)
    np.testing.assert_allclose(eta, np.sqrt(np.mean(speeds_of_wheels**2)),
                               rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(twist_from_mobility(eta, direction, length), twist,
                               rtol=0, atol=1e-12)


@settings(max_examples=100, deadline=None)
@given(beta_1=st.floats(-3.1, 3.1), beta_2=st.floats(-1.5, 1.5))
def test_chart_round_trip_away_from_the_poles(beta_1, beta_2):
    direction = direction_from_chart(beta_1, beta_2)
    np.testing.assert_allclose(np.linalg.norm(direction), 1.0, rtol=1e-15)
    np.testing.assert_allclose(chart_from_direction(direction), [beta_1, beta_2],
                               atol=1e-9)


def test_chart_degenerates_at_pure_rotation():
    # Every beta_1 gives the same direction at the pole.
    for beta_1 in (0.0, 1.0, -2.5):
        np.testing.assert_allclose(direction_from_chart(beta_1, math.pi / 2), [0, 0, 1],
                                   atol=1e-15)
    assert chart_from_direction([0.0, 0.0, 2.0]) == (0.0, math.pi / 2)


@pytest.mark.parametrize("geometry, field, value", [
    (Type12Geometry(wheel_radius=-0.1), "platform.geometry.wheel_radius", "-0.1"),
    (Type12Geometry(wheel_radius=0.0), "platform.geometry.wheel_radius", "0.0"),
    (Type12Geometry(wheel_radius=float("nan")), "platform.geometry.wheel_radius", "nan"),
    (Type12Geometry(wheel_positions=[[0.3, 0.2]]), "platform.geometry.wheel_positions",
     "got 1"),
    (Type12Geometry(wheel_positions=[]), "platform.geometry.wheel_positions", "got 0"),
    (Type12Geometry(wheel_positions=[[0.4, 0.2], [-0.4, 0.2]]),
     "platform.geometry.wheel_positions", "got 2"),
    (Type12Geometry(wheel_positions=[[0.4, 0.0], [0.1, 0.0], [-0.3, 0.0], [-0.5, 0.0]]),
     "platform.geometry.wheel_positions", "one line"),
    (Type12Geometry(wheel_positions=[[0.0, 0.0], [0.2, 0.1], [0.4, 0.2]]),
     "platform.geometry.wheel_positions", "one line"),
    (Type12Geometry(wheel_positions=[[0.4, 0.2], [0.4, 0.2], [-0.4, 0.2], [-0.4, -0.2]]),
     "platform.geometry.wheel_positions", "coincide"),
    (Type12Geometry(wheel_positions=[[0.4, 0.2], [0.4], [-0.4, 0.2]]),
     r"platform.geometry.wheel_positions\[1\]", "2 entries"),
    (Type12Geometry(wheel_positions=[[0.4, 0.2], [0.4, float("inf")], [-0.4, 0.2]]),
     r"platform.geometry.wheel_positions\[1\]", "inf"),
])
def test_bad_geometry_raises_config_error_naming_the_field(geometry, field, value):
    with pytest.raises(ConfigError, match=field) as error:
        geometry.validate()
    assert value in str(error.value)
    assert "\n" not in str(error.value)


def test_validate_uses_the_given_field_path():
    with pytest.raises(ConfigError, match=r"^scenario\.base\.wheel_radius must be"):
        Type12Geometry(wheel_radius=-1.0).validate("scenario.base")


class TestWheelTwistEstimator:

    def make(self):
        system = WheelTwistEstimator(JUSTIN)
        return system, system.CreateDefaultContext()

    def test_ports(self):
        system, _ = self.make()
        assert system.get_steering_angles_input_port().size() == 4
        assert system.get_drive_speeds_input_port().size() == 4
        assert system.get_wheel_twist_output_port().size() == 3
        assert system.get_slip_speed_output_port().size() == 1
        assert system.num_continuous_states() == 0

    def test_outputs_match_the_functions(self):
        system, context = self.make()
        angles = np.array([0.1, -0.3, 0.5, 1.2])
        drive_speeds = np.array([3.0, -1.0, 2.0, 0.5])
        system.get_steering_angles_input_port().FixValue(context, angles)
        system.get_drive_speeds_input_port().FixValue(context, drive_speeds)
        twist, slip = twist_from_wheel_states(
            JUSTIN.positions(), JUSTIN.wheel_radius, angles, drive_speeds)
        np.testing.assert_allclose(
            system.get_wheel_twist_output_port().Eval(context), twist, atol=1e-14)
        np.testing.assert_allclose(
            system.get_slip_speed_output_port().Eval(context), [slip_speed(slip)],
            atol=1e-14)

    def test_autodiff_jacobian_in_drive_speeds(self):
        # wheel_twist = pinv(A) r_w (cos b_i, sin b_i) phi_dot_i: linear in phi_dot.
        system = WheelTwistEstimator(JUSTIN).ToAutoDiffXd()
        context = system.CreateDefaultContext()
        angles = np.array([0.1, -0.3, 0.5, 1.2])
        system.get_steering_angles_input_port().FixValue(
            context, [AutoDiffXd(a, np.zeros(4)) for a in angles])
        system.get_drive_speeds_input_port().FixValue(
            context, [AutoDiffXd(1.0, row) for row in np.eye(4)])
        twist = system.get_wheel_twist_output_port().Eval(context)
        jacobian = np.array([entry.derivatives() for entry in twist])
        rolling = np.zeros((8, 4))
        rolling[0::2, :] = np.diag(JUSTIN.wheel_radius * np.cos(angles))
        rolling[1::2, :] = np.diag(JUSTIN.wheel_radius * np.sin(angles))
        expected = np.linalg.pinv(rolling_matrix(JUSTIN.positions())) @ rolling
        np.testing.assert_allclose(jacobian, expected, atol=1e-12)
        slip = system.get_slip_speed_output_port().Eval(context)[0]
        assert np.isfinite(slip.value()) and np.all(np.isfinite(slip.derivatives()))

    def test_consistent_wheels_have_zero_slip_and_finite_derivatives(self):
        system = WheelTwistEstimator(JUSTIN).ToAutoDiffXd()
        context = system.CreateDefaultContext()
        angles, drive_speeds = wheel_states_from_twist(
            JUSTIN.positions(), JUSTIN.wheel_radius, np.array([0.2, 0.1, 0.3]))
        system.get_steering_angles_input_port().FixValue(
            context, [AutoDiffXd(a, row) for a, row in zip(angles, np.eye(4))])
        system.get_drive_speeds_input_port().FixValue(
            context, [AutoDiffXd(s, np.zeros(4)) for s in drive_speeds])
        slip = system.get_slip_speed_output_port().Eval(context)[0]
        np.testing.assert_allclose(slip.value(), 0.0, atol=1e-14)
        assert np.all(np.isfinite(slip.derivatives()))
