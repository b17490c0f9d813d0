"""The float/AutoDiffXd scalar helpers of wbimp_drake.common.scalars."""

import numpy as np
from numpy.testing import assert_allclose
from pydrake.autodiffutils import AutoDiffXd, ExtractGradient, InitializeAutoDiff

from wbimp_drake.common.scalars import congruence, float_value, float_values, inverse, saturate, times_sparse


def test_float_value_of_both_scalar_types():
    assert float_value(AutoDiffXd(1.5, np.array([2.0]))) == 1.5
    assert float_value(np.float64(-3.0)) == -3.0
    assert isinstance(float_value(2), float)


def test_float_values_keeps_the_shape():
    values = InitializeAutoDiff(np.array([1.0, 2.0, 3.0, 4.0])).reshape(2, 2)
    assert_allclose(float_values(values), [[1.0, 2.0], [3.0, 4.0]], rtol=0, atol=0)
    floats = float_values([1, 2])
    assert floats.dtype == float
    assert_allclose(floats, [1.0, 2.0], rtol=0, atol=0)


def test_inverse_of_floats_and_of_autodiff():
    matrix = np.array([[2.0, 1.0], [1.0, 3.0]])
    assert_allclose(inverse(matrix) @ matrix, np.eye(2), rtol=0, atol=1e-15)
    x = InitializeAutoDiff(np.array([2.0]))[0, 0]
    # d/dx of [[x, 0], [0, 1]]^-1 is [[-1/x^2, 0], [0, 0]].
    inverse_ad = inverse(np.array([[x, AutoDiffXd(0.0)], [AutoDiffXd(0.0), AutoDiffXd(1.0)]]))
    assert_allclose(float_values(inverse_ad), [[0.5, 0.0], [0.0, 1.0]], rtol=0, atol=1e-15)
    assert_allclose(ExtractGradient(inverse_ad[0:1, 0])[0, 0], -0.25, rtol=0, atol=1e-15)


def test_saturate_like_clip_with_one_or_per_entry_limits():
    value = np.array([-3.0, 0.5, 4.0])
    assert_allclose(saturate(value, 1.0), np.clip(value, -1.0, 1.0), rtol=0, atol=0)
    assert_allclose(saturate(value, [2.0, 0.1, 5.0]), [-2.0, 0.1, 4.0], rtol=0, atol=0)


def test_saturate_keeps_derivatives_within_bounds_only():
    x = InitializeAutoDiff(np.array([0.5, 3.0]))[:, 0]
    out = saturate(x, 1.0)
    assert_allclose(float_values(out), [0.5, 1.0], rtol=0, atol=0)
    gradient = ExtractGradient(out)
    assert_allclose(gradient[0], [1.0, 0.0], rtol=0, atol=0)
    assert_allclose(gradient[1], [0.0, 0.0], rtol=0, atol=0)


def _autodiff_matrix(values, seed):
    """An AutoDiffXd matrix of ``values`` with random derivatives (3 per entry)."""
    rng = np.random.default_rng(seed)
    gradients = rng.normal(size=values.shape + (3,))
    return np.vectorize(lambda v, i: AutoDiffXd(v, gradients.reshape(-1, 3)[i]), otypes=[object])(
        values, np.arange(values.size).reshape(values.shape))


def _split(matrix):
    values = np.vectorize(lambda entry: entry.value(), otypes=[float])(matrix)
    derivatives = np.array([entry.derivatives() for entry in matrix.ravel()])
    return values, derivatives


def test_products_with_a_sparse_coupling_map_equal_the_dense_ones():
    rng = np.random.default_rng(3)
    # A coupling map as robot/couplings.py builds one: identity rows, one row coupled.
    S = np.zeros((6, 5))
    S[[0, 1, 2, 4, 5], [0, 1, 2, 3, 4]] = 1.0
    S[3, [1, 2]] = -1.0
    A, M = rng.normal(size=(4, 6)), rng.normal(size=(6, 6))
    M = M @ M.T
    np.testing.assert_array_equal(times_sparse(A, S), A @ S)
    np.testing.assert_array_equal(congruence(M, S), S.T @ M @ S)
    for sparse, dense in ((times_sparse(_autodiff_matrix(A, 1), S), _autodiff_matrix(A, 1) @ S),
                          (congruence(_autodiff_matrix(M, 2), S), S.T @ _autodiff_matrix(M, 2) @ S)):
        for ours, theirs in zip(_split(sparse), _split(dense)):
            np.testing.assert_allclose(ours, theirs, rtol=1e-14, atol=1e-14)
