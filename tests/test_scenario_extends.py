"""wbimp_drake.scenario.extends: ``extends:`` chains and ``robot.packages`` paths."""

import pytest

from wbimp_drake.common.errors import ConfigError
from pydrake.common.yaml import yaml_dump_typed

from wbimp_drake.scenario.extends import extended_defaults, extends_path, resolve_package_paths
from wbimp_drake.scenario.loading import load_scenario, preset
from wbimp_drake.scenario.schema import Scenario


def test_no_extends_is_none():
    assert extended_defaults("x.yaml", {}, load=None) is None


def test_extends_loads_the_other_file_relative_to_this_one(tmp_path):
    (tmp_path / "sub").mkdir()
    (tmp_path / "base.yaml").write_text("")
    calls = []
    result = extended_defaults(tmp_path / "sub" / "child.yaml", {"extends": "../base.yaml"},
                               load=lambda path, chain: calls.append((path, chain)) or "loaded")
    assert result == "loaded"
    assert calls == [((tmp_path / "base.yaml").resolve(), ((tmp_path / "sub" / "child.yaml").resolve(),))]


def test_extends_refusals(tmp_path):
    child = tmp_path / "child.yaml"
    with pytest.raises(ConfigError, match=r"extends: no such file .*missing.yaml"):
        extended_defaults(child, {"extends": "missing.yaml"}, load=None)
    with pytest.raises(ConfigError, match=r"extends: 'child.yaml' makes a cycle \(child.yaml -> child.yaml\)"):
        extended_defaults(child, {"extends": "child.yaml"}, load=None)


def test_extends_names_a_built_in_scenario_or_a_file(tmp_path):
    (tmp_path / "justin").write_text("")  # a name is a built-in's before it is a path
    built_in = {"justin": tmp_path / "diagrams" / "justin.yaml"}
    assert extends_path(tmp_path / "c.yaml", "justin", built_in) == built_in["justin"]
    assert extends_path(tmp_path / "c.yaml", "justin.yaml", built_in) == tmp_path / "justin.yaml"


def test_a_preset_key_names_its_replacement(tmp_path):
    old = tmp_path / "old.yaml"
    old.write_text("preset: justin\n")
    with pytest.raises(ConfigError, match=r"old.yaml: preset: is replaced by extends: "
                       r"\(write extends: justin\)$"):
        load_scenario(old)


def test_extending_a_built_in_by_name_is_the_built_in(tmp_path):
    child = tmp_path / "child.yaml"
    child.write_text("extends: justin\nadmittance:\n  mass: [3.0, 3.0, 1.0]\n")
    scenario = load_scenario(child)
    expected = preset("justin")
    expected.admittance.mass = [3.0, 3.0, 1.0]
    assert yaml_dump_typed(scenario) == yaml_dump_typed(expected)


def test_a_two_file_cycle_is_refused_through_load_scenario(tmp_path):
    (tmp_path / "a.yaml").write_text("extends: b.yaml\n")
    (tmp_path / "b.yaml").write_text("extends: a.yaml\n")
    with pytest.raises(ConfigError, match=r"makes a cycle \(a.yaml -> b.yaml -> a.yaml\)"):
        load_scenario(tmp_path / "a.yaml")


def test_relative_package_folders_become_absolute(tmp_path):
    scenario = Scenario()
    scenario.robot.packages = {"mine": "models/mine", "abs": "/opt/pkg"}
    resolve_package_paths(scenario, {"robot": {"packages": {"mine": "x", "abs": "y"}}},
                          tmp_path / "s.yaml")
    assert scenario.robot.packages == {"mine": str((tmp_path / "models" / "mine").resolve()),
                                       "abs": "/opt/pkg"}
