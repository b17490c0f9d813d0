"""wbimp_drake.common.jit: one numpy source, a Python path and a compiled float path."""

import typing

import numba
import numpy as np
import pytest
from numpy.testing import assert_allclose
from pydrake.autodiffutils import ExtractGradient, InitializeAutoDiff

from wbimp_drake.common import jit
from wbimp_drake.common.jit import FloatKernel, jitable
from wbimp_drake.common.scalars import float_values, inverse, saturate


@jitable
def _solve_and_clip(matrix, vector, limit):
    return saturate(inverse(matrix) @ vector, limit)


def _kernel_body(matrix, vector, limit):
    return float_values(_solve_and_clip(matrix, vector, limit))


KERNEL = FloatKernel(_kernel_body)

MATRIX = np.array([[2.0, 1.0], [1.0, 3.0]])
VECTOR = np.array([3.0, 5.0])  # solution (0.8, 1.4)
LIMIT = np.array([1.0, 1.0])


def test_the_python_path_is_the_function_itself():
    assert KERNEL(False) is _kernel_body
    assert_allclose(KERNEL(False)(MATRIX, VECTOR, LIMIT), [0.8, 1.0], rtol=0, atol=1e-15)


def test_the_compiled_path_agrees_with_the_python_one():
    compiled = KERNEL(True)
    if jit.COMPILED:
        assert compiled is KERNEL.compiled() and compiled is not _kernel_body
    else:
        assert compiled is _kernel_body
    result = compiled(MATRIX, VECTOR, LIMIT)
    assert result.flags.c_contiguous
    assert_allclose(result, KERNEL(False)(MATRIX, VECTOR, LIMIT), rtol=0, atol=1e-14)


def test_the_python_path_carries_autodiff():
    vector = InitializeAutoDiff(VECTOR)[:, 0]
    result = _solve_and_clip(MATRIX, vector, np.array([5.0, 5.0]))
    assert_allclose(float_values(result), [0.8, 1.4], rtol=0, atol=1e-15)
    assert_allclose(ExtractGradient(result), np.linalg.inv(MATRIX), rtol=0, atol=1e-15)


class _Settings(typing.NamedTuple):
    matrix: np.ndarray
    limit: np.ndarray
    name: str


def _named_body(settings, vector):
    return float_values(_solve_and_clip(settings.matrix, vector, settings.limit))


NAMED_KERNEL = FloatKernel(_named_body)


# The strided call is slower compiled; that is the point of passing it.
@pytest.mark.filterwarnings("ignore::numba.NumbaPerformanceWarning")
def test_a_named_tuple_argument_is_typed_once_per_layout(monkeypatch):
    compiled = NAMED_KERNEL.compiled()
    settings = _Settings(MATRIX, LIMIT, "arm")
    first = compiled(settings, VECTOR)
    typings = []
    original = compiled.dispatcher.typeof_pyval
    monkeypatch.setattr(compiled.dispatcher, "typeof_pyval",
                        lambda value: typings.append(value) or original(value))
    for vector in (VECTOR, VECTOR + 1.0, np.array([0.5, -2.0])):
        assert_allclose(compiled(settings, vector), _named_body(settings, vector), rtol=0, atol=1e-15)
    assert typings == []  # every call went straight to the compiled overload
    assert_allclose(first, [0.8, 1.0], rtol=0, atol=1e-15)
    # Another layout (a strided array, a read-only matrix) goes through numba's dispatch,
    # which compiles for it, instead of a wrong entry point.
    strided = np.array([3.0, 0.0, 5.0])[::2]
    assert not strided.flags.c_contiguous
    assert_allclose(compiled(settings, strided), [0.8, 1.0], rtol=0, atol=1e-15)
    readonly = MATRIX.copy()
    readonly.flags.writeable = False
    assert_allclose(compiled(_Settings(readonly, LIMIT, "arm"), VECTOR), [0.8, 1.0], rtol=0, atol=1e-15)
    assert len(compiled.dispatcher.overloads) == 3


def test_settings_with_a_string_array_go_straight_to_the_compiled_overload(monkeypatch):
    # As the collision task's capsule body names: numba has no fingerprint for them.
    compiled = NAMED_KERNEL.compiled()
    settings = _Settings(MATRIX, LIMIT, np.array(["torso", "arm"], dtype="<U16"))
    compiled(settings, VECTOR)
    typings = []
    original = compiled.dispatcher.typeof_pyval
    monkeypatch.setattr(compiled.dispatcher, "typeof_pyval",
                        lambda value: typings.append(value) or original(value))
    for vector in (VECTOR, VECTOR + 1.0):
        assert_allclose(compiled(settings, vector), _named_body(settings, vector), rtol=0, atol=1e-15)
    assert typings == []
    assert compiled.entry_point(settings, VECTOR) is not None


def test_the_layout_key_tells_apart_what_numba_types_apart():
    layout = jit.argument_layout
    array = np.zeros(3)
    assert layout(array) == layout(np.ones(3))
    assert layout(array) != layout(np.zeros(3, dtype=np.int64))
    assert layout(array) != layout(np.zeros((3, 1)))
    assert layout(array) != layout(np.zeros(6)[::2])
    assert layout(np.zeros((3, 3))) != layout(np.zeros((3, 3)).T)
    readonly = np.zeros(3)
    readonly.flags.writeable = False
    assert layout(array) != layout(readonly)
    assert layout(_Settings(MATRIX, LIMIT, "a")) != layout((MATRIX, LIMIT, "a"))
    assert layout(_Settings(MATRIX, LIMIT, "a")) != layout(_Other(MATRIX, LIMIT, "a"))
    assert layout((_Settings(MATRIX, LIMIT, "a"), 1.0)) != layout((_Settings(MATRIX, LIMIT, "a"), 1))
    assert layout(1.0) != layout(1)
    assert layout(True) != layout(1)
    assert layout({}) is None and layout((1.0, object())) is None
    assert layout(np.zeros(2, dtype=object)) is None
    names = np.array(["a", "b"], dtype="<U8")
    assert layout(names) == layout(np.array(["c"], dtype="<U8"))
    assert layout(names) != layout(np.array(["a", "b"], dtype="<U16"))
    assert layout(names) is not None and layout(names) != layout("a")


class _Other(typing.NamedTuple):  # _Settings' fields under another name
    matrix: np.ndarray
    limit: np.ndarray
    name: str


def test_kernels_compile_at_the_package_level_and_numba_opt_wins(monkeypatch):
    default = numba.config.OPT
    monkeypatch.delenv("NUMBA_OPT", raising=False)
    with jit.kernel_opt_level():
        assert int(numba.config.OPT) == jit.KERNEL_OPT_LEVEL
    assert numba.config.OPT is default
    monkeypatch.setenv("NUMBA_OPT", "3")
    with jit.kernel_opt_level():
        assert numba.config.OPT is default


def _level_seen_by_compile(matrix):
    return matrix.sum()


def test_a_kernel_compiles_each_signature_at_the_kernel_level(monkeypatch):
    monkeypatch.delenv("NUMBA_OPT", raising=False)
    levels = []
    compile_signature = numba.core.registry.CPUDispatcher.compile

    def spy(dispatcher, signature):
        levels.append(int(numba.config.OPT))
        return compile_signature(dispatcher, signature)

    monkeypatch.setattr(numba.core.registry.CPUDispatcher, "compile", spy)
    default = numba.config.OPT
    compiled = jit.kernel(_level_seen_by_compile)
    assert compiled(np.ones(3)) == 3.0 and compiled(np.ones((2, 2))) == 4.0
    # Both signatures, and what numba compiles for them on an empty cache (np.sum's).
    assert len(levels) >= 2 and set(levels) == {jit.KERNEL_OPT_LEVEL}
    assert numba.config.OPT is default
