"""AutoDiffXd results of a compiled kernel: values and derivatives by complex steps.

A ``jitable`` kernel (common/jit.py) compiled for complex128 arguments gives, at
x + i h v, f(x) + i h f'(x) v to rounding (h = 1e-30: no cancellation, so exact to
machine precision), provided every operation on the derivative path is analytic
(no abs, conj or comparisons of complex numbers: the kernels compare real parts,
``float_value``). :func:`derivatives_call` evaluates a kernel once per derivative
direction that any argument moves in, on arguments whose AutoDiffXd arrays (or
``Tangent`` leaves) become complex and whose float parts stay as they are, and
returns the kernel's result with a ``Tangent`` (values, derivative matrix) for
every complex leaf; :func:`to_autodiff` turns those into AutoDiffXd arrays. The
arguments are walked generically (tuples and NamedTuples field by field), so a new
field or a new null-space task needs nothing here.

Order comparisons (<, <=, >, >=) with a complex operand compare real parts in
compiled code (registered here, before any kernel compiles for complex128): a
kernel's branches then follow the values, as on the float path, whether or not it
reads them through ``float_value``.
"""

import operator
from collections.abc import Callable
from typing import Any, NamedTuple

import numpy as np
from numba import types
from numba.extending import overload

from pydrake.autodiffutils import AutoDiffXd, ExtractGradient, ExtractValue, InitializeAutoDiff

# The imaginary step: far below any value's rounding, far above underflow of the
# derivatives it carries (|f'| up to 1e250).
STEP = 1e-30


def _real_part_order(compare: Callable) -> Callable:
    def typer(a: types.Type, b: types.Type) -> Callable | None:
        numbers = isinstance(a, types.Number) and isinstance(b, types.Number)
        if numbers and (isinstance(a, types.Complex) or isinstance(b, types.Complex)):
            return lambda a, b: compare(a.real, b.real)
        return None

    return typer


# Not strict: numba's strict check compares the typer's annotations with the lambda's.
for _compare in (operator.lt, operator.le, operator.gt, operator.ge):
    overload(_compare, strict=False)(_real_part_order(_compare))


class Tangent(NamedTuple):
    """An array (or a 0-d scalar) with its derivatives: one row per entry in C order."""

    value: np.ndarray
    derivatives: np.ndarray  # (value.size, width)


def tangent_of(array: np.ndarray | AutoDiffXd) -> Tangent:
    """The Tangent of an AutoDiffXd array or scalar (entries without derivatives: zero)."""
    array = np.asarray(array, dtype=object)
    column = array.reshape(-1, 1)
    if column.shape[0] == 0:
        return Tangent(np.zeros(array.shape), np.zeros((0, 0)))
    return Tangent(ExtractValue(column).reshape(array.shape), ExtractGradient(column))


def constants_as_tangents(node: tuple) -> tuple:
    """``node`` with each float array among its items a Tangent without derivatives:
    complex in the kernel, as the arrays it meets there."""
    parts = [Tangent(item, np.zeros((item.size, 0)))
             if isinstance(item, np.ndarray) and item.dtype == float else item for item in node]
    return node._make(parts) if hasattr(node, "_make") else tuple(parts)


def equal(a: Tangent, b: Tangent) -> bool:
    """Whether two Tangents hold the same values and derivatives, to the bit."""
    return (a.derivatives.shape == b.derivatives.shape and np.array_equal(a.value, b.value)
            and np.array_equal(a.derivatives, b.derivatives))


def _is_leaf(node: Any) -> bool:
    return isinstance(node, (Tangent, AutoDiffXd)) or (
        isinstance(node, np.ndarray) and node.dtype == object)


def split(node: Any) -> tuple[list[Tangent], Callable[[list], Any] | None]:
    """(leaves, rebuild): the Tangent of each leaf of ``node`` in order, and a function
    rebuilding ``node`` from a list of values for them (None where ``node`` has no
    leaf: it passes as it is).

    ``rebuild`` is compiled to one Python expression (NamedTuple constructors and leaf
    slots): it runs once per derivative direction. The AutoDiffXd leaves' values and
    derivatives are read in one call each."""
    raw: list = []
    constants: list = []
    expression = _expression(node, raw, constants)
    if expression is None:
        return [], None
    make = _REBUILDERS.get(expression)
    if make is None:  # compiled once per structure of arguments
        if len(_REBUILDERS) > 256:
            _REBUILDERS.clear()
        make = _REBUILDERS[expression] = eval(f"lambda c: lambda v: {expression}")  # noqa: S307
    return _tangents(raw), make(constants)


# The rebuilding functions by their expression (of slots, not of values).
_REBUILDERS: dict[str, Callable] = {}


# Large tuples found without leaves (a law's setup, passed at every call), by id, each
# kept alive with its id so that the id stays its own: their walk is skipped.
_CONSTANT_TUPLES: dict[int, tuple] = {}
_LARGE = 8


def _expression(node: Any, leaves: list, constants: list) -> str | None:
    if _is_leaf(node):
        leaves.append(node)
        return f"v[{len(leaves) - 1}]"
    if not isinstance(node, tuple) or _CONSTANT_TUPLES.get(id(node)) is node:
        return None
    parts = [_expression(item, leaves, constants) for item in node]
    if all(part is None for part in parts):
        if len(node) >= _LARGE:
            if len(_CONSTANT_TUPLES) > 256:
                _CONSTANT_TUPLES.clear()
            _CONSTANT_TUPLES[id(node)] = node
        return None
    for i, (item, part) in enumerate(zip(node, parts)):
        if part is None:
            constants.append(item)
            parts[i] = f"c[{len(constants) - 1}]"
    if hasattr(node, "_make"):  # a NamedTuple: its constructor takes the fields in order
        constants.append(type(node))
        return f"c[{len(constants) - 1}]({', '.join(parts)})"
    return f"({', '.join(parts)},)"


def _tangents(leaves: list) -> list[Tangent]:
    """The Tangent of each leaf; the AutoDiffXd ones read together (one column)."""
    autodiff = [k for k, leaf in enumerate(leaves) if not isinstance(leaf, Tangent)]
    if not autodiff:
        return leaves
    arrays = [np.asarray(leaves[k], dtype=object) for k in autodiff]
    try:
        column = tangent_of(np.concatenate([array.reshape(-1) for array in arrays]))
    except RuntimeError:  # derivatives of different widths: each its own (refused below)
        parts = [tangent_of(array) for array in arrays]
    else:
        ends = np.cumsum([array.size for array in arrays])
        parts = [Tangent(column.value[end - array.size : end].reshape(array.shape),
                         column.derivatives[end - array.size : end])
                 for array, end in zip(arrays, ends)]
    tangents = list(leaves)
    for k, part in zip(autodiff, parts):
        tangents[k] = part
    return tangents


def _width(leaves: list[Tangent]) -> int:
    widths = {leaf.derivatives.shape[1] for leaf in leaves if leaf.derivatives.size}
    if len(widths) > 1:
        raise ValueError(f"complex_step: the arguments' derivative widths differ: {sorted(widths)}")
    return widths.pop() if widths else 0


def derivatives_call(kernel: Callable, *arguments: Any) -> Any:
    """``kernel(*arguments)`` with a Tangent for each complex leaf of its result.

    AutoDiffXd arrays and scalars and Tangent leaves among the arguments (at any
    depth of tuples and NamedTuples) enter as complex arrays; every other part as it
    is. The kernel runs once per derivative direction that moves an argument (once
    at the values if none does).
    """
    leaves, rebuild = split(arguments)
    if rebuild is None:
        return kernel(*arguments)
    return derivatives_of(kernel, leaves, rebuild)


def derivatives_of(kernel: Callable, leaves: list[Tangent], rebuild: Callable[[list], tuple]) -> Any:
    """``derivatives_call`` on arguments already ``split``: ``kernel(*rebuild(values))``
    with a Tangent for each complex leaf of its result."""
    width = _width(leaves)
    gradients = [leaf.derivatives if leaf.derivatives.shape == (leaf.value.size, width)
                 else np.zeros((leaf.value.size, width)) for leaf in leaves]
    moving = np.flatnonzero(np.any(np.vstack(gradients + [np.zeros((1, width))]) != 0, axis=0))
    count = max(moving.size, 1)
    # Every direction's complex leaves at once: [k] is value + i h (dvalue/dx_k).
    stacks = []
    for leaf, gradient in zip(leaves, gradients):
        stack = np.empty((count, leaf.value.size), complex)
        stack[:] = leaf.value.reshape(1, -1)
        if moving.size:
            stack.imag[:] = STEP * gradient[:, moving].T
        stacks.append(stack.reshape((count,) + leaf.value.shape))
    first = rebuild([stack[0] for stack in stacks])
    results = [kernel(*first)]
    # Every direction's arguments have the first's layout: its compiled overload takes them.
    entry_point = getattr(kernel, "entry_point", None)
    call = (entry_point(*first) if entry_point is not None else None) or kernel
    results += [call(*rebuild([stack[k] for stack in stacks])) for k in range(1, count)]
    return _assemble(results, moving, width)


def _assemble(results: list, moving: np.ndarray, width: int) -> Any:
    """The first result with each complex leaf replaced by its Tangent over all
    ``width`` directions (the ``moving`` ones from the results' imaginary parts)."""
    first = results[0]
    if isinstance(first, tuple):
        parts = [_assemble([result[i] for result in results], moving, width)
                 for i in range(len(first))]
        return first._make(parts) if hasattr(first, "_make") else tuple(parts)
    if not np.iscomplexobj(first):
        return first
    value = np.real(first)
    derivatives = np.zeros((np.size(first), width))
    if moving.size:
        derivatives[:, moving] = np.imag(np.array(results).reshape(len(results), -1)).T / STEP
    return Tangent(np.array(value, dtype=float), derivatives)


def tangents_of(node: Any) -> Any:
    """``node`` with every AutoDiffXd array or scalar replaced by its Tangent."""
    leaves, rebuild = split(node)
    return node if rebuild is None else rebuild(leaves)


def values_of(node: Any) -> Any:
    """``node`` with every leaf (AutoDiffXd, Tangent) replaced by its float values."""
    leaves, rebuild = split(node)
    return node if rebuild is None else rebuild([leaf.value for leaf in leaves])


def to_autodiff(node: Any) -> Any:
    """``node`` with every Tangent replaced by an AutoDiffXd array of its shape (a 0-d
    one by an AutoDiffXd scalar)."""
    if isinstance(node, Tangent):
        value = np.asarray(node.value, dtype=float)
        column = InitializeAutoDiff(value.reshape(-1, 1), node.derivatives)
        return column[0, 0] if value.ndim == 0 else column.reshape(value.shape)
    if isinstance(node, tuple):
        parts = [to_autodiff(item) for item in node]
        return node._make(parts) if hasattr(node, "_make") else tuple(parts)
    return node


def tangent_rows(tangent: Tangent, rows: slice) -> Tangent:
    """The Tangent of ``tangent.value[rows]`` (a vector's entries)."""
    return Tangent(tangent.value[rows], tangent.derivatives[rows])
