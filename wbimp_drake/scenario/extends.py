"""Paths inside scenario files: ``extends: other.yaml`` and ``robot.packages``.

``extends`` puts a file over another file's values. The path is relative to the
extending file; the other file may extend a third (``preset:`` still names the
built-in ones); a cycle is refused. ``robot.packages`` folders are relative to the
file that names them, as ``robot.model`` is.
"""

from pathlib import Path

from wbimp_drake.common.errors import ConfigError


def extended_defaults(path, data, load, chain=()):
    """The Scenario that the file ``path`` (read as ``data``) extends, or None.

    Args:
        load: ``load(path, chain)`` loads a scenario file and follows its own
            ``extends``; ``chain`` holds the files already on the way here.
    """
    target = data.get("extends")
    if not target:
        return None
    if data.get("preset"):
        raise ConfigError(f"{path}: extends and preset cannot both be set (got {target!r} and {data['preset']!r})")
    here = Path(path).resolve()
    other = (here.parent / str(target)).resolve()
    chain = tuple(chain) + (here,)
    if other in chain:
        cycle = " -> ".join(p.name for p in chain + (other,))
        raise ConfigError(f"{path}: extends: {target!r} makes a cycle ({cycle})")
    if not other.is_file():
        raise ConfigError(f"{path}: extends: no such file {str(other)!r}")
    return load(other, chain)


def resolve_package_paths(scenario, data, path):
    """Makes the relative ``robot.packages`` folders that the file names absolute."""
    named = (data.get("robot") or {}).get("packages") or {}
    folder = Path(path).absolute().parent
    for name in named:
        value = Path(scenario.robot.packages[name]).expanduser()
        if not value.is_absolute():
            scenario.robot.packages[name] = str((folder / value).resolve())
