"""wbimp_drake.scenario.overrides: ``--set key.path=value`` over a loaded scenario."""

import pytest

from wbimp_drake.common.errors import ConfigError
from wbimp_drake.scenario.overrides import apply_overrides, parse_assignments
from wbimp_drake.scenario.schema import Scenario


def test_parse_assignments_nests_dotted_keys_with_yaml_values():
    data = parse_assignments(["a.b=1.5", "a.c=[1, 2]", "d=text", "e.f.g=true"])
    assert data == {"a": {"b": 1.5, "c": [1, 2]}, "d": "text", "e": {"f": {"g": True}}}
    assert parse_assignments([]) == {}


@pytest.mark.parametrize(
    "assignment, message",
    [
        ("novalue", r"^--set must be key=value, got 'novalue'$"),
        ("=3", r"^--set must be key=value, got '=3'$"),
        ("a=[1, 2", r"^--set a: not a YAML value: '\[1, 2'$"),
    ],
)
def test_bad_assignments(assignment, message):
    with pytest.raises(ConfigError, match=message):
        parse_assignments([assignment])


def test_a_key_below_a_value_is_refused():
    with pytest.raises(ConfigError, match=r"^--set a.b: 'a' is already set to a value$"):
        parse_assignments(["a=1", "a.b=2"])


def test_apply_overrides_changes_only_the_named_fields():
    scenario = Scenario()
    updated = apply_overrides(scenario, ["polemap.m_adm.n=5", "impedance.stiffness=[3.0]"])
    assert updated.polemap.m_adm.n == 5
    assert list(updated.impedance.stiffness) == [3.0]
    assert updated.polemap.d_adm.n == scenario.polemap.d_adm.n
    assert apply_overrides(scenario, []) is scenario


def test_apply_overrides_names_unknown_keys_wrong_types_and_bad_values():
    with pytest.raises(ConfigError, match=r"^unknown scenario key 'polemap.nope'"):
        apply_overrides(Scenario(), ["polemap.nope=1"])
    with pytest.raises(ConfigError, match=r"^--set: a value has the wrong type"):
        apply_overrides(Scenario(), ["polemap.m_adm.n=abc"])
    with pytest.raises(ConfigError, match=r"^polemap.m_adm.lo must be a finite number > 0"):
        apply_overrides(Scenario(), ["polemap.m_adm.lo=-1"])
