"""common/jit_cache.py: when the compiled path counts as ready, the stamp's key, and one
warm-up at a time.

Each test has a process state and a stamp directory of its own and the default
(background) mode; the warm-up here is a stand-in that only sleeps, holding the lock:
tests/test_warm_up.py runs the real one.
"""

import ast
import fcntl
import importlib
import importlib.util
import json
import logging
import os
import subprocess
import sys
import time
from pathlib import Path

import pytest

from wbimp_drake.common import jit, jit_cache

PACKAGE = Path(jit_cache.__file__).resolve().parents[1]

# A warm-up that compiles nothing: it writes its session id and mode, then sleeps.
SLEEPER = ("import os, sys, time; print(os.getsid(0), os.environ['WBIMP_NUMBA_BACKGROUND'], "
           "flush=True); time.sleep(60)")


@pytest.fixture
def cache(tmp_path, monkeypatch):
    """The background mode, a fresh process state and the stamp in tmp_path."""
    monkeypatch.setattr(jit_cache, "_PROCESS", jit_cache._ProcessState())
    monkeypatch.setattr(jit_cache, "cache_directory", lambda: tmp_path)
    monkeypatch.setattr(jit, "COMPILED", True)
    monkeypatch.setenv(jit_cache.BACKGROUND_VARIABLE, "1")
    monkeypatch.setattr(jit_cache, "warm_up_command", lambda: [sys.executable, "-c", SLEEPER])
    yield tmp_path
    warm_up = jit_cache._PROCESS.warm_up
    if warm_up is not None:  # the sleeper this test started
        warm_up.kill()
        warm_up.wait()


def stamp(key, ok=True):
    jit_cache.stamp_path().write_text(json.dumps({"key": key, "ok": ok}))


def test_the_foreground_the_numpy_mode_and_no_cache_never_wait(cache, monkeypatch):
    monkeypatch.setenv(jit_cache.BACKGROUND_VARIABLE, "0")
    assert jit_cache.compiled_path_ready(start=True)
    monkeypatch.setenv(jit_cache.BACKGROUND_VARIABLE, "1")
    monkeypatch.setattr(jit, "COMPILED", False)  # WBIMP_NUMBA=0: the law in numpy
    assert jit_cache.compiled_path_ready(start=True)
    monkeypatch.setattr(jit, "COMPILED", True)
    monkeypatch.setattr(jit_cache, "cache_directory", lambda: None)  # numba cannot cache
    assert jit_cache.compiled_path_ready(start=True)
    assert jit_cache._PROCESS.warm_up is None and list(cache.iterdir()) == []


def test_a_stamp_of_todays_key_is_trusted_and_then_stays(cache):
    assert not jit_cache.compiled_path_ready()
    stamp(jit_cache.cache_key())
    assert jit_cache.compiled_path_ready()
    jit_cache.stamp_path().unlink()  # what this process loaded stays loaded
    assert jit_cache.compiled_path_ready()


def test_a_stamp_of_another_key_is_stale(cache, monkeypatch):
    source = cache / "kernels.py"
    source.write_text("x = 1\n")
    monkeypatch.setattr(jit_cache, "kernel_sources", lambda: (str(source),))
    key = jit_cache.cache_key()
    stamp({**key, "numba": "0.1.0"})
    assert not jit_cache.compiled_path_ready()
    stamp(key)
    os.utime(source, ns=(0, os.stat(source).st_mtime_ns + 1))  # the source was edited
    assert not jit_cache.compiled_path_ready()
    source.write_text("x = 1\n")
    assert jit_cache.cache_key() != key
    assert jit_cache._PROCESS.warm_up is None  # only asked, not started


def test_the_key_holds_what_numba_keys_on():
    key = jit_cache.cache_key()
    assert key["python"] == sys.version and key["numba"] == jit_cache.numba.__version__
    paths = [path for path, _, _ in key["sources"]]
    assert paths == [str(Path(p)) for p in jit_cache.kernel_sources()]
    assert all(Path(path).is_file() for path in paths)
    assert json.loads(json.dumps(key)) == key  # a stamp read back compares equal


def test_a_failed_warm_up_is_not_started_again(cache, monkeypatch, caplog):
    stamp(jit_cache.cache_key(), ok=False)
    monkeypatch.setattr(jit_cache, "start_warm_up", lambda: pytest.fail("started again"))
    with caplog.at_level(logging.WARNING, logger=jit_cache.__name__):
        assert not jit_cache.compiled_path_ready(start=True)
        assert not jit_cache.compiled_path_ready(start=True)
    assert len(caplog.records) == 1
    assert "warm-up of the fast path failed" in caplog.text and "Drake loop" in caplog.text


def _first_line(path, timeout=30.0):
    deadline = time.monotonic() + timeout
    while not path.read_text().endswith("\n"):
        assert time.monotonic() < deadline, f"nothing in {path} after {timeout} s"
        time.sleep(0.05)
    return path.read_text().splitlines()[0]


def test_one_warm_up_at_a_time_and_the_user_is_told_once(cache, caplog):
    with caplog.at_level(logging.WARNING, logger=jit_cache.__name__):
        assert not jit_cache.compiled_path_ready(start=True)
        first = jit_cache._PROCESS.warm_up
        assert first is not None
        assert not jit_cache.start_warm_up()  # the lock is the sleeper's
        assert not jit_cache.compiled_path_ready(start=True)
    assert len(caplog.records) == 1 and "compiling the fast path in the background" in caplog.text
    with open(jit_cache.stamp_path("lock")) as lock, pytest.raises(BlockingIOError):
        fcntl.flock(lock, fcntl.LOCK_EX | fcntl.LOCK_NB)  # another process finds it taken
    # Its own session (it outlives a short command), told to compile in its foreground.
    session, mode = _first_line(jit_cache.stamp_path("log")).split()
    first.kill()
    first.wait()
    assert int(session) == first.pid != os.getsid(0) and mode == "0"
    assert jit_cache.start_warm_up()  # once it is gone, the lock is free again
    assert jit_cache._PROCESS.warm_up is not first


def test_the_stamp_sits_where_numba_caches(tmp_path):
    code = "from wbimp_drake.common import jit_cache; print(jit_cache.stamp_path())"
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path))
    path = Path(subprocess.run([sys.executable, "-c", code], env=env, capture_output=True,
                               text=True, check=True).stdout.strip())
    assert path.parent.parent == tmp_path and sys.implementation.cache_tag in path.name


KERNEL_DECORATORS = {"njit", "jit", "jitable", "register_jitable", "overload"}


def _name(node):
    node = node.func if isinstance(node, ast.Call) else node
    return node.attr if isinstance(node, ast.Attribute) else getattr(node, "id", None)


def _is_typing(decorator):
    """``typing.overload`` (a type checker's, not numba's)."""
    decorator = decorator.func if isinstance(decorator, ast.Call) else decorator
    return isinstance(decorator, ast.Attribute) and getattr(decorator.value, "id", None) == "typing"


def _compiled_modules():
    """The modules with code numba compiles: decorated functions, and the sources of
    the functions passed to register_jitable."""
    found = set()
    for path in PACKAGE.rglob("*.py"):
        module = ".".join(path.relative_to(PACKAGE.parent).with_suffix("").parts)
        tree = ast.parse(path.read_text())
        imported = {alias.asname or alias.name: node.module for node in ast.walk(tree)
                    if isinstance(node, ast.ImportFrom) for alias in node.names}
        for node in ast.walk(tree):
            if isinstance(node, ast.FunctionDef) and any(
                    _name(d) in KERNEL_DECORATORS and not _is_typing(d) for d in node.decorator_list):
                found.add(module)
            if isinstance(node, ast.Call) and _name(node) == "register_jitable" and node.args:
                found.add(imported.get(_name(node.args[0]), module))
    return found


def test_the_key_covers_every_module_numba_compiles():
    compiled = _compiled_modules()
    assert {"wbimp_drake.control.impedance_numerics", "wbimp_drake.platforms.lag"} <= compiled
    for module in compiled:  # each registers itself, or is registered by its compiler
        importlib.import_module(module)
    sources = {str(Path(importlib.util.find_spec(m).origin).resolve()) for m in compiled}
    assert sources <= set(jit_cache.kernel_sources())


def test_a_stamp_that_misses_a_loaded_kernel_source_is_stale(cache, monkeypatch):
    key = jit_cache.cache_key()
    stamp(key)
    extra = cache / "more_kernels.py"
    extra.write_text("x = 1\n")
    monkeypatch.setattr(jit_cache, "_COMPILED_SOURCES", set(jit_cache._COMPILED_SOURCES))
    jit_cache.compiled_from(str(extra))  # a kernel module the warm-up did not compile
    assert not jit_cache.compiled_path_ready()
    gone = {**jit_cache.cache_key(), "sources": [[str(cache / "gone.py"), 0, 0]]}
    assert not jit_cache._trusted(gone)  # a listed source that is gone
    stamp(jit_cache.cache_key())
    assert jit_cache.compiled_path_ready()
