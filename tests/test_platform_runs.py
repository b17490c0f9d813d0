"""Platform-only studies: base trajectories, ``wbimp run`` on diagrams/platform_*.yaml.

Each shipped platform scenario runs once through the CLI (durations shortened where
the claim stays meaningful) and its summary meets issue 3's "done when": slip at most
1 mm/s and everything finite on every scenario, the circle within 5 mm once the wheels
have converged, the sideways start at its goal.
"""

import base64
import json
import math
import re
import subprocess
import sys

import numpy as np
import pytest

from wbimp_drake import cli
from wbimp_drake.platforms.base_trajectories import (
    KINDS,
    BaseTrajectoryConfig,
    BaseTrajectorySource,
)
from wbimp_drake.common.errors import ConfigError
from wbimp_drake.scenario.overrides import apply_overrides
from wbimp_drake.scenario.loading import load_scenario, shipped_scenario

# Scenario file, and the --set overrides that keep its test short.
RUNS = {
    "circle": ("platform_circle.yaml", ["simulation.duration=6.0"]),  # settle: 4 s
    "sideways": ("platform_sideways_step.yaml", ["simulation.duration=4.5"]),  # moves until 3.5 s
    "figure_eight": ("platform_figure_eight.yaml", ["simulation.duration=9.0"]),  # reverses at 8 s
    "admittance": ("platform_admittance_push.yaml", ["simulation.duration=3.0"]),
}
OUTPUTS = {"summary.json", "log.npz", "path.png", "steering.png", "wheel_speeds.png",
           "scenario.yaml"}
SUMMARY_KEYS = {"tracking_error_rms", "tracking_error_max", "tracking_error_max_converged",
                "max_slip_speed", "max_steering_rate", "all_finite", "sim_time", "wall_time"}


def run_args(name, out, *extra):
    filename, overrides = RUNS[name]
    args = ["run", str(shipped_scenario(filename)), "--out", str(out)]
    for assignment in [*overrides, *extra]:
        args += ["--set", assignment]
    return args


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    """Each scenario run once without HTML: name -> (out dir, summary, log)."""
    results = {}
    for name in RUNS:
        out = tmp_path_factory.mktemp(name)
        assert cli.main(run_args(name, out) + ["--no-html"]) == 0
        summary = json.loads((out / "summary.json").read_text())
        with np.load(out / "log.npz") as data:
            log = {key: data[key] for key in data.files}
        results[name] = out, summary, log
    return results


# ---------------------------------------------------------------------------------
# Base trajectories.


def smooth_config(kind):
    return BaseTrajectoryConfig(kind=kind, goal=[0.3, -0.5, 1.0], point=[0.39, 0.225])


@pytest.mark.parametrize("kind", ["point_to_point", "circle", "figure_eight",
                                  "rotation_about_point"])
def test_trajectories_start_at_rest_and_are_their_own_derivatives(kind):
    trajectory = smooth_config(kind).make_trajectory()
    for value in trajectory(0.0):
        np.testing.assert_allclose(value, 0.0, atol=1e-15)
    step = 1e-6
    for t in np.linspace(0.01, 17.0, 97):  # across every start, ramp and end
        r_minus, rd_minus, _ = trajectory(t - step)
        r_plus, rd_plus, _ = trajectory(t + step)
        r, rd, rdd = trajectory(t)
        np.testing.assert_allclose((r_plus - r_minus) / (2 * step), rd, atol=1e-6)
        np.testing.assert_allclose((rd_plus - rd_minus) / (2 * step), rdd, atol=1e-5)


def test_point_to_point_and_rotation_end_at_rest_at_their_final_pose():
    for kind in ("point_to_point", "rotation_about_point"):
        config = smooth_config(kind)
        trajectory = config.make_trajectory()
        r, rd, rdd = trajectory(config.start + config.duration + 0.1)
        np.testing.assert_allclose(r, trajectory.final(), atol=1e-12)
        np.testing.assert_allclose(np.r_[rd, rdd], 0.0, atol=1e-12)
    np.testing.assert_allclose(smooth_config("point_to_point").make_trajectory().final(),
                               [0.3, -0.5, 1.0])


def test_source_outputs_the_trajectory_of_time():
    trajectory = smooth_config("circle").make_trajectory()
    source = BaseTrajectorySource(trajectory)
    assert source.num_input_ports() == 0
    assert [source.get_output_port(i).get_name() for i in range(3)] == [
        "r_des", "rd_des", "rdd_des"]
    context = source.CreateDefaultContext()
    context.SetTime(3.7)
    expected = trajectory(3.7)
    for port, value in zip((source.get_r_des_output_port(), source.get_rd_des_output_port(),
                            source.get_rdd_des_output_port()), expected):
        assert port.size() == 3
        np.testing.assert_array_equal(port.Eval(context), value)


@pytest.mark.parametrize("kind", ["none", "admittance"])
def test_kinds_without_a_function_of_time(kind):
    with pytest.raises(ValueError, match="not a function of time"):
        BaseTrajectoryConfig(kind=kind).make_trajectory()


@pytest.mark.parametrize("changes, match", [
    (dict(kind="spiral"), r"base_trajectory.kind must be one of none, point_to_point, .*"
                          r"got 'spiral'"),
    (dict(kind="point_to_point", duration=0.0),
     r"base_trajectory.duration must be > 0 \(r_des must be twice differentiable: a "
     r"point_to_point move of zero duration steps the position\), got 0.0"),
    (dict(kind="point_to_point", start=-1.0), r"base_trajectory.start must be >= 0 .*got -1.0"),
    (dict(kind="point_to_point", goal=[1.0, 2.0]), r"base_trajectory.goal must have 3 entries"),
    (dict(kind="point_to_point", goal=[1.0, float("nan"), 0.0]),
     r"base_trajectory.goal\[1\] must be finite, got nan"),
    (dict(kind="circle", ramp=0.0), r"base_trajectory.ramp must be > 0 \(r_des must be "
                                    r"twice differentiable: .*steps the velocity.*got 0.0"),
    (dict(kind="circle", radius=0.0), r"base_trajectory.radius must be .*> 0, got 0.0"),
    (dict(kind="circle", speed=float("inf")), r"base_trajectory.speed must be finite, got inf"),
    (dict(kind="figure_eight", period=-8.0), r"base_trajectory.period must be > 0 .*got -8.0"),
    (dict(kind="rotation_about_point", point=[0.1]), r"base_trajectory.point must have 2"),
    (dict(kind="rotation_about_point", duration=0.0), r"base_trajectory.duration must be > 0"),
    (dict(kind="admittance", mass=[30.0, 0.0, 10.0]),
     r"base_trajectory.mass\[1\] must be > 0, got 0.0"),
    (dict(kind="admittance", mass=[30.0, 30.0], damping=[1.0, 1.0]),
     r"base_trajectory.mass must have 3 entries"),
    (dict(kind="admittance", damping=[60.0, -1.0, 20.0]),
     r"base_trajectory.damping\[1\] must be >= 0, got -1.0"),
    (dict(kind="admittance", tau_ext=[1.0, 2.0]), r"base_trajectory.tau_ext must have 3"),
    (dict(kind="circle", settle=-1.0), r"base_trajectory.settle must be >= 0, got -1.0"),
])
def test_bad_trajectories_name_the_field_and_value(changes, match):
    config = BaseTrajectoryConfig(**changes)
    with pytest.raises(ConfigError, match=match) as error:
        config.validate()
    assert "\n" not in str(error.value)


def test_every_kind_validates_at_its_defaults():
    for kind in KINDS:
        BaseTrajectoryConfig(kind=kind).validate()


# ---------------------------------------------------------------------------------
# wbimp run on the shipped scenarios.


@pytest.mark.parametrize("name", RUNS)
def test_every_platform_scenario_is_finite_and_does_not_slip(runs, name):
    out, summary, log = runs[name]
    assert {path.name for path in out.iterdir()} == OUTPUTS  # --no-html: no recording
    assert SUMMARY_KEYS <= summary.keys()
    assert summary["all_finite"] is True and summary["stopped_because"] == ""
    assert summary["max_slip_speed"] <= 1e-3
    duration = float(RUNS[name][1][0].split("=")[1])
    assert summary["sim_time"] == pytest.approx(duration)
    assert summary["wall_time"] > 0
    scenario = load_scenario(out / "scenario.yaml")
    assert scenario.study == "platform" and scenario.simulation.duration == duration
    # Steps, not samples, set the extremes; the samples stay within them.
    assert np.abs(log["steering_rates"]).max() <= summary["max_steering_rate"] + 1e-12
    assert log["slip_speed"].max() <= summary["max_slip_speed"] + 1e-12
    assert summary["max_steering_rate"] <= scenario.platform.type12.steering_rate_limit
    for key, value in log.items():
        if value.dtype.kind == "f":
            assert np.all(np.isfinite(value)), key
    error = np.linalg.norm(log["q"][:, 0:2] - log["r_des"][:, 0:2], axis=1)
    assert summary["tracking_error_rms"] == pytest.approx(np.sqrt(np.mean(error**2)))
    assert error.max() <= summary["tracking_error_max"] + 1e-12
    assert summary["tracking_error_max_converged"] <= summary["tracking_error_max"]


def test_circle_converges_within_5_mm_at_default_gains(runs):
    _, summary, log = runs["circle"]
    assert summary["settle"] == 4.0
    assert summary["tracking_error_max_converged"] <= 5e-3
    assert summary["yaw_error_max_converged"] <= 5e-3
    # It did go round: 0.4 m/s for 5 of the 6 s (the ramp counts half).
    travelled = np.sum(np.linalg.norm(np.diff(log["q"][:, 0:2], axis=0), axis=1))
    assert travelled == pytest.approx(0.4 * 5.0, rel=0.01)


def test_sideways_start_reaches_its_goal(runs):
    _, summary, log = runs["sideways"]
    assert summary["goal"] == [0.0, 0.5, 0.0]
    assert summary["goal_error"] <= 0.01
    np.testing.assert_allclose(summary["final_pose"], [0.0, 0.5, 0.0], atol=0.01)
    np.testing.assert_allclose(log["steering_angles"][0], 0.0)  # wheels start straight
    np.testing.assert_allclose(np.abs(log["steering_angles"][-1]), math.pi / 2, atol=0.01)


def test_figure_eight_reverses_without_turning_the_wheels_around(runs):
    _, summary, log = runs["figure_eight"]
    eta, times = log["mobility"], log["time"]
    assert eta.max() > 0.5 and eta.min() < -0.2  # forwards, then backwards
    assert summary["tracking_error_max"] <= 2e-3
    at_reversal = np.abs(times - 8.0) < 0.3
    assert np.abs(log["steering_rate_cmd"][at_reversal]).max() < 0.5


def test_admittance_push_follows_the_admittance(runs):
    out, summary, log = runs["admittance"]
    config = load_scenario(out / "scenario.yaml").base_trajectory
    assert summary["goal"] is None
    # r_des solves M rdd + D rd = tau_ext from rest: rd = tau/D (1 - exp(-D t / M)).
    tau, mass, damping = (np.array(v) for v in (config.tau_ext, config.mass, config.damping))
    t = log["time"][:, None]
    expected = tau / damping * (1 - np.exp(-damping / mass * t))
    np.testing.assert_allclose(log["rd_des"], expected, atol=1e-6)
    # ... and the base follows it once the wheels have turned.
    converged = log["time"] >= config.settle
    np.testing.assert_allclose(log["v"][converged], log["rd_des"][converged], atol=1e-3)
    assert summary["tracking_error_max_converged"] <= 1e-3


def test_html_recording_shows_the_wheels(tmp_path):
    out = tmp_path / "html"
    args = run_args("admittance", out, "simulation.duration=1.0", "base_trajectory.settle=0.5")
    assert cli.main(args) == 0
    assert {path.name for path in out.iterdir()} == OUTPUTS | {"recording.html"}
    page = (out / "recording.html").read_text()
    assert "<html" in page
    # Meshcat embeds its scene commands as base64 msgpack.
    commands = b"".join(base64.b64decode(blob) for blob in re.findall(
        r"data:application/octet-binary;base64,([A-Za-z0-9+/=]+)", page))
    assert b"set_animation" in commands
    for i in range(4):
        assert f"/platform/wheel_{i}/hub/tyre".encode() in commands
    assert b"/platform/body" in commands


# ---------------------------------------------------------------------------------
# Bad input through the CLI.


@pytest.mark.parametrize("name, overrides, message", [
    ("circle", ["base_trajectory.ramp=0"],
     "base_trajectory.ramp must be > 0 (r_des must be twice differentiable: a circle "
     "without a ramp steps the velocity from rest), got 0.0"),
    ("sideways", ["base_trajectory.duration=0"],
     "base_trajectory.duration must be > 0 (r_des must be twice differentiable: a "
     "point_to_point move of zero duration steps the position), got 0.0"),
    ("circle", ["base_trajectory.kind=spiral"],
     "base_trajectory.kind must be one of none, point_to_point, circle, figure_eight, "
     "rotation_about_point, admittance, got 'spiral'"),
    ("circle", ["base_trajectory.kind=none"],
     "base_trajectory.kind must be one of point_to_point, circle, figure_eight, "
     "rotation_about_point, admittance for study: platform, got 'none'"),
    ("circle", ["platform.kind=ideal"],
     "platform.kind must be 'type12' for study: platform (it simulates the wheels), "
     "got 'ideal'"),
    ("circle", ["study=wheels"], "study must be one of whole_body, platform, got 'wheels'"),
    ("circle", ["simulation.duration=3"],
     "base_trajectory.settle must be less than simulation.duration (3.0 s), got 4.0"),
    ("circle", ["base_trajectory.radious=2"], "unknown scenario key 'base_trajectory.radious'"),
    ("circle", ["platform.type12.steering_bandwidth=0"],
     "platform.type12.steering_bandwidth must be a finite number > 0, got 0.0"),
])
def test_bad_input_is_one_config_error_line(tmp_path, capsys, name, overrides, message):
    out = tmp_path / "out"
    assert cli.main(run_args(name, out, *overrides) + ["--no-html"]) == 2
    captured = capsys.readouterr()
    assert captured.err.startswith(f"wbimp run: error: {message}")
    assert captured.err.count("\n") == 1 and captured.err.endswith("\n")
    assert captured.out == ""
    assert not out.exists()


def test_bad_input_from_a_subprocess_has_no_traceback(tmp_path):
    out = tmp_path / "out"
    result = subprocess.run(
        [sys.executable, "-m", "wbimp_drake.cli", *run_args(
            "sideways", out, "base_trajectory.duration=0.0")],
        capture_output=True, text=True, timeout=120)
    assert result.returncode == 2
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in result.stderr
    assert lines[0].startswith("wbimp run: error: base_trajectory.duration must be > 0")
    assert not out.exists()


def test_the_shipped_scenarios_resolve_as_documented():
    expected = {
        "platform_circle.yaml": "circle",
        "platform_sideways_step.yaml": "point_to_point",
        "platform_figure_eight.yaml": "figure_eight",
        "platform_admittance_push.yaml": "admittance",
    }
    for filename, kind in expected.items():
        path = shipped_scenario(filename)
        text = path.read_text()
        assert text.startswith("#") and f"wbimp run diagrams/{filename}" in text
        scenario = load_scenario(path)
        assert (scenario.study, scenario.platform.kind, scenario.base_trajectory.kind) == (
            "platform", "type12", kind)
    sideways = load_scenario(shipped_scenario("platform_sideways_step.yaml"))
    assert sideways.base_trajectory.goal == [0.0, 0.5, 0.0]
    np.testing.assert_allclose(sideways.platform.type12.initial_steering_angles(), 0.0)
    # An override lands where it should and keeps the rest.
    changed = apply_overrides(sideways, ["base_trajectory.goal=[0.0, 0.2, 0.0]"])
    assert changed.base_trajectory.goal == [0.0, 0.2, 0.0]
    assert changed.base_trajectory.duration == sideways.base_trajectory.duration
