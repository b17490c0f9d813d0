"""wbimp_drake.scenario.schema: grids and the whole-body Scenario's own checks."""

import pytest
from numpy.testing import assert_allclose

from wbimp_drake.common.errors import ConfigError
from wbimp_drake.scenario.schema import GridConfig, PlatformScenario, Scenario, parse_grid


def test_grid_values_linear_and_log():
    assert_allclose(GridConfig(lo=1.0, hi=3.0, n=3).values(), [1.0, 2.0, 3.0], rtol=0, atol=1e-15)
    assert_allclose(GridConfig(lo=1.0, hi=100.0, n=3, log=True).values(), [1.0, 10.0, 100.0],
                    rtol=1e-14, atol=0)


def test_parse_grid():
    grid = parse_grid("0.5:2:4", "--m-grid", log=True)
    assert (grid.lo, grid.hi, grid.n, grid.log) == (0.5, 2.0, 4, True)
    with pytest.raises(ConfigError, match=r"^--m-grid must be LO:HI:N, got '1:2'$"):
        parse_grid("1:2", "--m-grid")
    with pytest.raises(ConfigError, match=r"^--m-grid must be LO:HI:N with numbers, got '1:a:3'$"):
        parse_grid("1:a:3", "--m-grid")
    with pytest.raises(ConfigError, match=r"^--m-grid: hi must be >= lo, got lo=2.0 hi=1.0$"):
        parse_grid("2:1:3", "--m-grid")
    with pytest.raises(ConfigError, match=r"^--m-grid.n must be a whole number >= 1, got 0$"):
        parse_grid("1:2:0", "--m-grid")
    with pytest.raises(ConfigError, match=r"^--m-grid.lo must be a finite number > 0, got 0.0$"):
        parse_grid("0:2:3", "--m-grid")


def test_the_defaults_are_valid_and_validate_returns_the_scenario():
    scenario = Scenario()
    assert scenario.validate() is scenario
    assert scenario.study == "whole_body"
    platform = PlatformScenario()
    with pytest.raises(ConfigError, match=r"^base_trajectory.kind must be one of .* got 'none'$"):
        platform.validate()
    platform.base_trajectory.kind = "circle"
    assert platform.validate() is platform


def test_scenario_checks_name_the_field():
    scenario = Scenario()
    scenario.study = "orbit"
    with pytest.raises(ConfigError, match=r"^study must be one of whole_body, platform, got 'orbit'$"):
        scenario.validate()
    scenario = Scenario()
    scenario.study = "platform"
    with pytest.raises(ConfigError, match=r"^study 'platform' is set in the scenario file"):
        scenario.validate()
    scenario = Scenario()
    scenario.polemap.marginal_tolerance = -1.0
    with pytest.raises(ConfigError, match=r"^polemap.marginal_tolerance must be a finite number > 0"):
        scenario.validate()
    scenario = Scenario()
    scenario.polemap.d_adm.n = 2.5
    with pytest.raises(ConfigError, match=r"^polemap.d_adm.n must be a whole number >= 1, got 2.5$"):
        scenario.validate()

