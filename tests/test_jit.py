"""wbimp_drake.common.jit: one numpy source, a Python path and a compiled float path."""

import numpy as np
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
