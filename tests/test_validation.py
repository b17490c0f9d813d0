"""The checks of user-given numbers in wbimp_drake.common.validation."""

import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

from wbimp_drake.common.errors import ConfigError
from wbimp_drake.common.validation import (
    require_count,
    require_finite_vector,
    require_nonnegative,
    require_nonnegative_vector,
    require_positive,
    require_positive_vector,
)


def test_vectors_come_back_as_flat_float_arrays():
    vector = require_finite_vector([[1, 2], [3, -4]], "a")
    assert vector.dtype == float
    assert_allclose(vector, [1.0, 2.0, 3.0, -4.0], rtol=0, atol=0)
    assert_allclose(require_positive_vector((0.5, 2), "b", size=2), [0.5, 2.0], rtol=0, atol=0)
    assert_allclose(require_nonnegative_vector([0, 1], "c"), [0.0, 1.0], rtol=0, atol=0)


@pytest.mark.parametrize(
    "check, value, message",
    [
        (require_finite_vector, [1, math.nan], r"^a\[1\] must be finite, got nan$"),
        (require_finite_vector, [math.inf], r"^a\[0\] must be finite, got inf$"),
        (require_finite_vector, ["x", 1], r"^a must be a list of numbers, got \['x', 1\]$"),
        (require_positive_vector, [1, 0, 2], r"^a\[1\] must be > 0, got 0.0$"),
        (require_positive_vector, [], r"^a must not be empty$"),
        (require_nonnegative_vector, [0, -0.5], r"^a\[1\] must be >= 0, got -0.5$"),
    ],
)
def test_bad_vectors_name_the_field_the_entry_and_the_value(check, value, message):
    with pytest.raises(ConfigError, match=message):
        check(value, "a")


def test_the_size_is_checked():
    with pytest.raises(ConfigError, match=r"^k must have 3 entries, got 2: \[1, 2\]$"):
        require_positive_vector([1, 2], "k", size=3)


def test_scalars():
    assert require_positive("2.5", "m") == 2.5
    assert require_nonnegative(0, "d") == 0.0
    with pytest.raises(ConfigError, match=r"^m must be a finite number > 0, got 0$"):
        require_positive(0, "m")
    with pytest.raises(ConfigError, match=r"^m must be a finite number > 0, got inf$"):
        require_positive(np.inf, "m")
    with pytest.raises(ConfigError, match=r"^d must be a finite number >= 0, got -1e-09$"):
        require_nonnegative(-1e-9, "d")
    with pytest.raises(ConfigError, match=r"^d must be a number, got True$"):
        require_nonnegative(True, "d")
    with pytest.raises(ConfigError, match=r"^m must be a number, got 'abc'$"):
        require_positive("abc", "m")


@pytest.mark.parametrize("value", [0, -1, 1.5, "2", True, None])
def test_require_count_refuses_anything_but_a_whole_number_from_one(value):
    with pytest.raises(ConfigError, match=r"^--workers must be a whole number >= 1, got "):
        require_count(value, "--workers")


def test_require_count_returns_the_count():
    assert require_count(3, "n") == 3
