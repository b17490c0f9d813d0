"""Reading scenario files: built-in scenarios, typed YAML loading with named errors,
the resolved scenario written next to a run's outputs.

A file with ``study: platform`` loads into PlatformScenario, any other into
Scenario. An empty file is an empty mapping (all defaults). A relative
``robot.model`` path is resolved against the directory of the file that names it.
"""

import copy
import dataclasses
import typing
from importlib import resources
from pathlib import Path

import yaml

from pydrake.common.yaml import yaml_dump_typed, yaml_load, yaml_load_typed

from wbimp_drake.common.errors import ConfigError
from wbimp_drake.scenario.extends import extended_defaults, resolve_package_paths
from wbimp_drake.scenario.schema import PlatformScenario, Scenario

T = typing.TypeVar("T")

# Built-in scenarios (files in diagrams/), by the names --model and ``extends:`` take.
PRESETS = {
    "linear3dof": "fig4_linear3dof.yaml",
    "justin": "justin.yaml",
}


def preset(name: str, field: str = "--model") -> Scenario:
    """The built-in scenario of a model name (``--model``, or ``extends: NAME``).

    Parameters
    ----------
    name : str
        One of ``PRESETS``: ``"linear3dof"`` (the 3-DOF robot of Fig. 3) or
        ``"justin"`` (Rollin' Justin with Table 3's gains).
    field : str
        What the name was given as, for the error message.

    Returns
    -------
    Scenario
        The scenario of ``diagrams/<file>``, validated.

    Examples
    --------
    >>> from wbimp_drake import preset
    >>> scenario = preset("linear3dof")
    >>> scenario.impedance.stiffness, scenario.platform.kind
    ([1.0], 'ideal')
    >>> preset("r2d2")
    Traceback (most recent call last):
    ...
    wbimp_drake.common.errors.ConfigError: --model must be one of justin, linear3dof, got 'r2d2'
    """
    if name not in PRESETS:
        raise ConfigError(f"{field} must be one of {', '.join(sorted(PRESETS))}, got {name!r}")
    return load_scenario(shipped_scenario(PRESETS[name]), defaults=Scenario())


def built_in_scenarios() -> dict[str, Path]:
    """The file of each built-in scenario, by the name ``extends:`` takes."""
    return {name: shipped_scenario(filename) for name, filename in PRESETS.items()}


def shipped_scenario(filename: str) -> Path:
    """Path of a scenario file in the installed diagrams/ directory."""
    return Path(str(resources.files("wbimp_drake.diagrams") / filename))


def check_keys(data: object, schema: type, path: str, what: str = "scenario") -> None:
    """Names the first key of ``data`` that ``schema`` does not have, with its path."""
    if not isinstance(data, dict):
        raise ConfigError(f"{path or what} must be a mapping, got {data!r}")
    hints = typing.get_type_hints(schema)
    for key, value in data.items():
        where = f"{path}.{key}" if path else str(key)
        if key not in hints:
            known = ", ".join(f.name for f in dataclasses.fields(schema))
            raise ConfigError(f"unknown {what} key {where!r} (known: {known})")
        if dataclasses.is_dataclass(hints[key]):
            check_keys(value, hints[key], where, what)


def read_yaml_mapping(path: str | Path, what: str = "scenario") -> dict:
    """The mapping in a YAML file ({} for an empty file); any problem is a ConfigError."""
    path = Path(path)
    if not path.is_file():
        raise ConfigError(f"{what} file not found: {str(path)!r}")
    try:
        data = yaml_load(filename=str(path))
    except (RuntimeError, yaml.YAMLError) as error:
        raise ConfigError(f"{path}: not valid YAML: {' '.join(str(error).split())}") from None
    data = {} if data is None else data
    if not isinstance(data, dict):
        raise ConfigError(f"{path}: a {what} file must be a mapping, got {data!r}")
    return data


def load_typed_yaml(path: str | Path, schema: type[T], *, defaults: T | None = None,
                    what: str = "scenario") -> tuple[dict, T]:
    """Reads a YAML file into the dataclass ``schema``; any problem is a ConfigError.

    Returns (the raw mapping, the typed object over ``defaults``); unknown keys are
    named with their dotted path. An empty file gives the defaults.
    """
    data = read_yaml_mapping(path, what)
    check_keys(data, schema, "", what)
    if not data:
        return data, copy.deepcopy(defaults) if defaults is not None else schema()
    try:
        typed = yaml_load_typed(schema=schema, filename=str(path), defaults=defaults)
    except (RuntimeError, ValueError, TypeError, AssertionError) as error:
        message = str(error).splitlines()[0] if str(error) else type(error).__name__
        raise ConfigError(f"{path}: a value has the wrong type: {message}") from None
    return data, typed


def load_scenario(path: str | Path | None = None, *, defaults: Scenario | None = None,
                  _chain: tuple = ()) -> Scenario | PlatformScenario:
    """Loads a scenario file over ``defaults``.

    With no defaults given, the file's ``extends:`` (if any) names them, else the
    dataclass defaults apply. A ``study: platform`` file loads into a
    PlatformScenario (``defaults`` do not apply to it).

    Parameters
    ----------
    path : str or Path, optional
        The scenario file; None gives the defaults.
    defaults : Scenario, optional
        The values the file's fields override (its ``extends:`` is then not read).

    Returns
    -------
    Scenario or PlatformScenario
        The resolved scenario, validated.

    Examples
    --------
    >>> from wbimp_drake import load_scenario
    >>> from wbimp_drake.scenario.loading import shipped_scenario
    >>> e3 = load_scenario(shipped_scenario("justin_e3.yaml"))  # extends: justin.yaml
    >>> e3.admittance.mass, e3.extends
    ([3.0, 3.0, 1.0], '')
    """
    base = defaults if defaults is not None else Scenario()
    if path is None:
        return base.validate()
    data = read_yaml_mapping(path)
    if "preset" in data:
        raise ConfigError(f"{path}: preset: is replaced by extends: (write extends: "
                          f"{data['preset']})")
    if data.get("study") == "platform":
        _, scenario = load_typed_yaml(path, PlatformScenario, defaults=PlatformScenario())
        return scenario.validate()
    data, scenario = load_typed_yaml(path, Scenario, defaults=base)
    extended = None if defaults is not None else extended_defaults(
        path, data, lambda other, chain: load_scenario(other, _chain=chain), _chain,
        built_in=built_in_scenarios(),
    )
    if extended is not None:
        _, scenario = load_typed_yaml(path, Scenario, defaults=extended)
        scenario.extends = ""  # resolved: the file's path means nothing next to a run's outputs
    _resolve_model_path(scenario, data, path)
    resolve_package_paths(scenario, data, path)
    return scenario.validate()


def _resolve_model_path(scenario, data, path):
    """A relative robot.model that the file names is relative to the file."""
    if "model" not in (data.get("robot") or {}):
        return
    model = scenario.robot.model
    if "://" in model or Path(model).expanduser().is_absolute():
        return
    scenario.robot.model = str((Path(path).absolute().parent / model).resolve())


def dump_scenario(scenario: Scenario | PlatformScenario, path: str | Path) -> None:
    """Writes the resolved scenario next to a run's outputs."""
    Path(path).write_text(yaml_dump_typed(scenario))
