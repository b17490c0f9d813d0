"""The platform registry: kinds, their traits, the ``platform:`` section and add()."""

import dataclasses
import pickle
import typing

import numpy as np
import pytest

from pydrake.common.yaml import yaml_dump_typed, yaml_load_typed
from pydrake.systems.framework import DiagramBuilder

from wbimp_drake.common.errors import ConfigError
from wbimp_drake.loop.closed_loop import build_closed_loop
from wbimp_drake.platforms.ports import LOOP_SIGNALS, PlatformPorts, PlatformTraits
from wbimp_drake.platforms.registry import (
    LINEARIZABLE_KINDS,
    PLATFORM_KINDS,
    PlatformConfig,
    add_platform,
    kinds_with,
    platform_kind,
)
from wbimp_drake.robot.config import RobotConfig
from wbimp_drake.robot.model import RobotPlants
from wbimp_drake.scenario.schema import Scenario


def test_the_registered_kinds_and_the_linearizable_ones():
    assert PLATFORM_KINDS == ("ideal", "lag", "type12")
    assert LINEARIZABLE_KINDS == ("ideal", "lag")
    assert platform_kind("ideal").traits == PlatformTraits(linearizable=True, feeds_back_r_des=True)
    assert platform_kind("lag").traits == PlatformTraits(
        linearizable=True, feeds_back_r_des=False, observable=True)
    assert platform_kind("type12").traits == PlatformTraits(
        linearizable=False, feeds_back_r_des=True, observable=True)
    assert kinds_with("observable") == ("lag", "type12")
    assert kinds_with("fast") == ("ideal", "lag", "type12")


def test_an_unknown_kind_lists_the_registered_ones():
    with pytest.raises(ConfigError, match=r"^platform.kind must be one of ideal, lag, type12, got 'wobbly'$"):
        PlatformConfig(kind="wobbly").validate()


@pytest.mark.parametrize("name", PLATFORM_KINDS)
def test_every_kind_has_its_settings_field_in_the_platform_section(name):
    """PlatformConfig's field named as the kind has the kind's config type."""
    hints = typing.get_type_hints(PlatformConfig)
    assert hints[name] is platform_kind(name).config_type
    config = PlatformConfig(kind=name)
    assert config.settings() is getattr(config, name)
    assert config.describe().startswith(f"{name} platform")


def test_describe_adds_what_a_kind_has_to_say():
    assert PlatformConfig().describe() == "ideal platform"
    lag = PlatformConfig(kind="lag")
    lag.lag.bandwidth, lag.lag.delay = 5.0, 0.1
    assert lag.describe() == "lag platform (5 rad/s, 0.1 s delay)"
    assert PlatformConfig(kind="type12").describe() == "type12 platform"


@pytest.mark.parametrize(
    "change, match",
    [
        (lambda c: setattr(c.ideal, "kp", -1.0), r"platform\.ideal\.kp must be"),
        (lambda c: setattr(c.lag, "bandwidth", 0.0), r"platform\.lag\.bandwidth must be"),
        (lambda c: setattr(c.type12, "K_P", [1.0, 1.0]), r"platform\.type12\.K_P"),
    ],
)
def test_every_kinds_settings_are_validated_with_their_path(change, match):
    config = PlatformConfig()
    change(config)
    with pytest.raises(ConfigError, match=match):
        config.validate()


def test_the_yaml_shape_is_unchanged():
    text = "kind: lag\nlag: {bandwidth: 5.0, delay: 0.2}\nideal: {kp: 9.0}\n"
    config = yaml_load_typed(schema=PlatformConfig, data=text)
    assert (config.kind, config.lag.bandwidth, config.lag.delay) == ("lag", 5.0, 0.2)
    assert (config.ideal.kp, config.ideal.kd) == (9.0, 50.0)
    assert yaml_load_typed(schema=PlatformConfig, data=yaml_dump_typed(config)) == config


def test_ports_refuse_an_unknown_loop_signal():
    with pytest.raises(ValueError, match=r"unknown loop signals \['r_dot'\]"):
        PlatformPorts(kind="x", traits=PlatformTraits(True, True), system=None,
                      plant_state=None, f_r=None, inputs={"r_dot": None})


@pytest.mark.parametrize(
    "kind, reads",
    [
        ("ideal", {"r_des", "rd_des", "rdd_des", "tau_q", "external_forces"}),
        ("lag", {"rd_des", "tau_q", "external_forces"}),
        ("type12", {"r_des", "rd_des", "rdd_des"}),
    ],
)
def test_add_returns_the_ports_of_the_signals_the_kind_reads(arm_robot, kind, reads):
    """On the planar-base arm: every kind adds itself and names what it reads."""
    builder = DiagramBuilder()
    ports = add_platform(builder, config=PlatformConfig(kind=kind),
                         robot_plants=arm_robot, plant=arm_robot.float_plant)
    assert set(ports.inputs) == reads and reads <= set(LOOP_SIGNALS)
    assert all(ports.reads(signal) == (signal in reads) for signal in LOOP_SIGNALS)
    assert ports.kind == kind and ports.traits == platform_kind(kind).traits
    assert (ports.plant_state.size(), ports.f_r.size()) == (10, 3)
    for signal in reads - {"external_forces"}:
        expected = 2 if signal == "tau_q" else 3
        assert ports.inputs[signal].size() == expected, signal


def test_type12_needs_a_planar_base():
    with pytest.raises(ConfigError, match=r"platform.kind 'type12' needs a planar base.*\['r'\]"):
        add_platform(DiagramBuilder(), config=PlatformConfig(kind="type12"),
                     robot_plants=RobotPlants(RobotConfig()),
                     plant=RobotPlants(RobotConfig()).float_plant)


def test_a_kind_that_is_not_linearizable_is_refused_by_the_stability_study():
    scenario = Scenario()
    scenario.platform.kind = "type12"
    with pytest.raises(ConfigError, match=r"simulated only.*with the ideal or the lag platform"):
        build_closed_loop(scenario)


def test_the_platform_systems_keep_their_names_in_the_loop():
    names = {}
    for kind in LINEARIZABLE_KINDS:
        scenario = Scenario()
        scenario.platform = dataclasses.replace(scenario.platform, kind=kind)
        loop = build_closed_loop(scenario)
        names[kind] = loop.systems.platform.system.get_name()
        context = loop.create_context()
        np.testing.assert_allclose(
            loop.diagram.EvalTimeDerivatives(context).CopyToVector(), 0.0, atol=1e-12)
    assert names == {"ideal": "ideal_platform", "lag": "lag_platform"}


def test_the_platform_section_has_a_settings_field_per_registered_kind():
    # The fields come from the registry: a kind in _KINDS needs no field by hand.
    fields = {field.name: field for field in dataclasses.fields(PlatformConfig)}
    assert list(fields) == ["kind", *PLATFORM_KINDS, "observer"]
    for name in PLATFORM_KINDS:
        assert fields[name].type is platform_kind(name).config_type
        assert getattr(PlatformConfig(), name) == platform_kind(name).config_type()
    loaded = yaml_load_typed(schema=PlatformConfig, data="{kind: lag, lag: {bandwidth: 7.5}}")
    assert (loaded.kind, loaded.lag.bandwidth) == ("lag", 7.5)
    assert loaded.describe().startswith("lag platform (")


def test_the_platform_section_pickles_for_the_cluster_backends():
    config = PlatformConfig(kind="lag")
    config.lag.bandwidth = 9.0
    assert pickle.loads(pickle.dumps(config)) == config
    assert PlatformConfig.__module__ == "wbimp_drake.platforms.registry"
