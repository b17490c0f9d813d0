"""Paths inside scenario files: ``extends: other.yaml`` and ``robot.packages``.

``extends`` puts a file over another file's values: a built-in scenario by its name
(``extends: justin``) or a file by its path relative to the extending file; the
other file may extend a third; a cycle is refused. ``robot.packages`` folders are relative to the
file that names them, as ``robot.model`` is.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from pathlib import Path

from wbimp_drake.common.errors import ConfigError
from wbimp_drake.scenario.schema import PlatformScenario, Scenario


def extends_path(path: str | Path, target: str, built_in: Mapping[str, str | Path]) -> Path:
    """The file that ``extends: target`` names in the file ``path``: the built-in
    scenario of that name (``built_in``: name -> file), else a path relative to ``path``."""
    if str(target) in built_in:
        return Path(built_in[str(target)]).resolve()
    return (Path(path).resolve().parent / str(target)).resolve()


def extended_defaults(
        path: str | Path, data: dict,
        load: Callable[[Path, tuple[Path, ...]], Scenario | PlatformScenario],
        chain: tuple[Path, ...] = (), built_in: Mapping[str, str | Path] | None = None,
) -> Scenario | PlatformScenario | None:
    """The Scenario that the file ``path`` (read as ``data``) extends, or None.

    Args:
        load: ``load(path, chain)`` loads a scenario file and follows its own
            ``extends``; ``chain`` holds the files already on the way here.
        built_in: the built-in scenarios' files by name.
    """
    target = data.get("extends")
    if not target:
        return None
    here = Path(path).resolve()
    other = extends_path(here, target, built_in or {})
    chain = tuple(chain) + (here,)
    if other in chain:
        cycle = " -> ".join(p.name for p in chain + (other,))
        raise ConfigError(f"{path}: extends: {target!r} makes a cycle ({cycle})")
    if not other.is_file():
        raise ConfigError(f"{path}: extends: no such file {str(other)!r}")
    return load(other, chain)


def resolve_package_paths(scenario: Scenario, data: dict, path: str | Path) -> None:
    """Makes the relative ``robot.packages`` folders that the file names absolute."""
    named = (data.get("robot") or {}).get("packages") or {}
    folder = Path(path).absolute().parent
    for name in named:
        value = Path(scenario.robot.packages[name]).expanduser()
        if not value.is_absolute():
            scenario.robot.packages[name] = str((folder / value).resolve())
