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
"""

from collections.abc import Callable
from typing import Any, NamedTuple

import numpy as np

from pydrake.autodiffutils import AutoDiffXd, ExtractGradient, ExtractValue, InitializeAutoDiff

# The imaginary step: far below any value's rounding, far above underflow of the
# derivatives it carries (|f'| up to 1e250).
STEP = 1e-30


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


def _is_leaf(node: Any) -> bool:
    return isinstance(node, (Tangent, AutoDiffXd)) or (
        isinstance(node, np.ndarray) and node.dtype == object)


def _split(node: Any, leaves: list[Tangent]) -> Callable[[list], Any] | None:
    """A function rebuilding ``node`` from a list of values for its leaves (appended
    to ``leaves`` in order), or None where ``node`` has no leaf (passed as it is).

    Compiled to one Python expression (NamedTuple constructors and leaf slots): it
    runs once per derivative direction."""
    constants: list = []
    expression = _expression(node, leaves, constants)
    if expression is None:
        return None
    make = _REBUILDERS.get(expression)
    if make is None:  # compiled once per structure of arguments
        if len(_REBUILDERS) > 256:
            _REBUILDERS.clear()
        make = _REBUILDERS[expression] = eval(f"lambda c: lambda v: {expression}")  # noqa: S307
    return make(constants)


# The rebuilding functions by their expression (of slots, not of values).
_REBUILDERS: dict[str, Callable] = {}


# Large tuples found without leaves (a law's setup, passed at every call), by id, each
# kept alive with its id so that the id stays its own: their walk is skipped.
_CONSTANT_TUPLES: dict[int, tuple] = {}
_LARGE = 8


def _expression(node: Any, leaves: list[Tangent], constants: list) -> str | None:
    if _is_leaf(node):
        leaves.append(node if isinstance(node, Tangent) else tangent_of(node))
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
    leaves: list[Tangent] = []
    rebuild = _split(arguments, leaves)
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
    results = [kernel(*rebuild([stack[k] for stack in stacks])) for k in range(count)]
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
    """``node`` with every AutoDiffXd array or scalar replaced by its Tangent: the
    derivatives read once, for a float evaluation (``values_of``) and a
    ``derivatives_call`` alike."""
    leaves: list[Tangent] = []
    rebuild = _split(node, leaves)
    return node if rebuild is None else rebuild(leaves)


def values_of(node: Any) -> Any:
    """``node`` with every leaf (AutoDiffXd, Tangent) replaced by its float values."""
    leaves: list[Tangent] = []
    rebuild = _split(node, leaves)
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
