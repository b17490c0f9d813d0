"""wbimp_drake.scenario.simulation_config: the simulation section's step and checks."""

import dataclasses

import pytest

from pydrake.systems.analysis import SimulatorConfig

from wbimp_drake.common.errors import ConfigError
from wbimp_drake.scenario.simulation_config import SimulationConfig, same_fields, validate_simulator


def test_the_step_is_capped_at_the_control_period_only_when_sampled():
    config = SimulationConfig(control_period=0.002)
    assert (config.simulator.max_step_size, config.max_step_size()) == (0.01, 0.002)
    config.control_period = 0.0
    config.simulator.integration_scheme = "runge_kutta3"
    assert config.max_step_size() == 0.01
    config.validate()


def test_a_fixed_step_scheme_needs_a_sampled_controller():
    config = SimulationConfig(control_period=0.0)
    with pytest.raises(ConfigError, match=r"^simulation.simulator.integration_scheme runge_kutta2 "
                                          r"has no error estimate .* which must then be > 0$"):
        config.validate()


def test_equality_compares_the_simulator_config_by_value():
    a, b = SimulationConfig(), SimulationConfig()
    assert a.simulator is not b.simulator and a == b
    b.simulator.accuracy = 1e-6
    assert a != b
    assert same_fields(a, dataclasses.replace(a, duration=1.0)) is False
    assert same_fields(a, SimulatorConfig()) is NotImplemented


def test_the_simulator_checks_name_the_field():
    with pytest.raises(ConfigError, match=r"^sim.start_time must be 0, got 1.0$"):
        validate_simulator(SimulatorConfig(start_time=1.0), "sim")
    with pytest.raises(ConfigError, match=r"^sim.integration_scheme must be one of .*, got 'rk9'$"):
        validate_simulator(SimulatorConfig(integration_scheme="rk9"), "sim")
