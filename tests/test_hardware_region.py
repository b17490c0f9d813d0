"""The region of platform models on which the paper's three observations of Justin hold
together (wbimp_drake/studies/reproduce/hardware_region.py): the classification at
grid points inside and outside, the criteria, the preset's claim, the sweep file."""

import dataclasses
import math

import numpy as np
import pytest

from small_manifest import manifest_with
from wbimp_drake.common.errors import ConfigError
from wbimp_drake.platforms.presets import PLATFORM_PRESETS, platform_overrides
from wbimp_drake.scenario.loading import shipped_scenario
from wbimp_drake.studies.reproduce import MANIFEST
from wbimp_drake.studies.reproduce import hardware_region as region
from wbimp_drake.studies.reproduce.shipped import scenario_file
from wbimp_drake.studies.sweep import load_sweep_config, run_sweep

CRITERIA = region.RegionCriteria()
ADMITTANCES = MANIFEST.admittance_configs()
TABLE3, E3 = (label for label, _ in ADMITTANCES)


def _evaluate(overrides, label="point"):
    point = region.RegionPoint(label, tuple(overrides))
    e3 = scenario_file(MANIFEST.hardware_region.e3)  # E3's touch
    duration = region.touch_start(e3) + CRITERIA.observe_within
    return region.evaluate_linearizable(
        point, scenario_file("justin.yaml"), e3, ADMITTANCES, CRITERIA, duration
    )


@pytest.fixture(scope="module")
def preset():
    """The hardware-like preset: a lag of 100 rad/s without delay."""
    return _evaluate(platform_overrides("hardware_like"), "hardware_like")


def test_the_preset_meets_a_and_c_but_the_touch_is_too_slow_for_b(preset):
    assert preset.checks == {"a": True, "b": False, "c": True} and not preset.inside
    real, damping = preset.poles[TABLE3, False]
    assert -0.5 < real < -0.1 and 0 < damping < 0.05  # stable, lightly damped (E1)
    assert preset.poles[E3, False][0] > 0.3  # E3 without compensation grows
    assert all(preset.poles[label, True][0] < -0.9 for label in (TABLE3, E3))
    # The 1 cm touch grows to the torso-pitch limit 4.1 s after it (to the log's 5 ms),
    # past the bound; torso1 reaches its limit first.
    assert CRITERIA.limit_within < preset.limit_time < CRITERIA.observe_within
    np.testing.assert_allclose(preset.limit_time, 4.115, atol=0.1)
    assert preset.first_limit.startswith("torso1_joint first")


def test_a_slow_lag_is_outside_because_e1_is_unstable_without_compensation():
    point = _evaluate(region.lag_point(20.0, 0.0)[1])
    assert point.checks["a"] is False and point.checks["c"] is True and not point.inside
    assert point.poles[TABLE3, False][0] > 0.3
    assert math.isnan(point.limit_time)  # (a) fails: E3 is not simulated


def test_a_delay_of_50_ms_is_outside_even_on_a_fast_lag():
    point = _evaluate(region.lag_point(1000.0, 0.05)[1])
    assert point.checks["a"] is False and not point.inside


def test_linear_checks_and_the_limit_bound():
    poles = {(TABLE3, False): (-0.3, 0.02), (E3, False): (0.6, -0.04),
             (TABLE3, True): (-1.0, 0.5), (E3, True): (-1.0, 0.5)}
    checks, e3_unstable = region.linear_checks(poles, (TABLE3, E3), CRITERIA)
    assert checks == {"a": True, "c": True} and e3_unstable
    # Well damped is not E1's oscillation; one unstable compensated pole breaks (c).
    damped = {**poles, (TABLE3, False): (-3.0, 0.3), (E3, True): (0.01, -0.01)}
    assert region.linear_checks(damped, (TABLE3, E3), CRITERIA)[0] == {"a": False, "c": False}
    assert region.limit_check(3.0, CRITERIA) and not region.limit_check(3.01, CRITERIA)
    assert not region.limit_check(math.inf, CRITERIA)


def _result(points, preset):
    lag = {(i, 0.0): point for i, point in enumerate(points)}
    study = MANIFEST.hardware_region
    return region.RegionResult(lag, [], preset, CRITERIA, study.expected_inside, study.expected_soonest)


def test_the_claims_on_the_region(preset):
    outside = region.RegionPoint("lag 20 rad/s", (), checks={"a": False, "b": False, "c": True})
    soonest = dataclasses.replace(preset, label="lag 50 rad/s", limit_time=3.6)
    result = _result([outside, soonest, dataclasses.replace(preset, label="lag 100 rad/s")], preset)
    calibration = region.hardware_like_preset_inside(result)
    assert not calibration.holds and calibration.kind == "calibration"
    assert (calibration.paper, calibration.bound, calibration.sense, calibration.unit) == (1.5, 3.0, "at most", "s")
    np.testing.assert_allclose(calibration.ours, preset.limit_time, atol=1e-12)
    assert region.hardware_region_regression(result).holds
    # A point that moves inside, or another whose limit comes sooner, fails the
    # regression; a preset within the bound holds the calibration.
    moved = dataclasses.replace(soonest, checks={**soonest.checks, "b": True}, limit_time=2.5)
    assert not region.hardware_region_regression(_result([outside, moved], preset)).holds
    sooner = dataclasses.replace(preset, label="lag 100 rad/s", limit_time=3.2)
    assert not region.hardware_region_regression(_result([outside, soonest, sooner], preset)).holds
    assert region.hardware_like_preset_inside(_result([outside, moved], moved)).holds


def test_platform_presets_and_bad_names():
    assert platform_overrides("type12") == ["platform.kind=type12"]
    assert platform_overrides("hardware_like") == list(PLATFORM_PRESETS["hardware_like"])
    with pytest.raises(ConfigError, match=r"experiments.platforms must be one of ideal, lag, type12 \(platform kinds\) or hardware_like \(presets\), got 'wobbly'"):
        platform_overrides("wobbly", field="experiments.platforms")
    with pytest.raises(ConfigError, match="experiments.platforms"):
        manifest_with(experiments={"platforms": ("wobbly",)}).validate()


def test_the_sweep_file_maps_the_linear_conditions(tmp_path):
    config = load_sweep_config(shipped_scenario("sweep_justin_hardware_region.yaml"))
    keep = [config.labels.index(label) for label in ("lag_20_delay_0", "lag_100_delay_0")]
    config = dataclasses.replace(config, variants=[config.variants[i] for i in keep],
                                 labels=[config.labels[i] for i in keep])
    run_sweep(config, tmp_path / "region.h5", workers=1, show_progress=False)
    corners = {label: (c.mass[0], c.damping[0]) for label, c in ADMITTANCES}
    labels, conditions = region.linear_conditions_from_sweep(tmp_path / "region.h5", corners)
    assert labels == ["lag_20_delay_0", "lag_100_delay_0"]
    assert conditions[0] == {"a_stable": False, "c": True, "e3_unstable": True}
    assert conditions[1] == {"a_stable": True, "c": True, "e3_unstable": True}
    with pytest.raises(ConfigError, match="no grid point at the E3 admittance"):
        region.linear_conditions_from_sweep(tmp_path / "region.h5", {**corners, E3: (4.0, 21.0)})
