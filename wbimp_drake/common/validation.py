"""Checks of user-given numbers that fail with one line naming the field and the value."""

import reprlib

import numpy as np
from numpy.typing import ArrayLike

from wbimp_drake.common.errors import ConfigError


def _as_vector(value, field, size=None):
    try:
        vector = np.asarray(value, dtype=float).reshape(-1)
    except (TypeError, ValueError):
        raise ConfigError(f"{field} must be a list of numbers, got {value!r}") from None
    if size is not None and vector.size != size:
        raise ConfigError(f"{field} must have {size} entries, got {vector.size}: "
                          f"{reprlib.repr(value)}")
    return vector


def require_finite_vector(value: ArrayLike, field: str, size: int | None = None) -> np.ndarray:
    """Returns value as a float vector, or raises if any entry is NaN or inf."""
    vector = _as_vector(value, field, size)
    bad = ~np.isfinite(vector)
    if bad.any():
        i = int(np.flatnonzero(bad)[0])
        raise ConfigError(f"{field}[{i}] must be finite, got {vector[i]}")
    return vector


def require_positive_vector(value: ArrayLike, field: str, size: int | None = None) -> np.ndarray:
    """Returns value as a float vector, or raises unless every entry is finite and > 0."""
    vector = require_finite_vector(value, field, size)
    if vector.size == 0:
        raise ConfigError(f"{field} must not be empty")
    bad = vector <= 0
    if bad.any():
        i = int(np.flatnonzero(bad)[0])
        raise ConfigError(f"{field}[{i}] must be > 0, got {vector[i]}")
    return vector


def require_nonnegative_vector(value: ArrayLike, field: str,
                               size: int | None = None) -> np.ndarray:
    """Returns value as a float vector, or raises unless every entry is finite and >= 0."""
    vector = require_finite_vector(value, field, size)
    bad = vector < 0
    if bad.any():
        i = int(np.flatnonzero(bad)[0])
        raise ConfigError(f"{field}[{i}] must be >= 0, got {vector[i]}")
    return vector


def require_positive(value: float, field: str) -> float:
    """Returns value as a float, or raises unless it is finite and > 0."""
    number = _as_number(value, field)
    if not np.isfinite(number) or number <= 0:
        raise ConfigError(f"{field} must be a finite number > 0, got {value!r}")
    return number


def require_nonnegative(value: float, field: str) -> float:
    """Returns value as a float, or raises unless it is finite and >= 0."""
    number = _as_number(value, field)
    if not np.isfinite(number) or number < 0:
        raise ConfigError(f"{field} must be a finite number >= 0, got {value!r}")
    return number


def require_count(value: int, field: str) -> int:
    """Returns value, or raises unless it is a whole number >= 1 (not a bool)."""
    if isinstance(value, bool) or not isinstance(value, int) or value < 1:
        raise ConfigError(f"{field} must be a whole number >= 1, got {value!r}")
    return value


def _as_number(value, field):
    if isinstance(value, bool):
        raise ConfigError(f"{field} must be a number, got {value!r}")
    try:
        return float(value)
    except (TypeError, ValueError):
        raise ConfigError(f"{field} must be a number, got {value!r}") from None
