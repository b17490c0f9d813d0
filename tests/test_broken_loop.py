"""wbimp_drake.analysis.broken_loop: closing a broken loop, affine rows, destinations."""

import numpy as np
import pytest
from numpy.testing import assert_allclose
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import Adder, ConstantVectorSource, Gain

from wbimp_drake.analysis.broken_loop import affine_rows, close_loop, destinations

A0, A1, A2 = np.array([[1.0, 2.0], [0.0, -1.0]]), np.array([[0.5, 0.0], [1.0, 0.0]]), np.eye(2)


def test_close_loop_by_hand():
    # x' = a x + b u, y = c x + d u, u = y: x' = (a + b c / (1 - d)) x.
    A, B, C, D = (np.array([[v]]) for v in (-2.0, 1.0, 3.0, 0.5))
    assert_allclose(close_loop(A, B, C, D), [[-2.0 + 3.0 / 0.5]], rtol=0, atol=1e-15)
    batch = np.stack([A, 2 * A])
    assert close_loop(batch, np.stack([B, B]), np.stack([C, C]), np.stack([D, D])).shape == (2, 1, 1)


def test_affine_rows_of_a_loop_affine_in_one_over_m_and_d_over_m():
    def linearize_at(m, d):
        return (A0 + A1 / m + A2 * d / m,)

    m_values = np.array([0.5, 2.0, 8.0])
    rows = affine_rows(linearize_at, m_values, (0.1, 5.0), uses_inertia=False)
    for m, (X0, X1) in zip(m_values, rows):
        for d in (0.1, 1.3, 5.0):
            assert_allclose(X0[0] + d * X1[0], linearize_at(m, d)[0], rtol=1e-12, atol=1e-12)


def test_affine_rows_with_the_admittance_inertia_in_the_controller():
    def linearize_at(m, d):
        return (A0 * np.sin(m) + A2 * d / m,)  # any m, a d-slope that scales as 1/m

    m_values = np.array([1.0, 3.0])
    rows = affine_rows(linearize_at, m_values, (0.5, 2.0), uses_inertia=True)
    for m, (X0, X1) in zip(m_values, rows):
        assert_allclose(X0[0] + 1.7 * X1[0], linearize_at(m, 1.7)[0], rtol=1e-12, atol=1e-12)


def test_a_loop_that_is_not_affine_is_refused():
    with pytest.raises(RuntimeError, match=r"not affine in the admittance here .*; use --exact$"):
        affine_rows(lambda m, d: (A0 * d * d,), np.array([1.0, 4.0]), (0.1, 2.0), uses_inertia=False)


def test_destinations_of_an_output_port():
    builder = DiagramBuilder()
    source = builder.AddSystem(ConstantVectorSource([1.0]))
    gain = builder.AddSystem(Gain(2.0, 1))
    adder = builder.AddSystem(Adder(2, 1))
    builder.Connect(source.get_output_port(), gain.get_input_port())
    builder.Connect(source.get_output_port(), adder.get_input_port(1))
    builder.Connect(gain.get_output_port(), adder.get_input_port(0))
    found = destinations(builder, source.get_output_port())
    assert {(port.get_system().get_name(), int(port.get_index())) for port in found} == {
        (gain.get_name(), 0), (adder.get_name(), 1)}
    only_adder = destinations(builder, source.get_output_port(), within=adder)
    assert [int(port.get_index()) for port in only_adder] == [1]
