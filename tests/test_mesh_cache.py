"""wbimp_drake.output.mesh_cache: STL visuals converted to OBJ once, cached."""

import os

from wbimp_drake.output import mesh_cache

TRIANGLE_STL = """solid t
facet normal 0 0 1
 outer loop
  vertex 0 0 0
  vertex 1 0 0
  vertex 0 1 0
 endloop
endfacet
endsolid t
"""


def test_cache_root_from_the_environment(monkeypatch, tmp_path):
    monkeypatch.setenv("WBIMP_MESH_CACHE", str(tmp_path / "c"))
    assert mesh_cache.cache_root() == tmp_path / "c"
    monkeypatch.delenv("WBIMP_MESH_CACHE")
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "x"))
    assert mesh_cache.cache_root() == tmp_path / "x" / "wbimp-drake" / "meshes"


def test_stl_is_converted_once_and_keyed_by_size_and_time(monkeypatch, tmp_path):
    monkeypatch.setenv("WBIMP_MESH_CACHE", str(tmp_path / "cache"))
    source = tmp_path / "part.STL"
    source.write_text(TRIANGLE_STL)
    os.utime(source, (1000, 1000))
    expected = mesh_cache.cached_path(source)
    assert expected.name == f"part-{source.stat().st_size}-1000.obj"
    converted = mesh_cache.viewable_mesh(source)
    assert converted == str(expected)
    text = expected.read_text()
    assert text.count("\nv ") + text.startswith("v ") == 3 and "f " in text
    assert mesh_cache.viewable_mesh(source) == converted  # from the cache
    os.utime(source, (2000, 2000))
    assert mesh_cache.cached_path(source) != expected


def test_what_meshcat_shows_and_missing_files_are_left_alone(tmp_path):
    obj = tmp_path / "a.obj"
    obj.write_text("")
    assert mesh_cache.viewable_mesh(obj) is None
    assert mesh_cache.viewable_mesh(tmp_path / "missing.stl") is None

