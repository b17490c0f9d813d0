"""Meshes the Meshcat recording can show: STL visuals converted to OBJ, cached.

Drake's Meshcat shows OBJ and glTF meshes but nothing for STL, the format of most
ROS description packages. ``viewable_mesh`` converts an STL file once with
trimesh and keeps the OBJ in a cache folder, one per source folder (so per model
package), keyed by the source file's size and modification time.
"""

import hashlib
import os
from pathlib import Path

from wbimp_drake.common.errors import ConfigError

CONVERTED_SUFFIXES = (".stl",)


def cache_root() -> Path:
    """$WBIMP_MESH_CACHE, else $XDG_CACHE_HOME/wbimp-drake/meshes (~/.cache by default)."""
    if os.environ.get("WBIMP_MESH_CACHE"):
        return Path(os.environ["WBIMP_MESH_CACHE"])
    base = os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache"
    return Path(base) / "wbimp-drake" / "meshes"


def cached_path(source: str | os.PathLike) -> Path:
    """Where the OBJ copy of ``source`` lives (whether or not it exists yet)."""
    source = Path(source).resolve()
    stat = source.stat()
    folder = hashlib.sha1(str(source.parent).encode()).hexdigest()[:16]
    stamp = f"{stat.st_size}-{int(stat.st_mtime)}"
    return cache_root() / folder / f"{source.stem}-{stamp}.obj"


def viewable_mesh(source: str | os.PathLike) -> str | None:
    """The path (a str) of an OBJ copy of ``source`` if Meshcat cannot show it, else None.

    Converts on first use; a missing source is left for the parser to report.
    """
    source = Path(source)
    if source.suffix.lower() not in CONVERTED_SUFFIXES or not source.is_file():
        return None
    target = cached_path(source)
    if target.is_file():
        return str(target)
    try:
        import trimesh  # optional: pip install wbimp-drake[robots]
    except ImportError:
        return None  # the recording then lacks this mesh, as Drake's Meshcat warns

    try:
        mesh = trimesh.load_mesh(str(source), file_type=source.suffix.lower()[1:])
    except (ValueError, OSError) as error:
        raise ConfigError(f"robot.model: cannot read the mesh {str(source)!r}: {error}") from None
    target.parent.mkdir(parents=True, exist_ok=True)
    temporary = target.with_suffix(f".{os.getpid()}.tmp")
    temporary.write_text(trimesh.exchange.obj.export_obj(mesh, include_texture=False))
    temporary.replace(target)
    return str(target)
