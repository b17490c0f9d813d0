"""The sweep file: a base scenario and a list of variants, loaded and checked."""

import dataclasses
from pathlib import Path

from wbimp_drake.common.errors import ConfigError

# pydrake is imported where it is used: the CLI imports the sweep package to run a
# command, and `wbimp --help` should not load it.


@dataclasses.dataclass
class SweepConfig:
    """A list of scenario variants to map.

    Attributes:
        description: what the sweep studies (free text).
        scenario: the base scenario file, relative to the sweep file's directory
            (absolute once loaded; relative to the working directory for a
            SweepConfig made in code); empty for the built-in ``model``. A
            scenario file names its own base (``extends:``), so ``model`` and
            ``scenario`` exclude each other in a sweep file.
        model: the built-in scenario the base is when ``scenario`` is empty.
        overrides: ``key.path=value`` assignments applied to the base before each
            variant's own (a coarser grid for every variant, say).
        variants: one list of ``key.path=value`` overrides per variant; an empty
            list is the base scenario itself.
        labels: a name per variant (default ``variant_<i>``).
        exact: calls Linearize at every grid point (slow; see ``wbimp polemap --exact``).
    """

    description: str = ""
    scenario: str = ""
    model: str = "linear3dof"
    overrides: list[str] = dataclasses.field(default_factory=list)
    variants: list[list[str]] = dataclasses.field(default_factory=lambda: [[]])
    labels: list[str] = dataclasses.field(default_factory=list)
    exact: bool = False

    def validate(self) -> "SweepConfig":
        from wbimp_drake.scenario.loading import PRESETS

        if not self.scenario and self.model not in PRESETS:
            raise ConfigError(
                f"model must be one of {', '.join(sorted(PRESETS))}, got {self.model!r}"
            )
        if not self.variants:
            raise ConfigError("variants must list at least one variant ([] is the base scenario)")
        if self.labels and len(self.labels) != len(self.variants):
            raise ConfigError(
                f"labels: {len(self.labels)} labels for {len(self.variants)} variants"
            )
        for label in self.labels:
            if not label.strip():
                raise ConfigError(f"labels: a label must not be empty, got {label!r}")
        if len(set(self.labels)) != len(self.labels):
            duplicate = next(label for label in self.labels if self.labels.count(label) > 1)
            raise ConfigError(f"labels: {duplicate!r} names more than one variant")
        for where, assignments in self._assignment_lists():
            for assignment in assignments:
                key, sep, _ = assignment.partition("=")
                if not sep or not key:
                    raise ConfigError(
                        f"{where}: each entry must be key.path=value, got {assignment!r}"
                    )
        return self

    def variant_labels(self) -> list[str]:
        return list(self.labels) or [f"variant_{i}" for i in range(len(self.variants))]

    def _assignment_lists(self):
        labels = self.variant_labels() if len(self.labels) in (0, len(self.variants)) else []
        named = [
            f"variant {labels[i]!r} (variants[{i}])" if labels else f"variants[{i}]"
            for i in range(len(self.variants))
        ]
        return [("overrides", self.overrides)] + list(zip(named, self.variants))


def load_sweep_config(path: str | Path) -> SweepConfig:
    """Loads and validates a sweep file; ``scenario`` becomes an absolute path."""
    from wbimp_drake.scenario.loading import load_typed_yaml

    path = Path(path)
    try:
        data, config = load_typed_yaml(path, SweepConfig, defaults=SweepConfig(), what="sweep")
    except ConfigError as error:
        # The typed loader's word for a list of the wrong shape is cryptic; say which.
        raise ConfigError(_list_problem(_raw_data(path)) or str(error)) from None
    problem = _list_problem(data)
    if problem:
        raise ConfigError(problem)
    if "model" in data and data.get("scenario"):
        raise ConfigError(
            f"model: {data['model']!r} and scenario: {data['scenario']!r} exclude each other: "
            "the scenario file names its own base (extends:); keep one of the two"
        )
    if config.scenario:
        config.scenario = str((path.parent / Path(config.scenario).expanduser()).resolve())
    return config.validate()


def _raw_data(path):
    from pydrake.common.yaml import yaml_load

    try:
        return yaml_load(filename=str(path))
    except Exception:  # load_typed_yaml has reported what is wrong with the file
        return None


def _list_problem(data):
    """What is wrong with the shape of overrides, variants or labels (None if nothing)."""
    if not isinstance(data, dict):
        return None
    for key in ("overrides", "labels"):
        problem = _strings_problem(key, data.get(key, []))
        if problem:
            return problem
    variants = data.get("variants", [[]])
    if not isinstance(variants, list):
        return f"variants must be a list of variants (each a list of overrides), got {variants!r}"
    labels = data.get("labels") or [f"variant_{i}" for i in range(len(variants))]
    for i, variant in enumerate(variants):
        name = f"variants[{i}]"
        if isinstance(labels, list) and len(labels) == len(variants):
            name = f"variant {labels[i]!r} ({name})"
        if isinstance(variant, str):
            return (f"{name}: a variant is a list of key.path=value overrides, got the string "
                    f"{variant!r}; write it as [{variant!r}]")
        problem = _strings_problem(name, variant)
        if problem:
            return problem
    return None


def _strings_problem(where, values):
    if not isinstance(values, list):
        return f"{where} must be a list of strings, got {values!r}"
    for value in values:
        if not isinstance(value, str):
            return f"{where}: each entry must be a string, got {value!r}"
    return None
