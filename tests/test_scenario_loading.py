"""wbimp_drake.scenario.loading: presets, typed YAML with named errors, dumping."""

import pytest
from pydrake.common.yaml import yaml_load_typed

from wbimp_drake.common.errors import ConfigError
from wbimp_drake.scenario.loading import (
    PRESETS,
    check_keys,
    dump_scenario,
    load_scenario,
    preset,
    read_yaml_mapping,
    shipped_scenario,
)
from wbimp_drake.scenario.schema import PlatformScenario, Scenario


def test_shipped_presets_exist_and_load():
    for filename in PRESETS.values():
        assert shipped_scenario(filename).is_file()
    assert isinstance(preset("linear3dof"), Scenario)
    with pytest.raises(ConfigError, match=r"^--model must be one of justin, linear3dof, got 'r2d2'$"):
        preset("r2d2")


def test_read_yaml_mapping_errors(tmp_path):
    with pytest.raises(ConfigError, match=r"^scenario file not found: .*nope.yaml'$"):
        read_yaml_mapping(tmp_path / "nope.yaml")
    bad = tmp_path / "bad.yaml"
    bad.write_text("a: [1, 2\n")
    with pytest.raises(ConfigError, match=r"bad.yaml: not valid YAML"):
        read_yaml_mapping(bad)
    listing = tmp_path / "list.yaml"
    listing.write_text("- 1\n- 2\n")
    with pytest.raises(ConfigError, match=r"list.yaml: a scenario file must be a mapping, got \[1, 2\]$"):
        read_yaml_mapping(listing)
    empty = tmp_path / "empty.yaml"
    empty.write_text("")
    assert read_yaml_mapping(empty) == {}


def test_check_keys_names_the_dotted_path():
    check_keys({"polemap": {"m_adm": {"n": 3}}}, Scenario, "")
    with pytest.raises(ConfigError, match=r"^unknown scenario key 'polemap.m_adm.size' \(known: lo, hi, n, log\)$"):
        check_keys({"polemap": {"m_adm": {"size": 3}}}, Scenario, "")
    with pytest.raises(ConfigError, match=r"^polemap must be a mapping, got 3$"):
        check_keys({"polemap": 3}, Scenario, "")


def test_load_over_defaults_a_wrong_type_and_platform_study(tmp_path):
    path = tmp_path / "s.yaml"
    path.write_text("polemap:\n  m_adm: {n: 7}\nrobot:\n  model: models/arm.urdf\n")
    scenario = load_scenario(path)
    assert scenario.polemap.m_adm.n == 7
    assert scenario.polemap.d_adm.n == Scenario().polemap.d_adm.n
    assert scenario.robot.model == str((tmp_path / "models" / "arm.urdf").resolve())
    path.write_text("polemap:\n  m_adm: {n: seven}\n")
    with pytest.raises(ConfigError, match=r"s.yaml: a value has the wrong type"):
        load_scenario(path)
    path.write_text("study: platform\nbase_trajectory: {kind: circle}\n")
    assert isinstance(load_scenario(path), PlatformScenario)
    assert load_scenario(None).polemap.m_adm.n == Scenario().polemap.m_adm.n


def test_dump_round_trips(tmp_path):
    scenario = Scenario()
    scenario.polemap.m_adm.n = 9
    scenario.description = "round trip"
    dump_scenario(scenario, tmp_path / "resolved.yaml")
    again = yaml_load_typed(schema=Scenario, filename=str(tmp_path / "resolved.yaml"))
    assert again.polemap.m_adm.n == 9
    assert again.description == "round trip"
