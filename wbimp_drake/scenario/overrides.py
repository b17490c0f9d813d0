"""``--set key.path=value`` overrides (values in YAML) on top of a loaded scenario.

A value is one line of YAML (a newline would let it write other keys), and the key
that chooses which files a scenario loads (``extends``) is refused: the scenario is
resolved before the overrides apply.
"""

import yaml

from pydrake.common.yaml import yaml_dump, yaml_load, yaml_load_typed

from wbimp_drake.common.errors import ConfigError
from wbimp_drake.scenario.loading import check_keys
from wbimp_drake.scenario.schema import PlatformScenario, Scenario

# Read when the scenario file loads, before any override; --set cannot change them.
LOADING_KEYS = ("extends",)


def parse_assignments(assignments: list[str], flag: str = "--set") -> dict:
    """The nested mapping of ``key.path=value`` assignments."""
    data = {}
    for assignment in assignments:
        key, sep, text = assignment.partition("=")
        if not sep or not key:
            raise ConfigError(f"{flag} must be key=value, got {assignment!r}")
        if "\n" in text or "\r" in text:
            raise ConfigError(f"{flag} {key}: a value must be one line, got {text!r}")
        if key in LOADING_KEYS:
            raise ConfigError(f"{flag} {key}: {key} is read when the scenario file loads and "
                              f"cannot be overridden; write {key}: in the file")
        try:
            value = yaml_load(data=f"value: {text}")["value"]
        except (RuntimeError, yaml.YAMLError):
            raise ConfigError(f"{flag} {key}: not a YAML value: {text!r}") from None
        node = data
        parts = key.split(".")
        for part in parts[:-1]:
            node = node.setdefault(part, {})
            if not isinstance(node, dict):
                raise ConfigError(f"{flag} {key}: {part!r} is already set to a value")
        node[parts[-1]] = value
    return data


def apply_overrides(scenario: Scenario | PlatformScenario,
                    assignments: list[str]) -> Scenario | PlatformScenario:
    """Applies ``key.path=value`` assignments (as ``--set`` takes them) on top of a
    scenario and validates the result.

    Parameters
    ----------
    scenario : Scenario or PlatformScenario
        The scenario; it is not changed.
    assignments : list of str
        ``key.path=value`` each, the value one line of YAML.

    Returns
    -------
    Scenario or PlatformScenario
        A new scenario of the same schema, validated (``scenario`` itself when
        there is nothing to apply).

    Examples
    --------
    >>> from wbimp_drake import Scenario, apply_overrides
    >>> lag = apply_overrides(Scenario(), ["platform.kind=lag", "platform.lag.bandwidth=5"])
    >>> lag.platform.describe()
    'lag platform (5 rad/s)'
    >>> apply_overrides(Scenario(), ["admittance.mas=[1.0]"])
    Traceback (most recent call last):
    ...
    wbimp_drake.common.errors.ConfigError: unknown scenario key 'admittance.mas' (known: ...)
    """
    data = parse_assignments(assignments)
    if not data:
        return scenario
    schema = type(scenario)
    check_keys(data, schema, "")
    try:
        updated = yaml_load_typed(schema=schema, data=yaml_dump(data), defaults=scenario)
    except (RuntimeError, ValueError, TypeError, AssertionError) as error:
        raise ConfigError(f"--set: a value has the wrong type: {str(error).splitlines()[0]}") from None
    return updated.validate()
