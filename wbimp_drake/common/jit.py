"""One source, two paths: numerics written once in numpy, compiled by numba for floats.

A function marked ``jitable`` is a plain Python function: called from Python it runs
as written, for float arrays and for object arrays of AutoDiffXd alike (Linearize).
``FloatKernel`` wraps one such function as the entry point of a compiled float path:
``kernel(compiled)`` is the numba-compiled function (``cache=True``: compiled once
per machine, then loaded from numba's cache, and called through ResolvedDispatcher,
which skips numba's per-call typing of NamedTuples) or the Python one. Inside compiled
code, jitable functions call each other compiled; the calls whose implementation
depends on the scalar type (common/scalars.py: ``float_values``, ``inverse``,
``spd_inverse``, ``determinant``, ``symmetric_eigen``, ``is_positive_definite``,
``saturate``, ``times_sparse``, ``congruence``) get their float implementation for
numba here, through ``overload``: scalar loops of common/small_linalg.py rather than
numba's LAPACK wrappers, which took most of a fresh process's start.

The same overloads take complex128 arrays, for the complex-step derivatives of
common/complex_step.py: ``float_value(s)`` is the real part, comparisons read it,
and no conjugate enters (the kernels stay complex-analytic).

``WBIMP_NUMBA=0`` in the environment turns the compiled path off (numpy everywhere).

Every kernel of the package is made by :func:`kernel`, which compiles it at LLVM
optimization level ``KERNEL_OPT_LEVEL`` rather than numba's default 3, unless
``NUMBA_OPT`` is set: half the compile time of a fresh cache, and no measurable
change in the simulations' speed (scripts/bench_jit_level.py).
"""

import contextlib
import itertools
import os
import typing
from collections.abc import Callable

import numba
import numpy as np
from numba import types
from numba._dispatcher import compute_fingerprint
from numba.extending import overload, register_jitable

from wbimp_drake.common import small_linalg
from wbimp_drake.common.scalars import (
    congruence,
    cast_like,
    determinant,
    float_value,
    float_values,
    inverse,
    is_positive_definite,
    saturate,
    spd_inverse,
    symmetric_eigen,
    times_sparse,
    zeros,
)

COMPILED = os.environ.get("WBIMP_NUMBA", "1") != "0"

jitable = register_jitable

# LLVM's optimization level for the package's kernels, where NUMBA_OPT does not say.
KERNEL_OPT_LEVEL = 1


@contextlib.contextmanager
def kernel_opt_level() -> typing.Iterator[None]:
    """numba's optimization level at KERNEL_OPT_LEVEL inside (unless NUMBA_OPT is
    set), restored after: numba reads it whenever it optimizes a compiled module."""
    if "NUMBA_OPT" in os.environ:
        yield
        return
    saved = numba.config.OPT
    numba.config.OPT = type(saved)(KERNEL_OPT_LEVEL)
    try:
        yield
    finally:
        numba.config.OPT = saved


def kernel(function: Callable) -> numba.core.registry.CPUDispatcher:
    """``numba.njit(cache=True)(function)``, each signature compiled inside
    kernel_opt_level (the kernels it calls with it)."""
    dispatcher = numba.njit(cache=True)(function)

    def compile_at_kernel_level(signature: typing.Any) -> typing.Any:
        with kernel_opt_level():
            return type(dispatcher).compile(dispatcher, signature)

    dispatcher.compile = compile_at_kernel_level
    return dispatcher


class FloatKernel:
    """A jitable function with its float path compiled on first use."""

    def __init__(self, function: Callable):
        self.python = function
        self._compiled = None

    def compiled(self) -> Callable:
        if self._compiled is None:
            self._compiled = ResolvedDispatcher(kernel(self.python))
        return self._compiled

    def __call__(self, compiled: bool) -> Callable:
        """The function to call: compiled (if ``compiled`` and not turned off) or Python."""
        return self.compiled() if compiled and COMPILED else self.python


class ResolvedDispatcher:
    """A numba dispatcher called through the compiled overload that arguments of the
    same layout chose before.

    numba types a NamedTuple argument in Python at every call (its C fast path knows
    arrays, scalars and plain tuples only): about 0.5 ms for the law's arguments, ten
    times the compiled step itself. The layout key (``argument_layout``) is numba's own
    type fingerprint, computed in C, so a call whose key was seen goes straight to the
    overload's entry point; any other argument goes through the dispatcher. Other
    attributes are the dispatcher's.
    """

    def __init__(self, dispatcher: numba.core.registry.CPUDispatcher):
        self.dispatcher = dispatcher
        self._entry_points = {}
        self._held = None  # the last call's arguments numba has no fingerprint for
        self._tokens = {}  # argument_layout: its token

    def __getattr__(self, name: str) -> typing.Any:
        return getattr(self.dispatcher, name)

    def __call__(self, *arguments: typing.Any) -> typing.Any:
        key = self._layout(arguments)
        entry_point = self._entry_points.get(key)
        if entry_point is not None:
            return entry_point(*arguments)
        result = self.dispatcher(*arguments)
        if key is not None:
            signature = tuple(self.dispatcher.typeof_pyval(a) for a in arguments)
            compiled = self.dispatcher.overloads.get(signature)
            if compiled is not None:
                self._entry_points[key] = compiled.entry_point
        return result

    def entry_point(self, *arguments: typing.Any) -> typing.Optional[Callable]:
        """The compiled overload a call with arguments of this layout went to before
        (None if none did): for many calls whose arguments share one layout."""
        key = self._layout(arguments)
        return None if key is None else self._entry_points.get(key)

    def _layout(self, arguments: tuple) -> typing.Optional[tuple]:
        """(numba's fingerprint of the arguments it has one for, in one C call; the
        tokens of the others), None where an argument has no layout. An argument numba
        has no fingerprint for (a tuple holding strings or string arrays: the law's
        settings, the same object at every step) keeps its token while it is passed
        again."""
        held = self._held
        if held is None or len(arguments) != len(held.mask) or not all(
                arguments[i] is argument for i, argument in held.objects):
            held = self._held = self._hold(arguments)
            if held is None:
                return None
        try:
            return compute_fingerprint(tuple(itertools.compress(arguments, held.mask))), held.tokens
        except (NotImplementedError, ValueError):
            return None

    def _hold(self, arguments: tuple) -> typing.Optional["_Held"]:
        """The arguments numba has no fingerprint for, with their layouts' tokens (None
        if one has no layout at all)."""
        objects, tokens, mask = [], [], []
        for i, argument in enumerate(arguments):
            mask.append(argument_layout(argument, fingerprint_only=True) is not None)
            if not mask[-1]:
                layout = argument_layout(argument)
                if layout is None:
                    return None
                objects.append((i, argument))
                tokens.append(self._tokens.setdefault(layout, len(self._tokens)))
        return _Held(tuple(objects), tuple(tokens), tuple(mask))


class _Held(typing.NamedTuple):
    """ResolvedDispatcher's arguments without a fingerprint, at their positions."""

    objects: tuple  # (position, argument)
    tokens: tuple  # of their layouts
    mask: tuple  # per position: whether it has a fingerprint


def argument_layout(value: typing.Any, fingerprint_only: bool = False) -> typing.Optional[typing.Hashable]:
    """What numba's typing reads of ``value`` (each array's dtype, dimensions, order and
    writeability; a scalar's or string's type; a tuple's items and, named, its class),
    as a hashable key; None for anything else (objects, object arrays, dictionaries).

    Where it can, numba's type fingerprint (a NamedTuple by its class's name and
    fields; an array without its alignment: numpy allocates aligned arrays); a tuple
    it has none for (one holding strings or a string array) part by part, unless
    ``fingerprint_only``.
    """
    try:
        return compute_fingerprint(value)
    except (NotImplementedError, ValueError):
        if fingerprint_only:
            return None
    if isinstance(value, tuple):
        parts = tuple(map(argument_layout, value))
        return None if None in parts else (type(value), parts)
    if isinstance(value, np.ndarray) and value.dtype.kind == "U":  # capsule body names
        return (value.dtype.str, value.ndim, value.flags.c_contiguous, value.flags.writeable)
    return str if type(value) is str else None


def _is_complex(array_type) -> bool:
    return isinstance(getattr(array_type, "dtype", array_type), types.Complex)


@overload(float_value)
def _float_value_of_numbers(scalar):
    if _is_complex(scalar):
        return lambda scalar: scalar.real
    return lambda scalar: scalar


@overload(float_values)
def _float_values_of_floats(array):
    if _is_complex(array):
        return lambda array: np.ascontiguousarray(array.real)
    return lambda array: array


@overload(zeros)
def _zeros_like_dtype(shape, like):
    return lambda shape, like: np.zeros(shape, like.dtype)


@overload(cast_like)
def _cast_like(values, like):
    if values.dtype == like.dtype:
        return lambda values, like: values
    return lambda values, like: values.astype(like.dtype)


@overload(inverse)
def _inverse_of_floats(matrix):
    # numba's inverse is Fortran-ordered: C order, as every other array of the kernels.
    return lambda matrix: np.ascontiguousarray(np.linalg.inv(matrix))


@overload(saturate)
def _saturate_floats(value, limit):
    if _is_complex(value):
        return lambda value, limit: small_linalg.saturate_real_part(value, limit)
    return lambda value, limit: np.minimum(np.maximum(value, -limit), limit)


@overload(times_sparse)
def _times_sparse_of_floats(A, S):
    return lambda A, S: A @ cast_like(S, A)


@overload(congruence)
def _congruence_of_floats(M, S):
    return lambda M, S: cast_like(S, M).T @ M @ cast_like(S, M)


@overload(spd_inverse)
def _spd_inverse_of_floats(matrix):
    return lambda matrix: small_linalg.spd_inverse(matrix)


@overload(determinant)
def _determinant_of_floats(matrix):
    return lambda matrix: small_linalg.determinant_lu(matrix)


@overload(symmetric_eigen)
def _symmetric_eigen_of_floats(matrix):
    return lambda matrix: small_linalg.jacobi_eigh(matrix)


@overload(is_positive_definite)
def _is_positive_definite_of_floats(matrix):
    return lambda matrix: small_linalg.cholesky_factor(matrix)[1]
