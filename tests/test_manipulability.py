"""wbimp_drake.control.manipulability: m, m_0 - m and dm/dq by central differences,
compiled against the Python path, and the differences against a known gradient."""

import numba
import numpy as np
import pytest

from wbimp_drake.control import manipulability as measure

NY, ARM = 13, np.arange(6, 13)


def _jacobians(rng, count):
    return rng.standard_normal((2 * count, 6, NY))


CASES = {
    "manipulability": lambda rng: (rng.standard_normal((6, NY)), ARM),
    "manipulability_shortfall": lambda rng: (rng.standard_normal((6, NY)), ARM, 0.5),
    "manipulability_differences": lambda rng: (_jacobians(rng, ARM.size), np.eye(NY), ARM, 1e-3),
}


@pytest.mark.parametrize("name", sorted(CASES))
def test_compiled_function_equals_the_numpy_path(name):
    function = getattr(measure, name)
    compiled = numba.njit(cache=True)(function)
    rng = np.random.default_rng(sorted(CASES).index(name))
    for _ in range(5):
        arguments = CASES[name](rng)
        python = np.asarray(function(*arguments), dtype=float)
        np.testing.assert_allclose(compiled(*arguments), python, rtol=1e-12,
                                   atol=1e-12 * max(1.0, np.abs(python).max()))


def test_the_differences_give_the_gradient_of_a_jacobian_linear_in_q():
    # J(q) = J0 + sum_c q_c B_c: the central difference of m(J(q)) at q = 0 with the
    # Jacobians J0 +- h B_c, against the same difference taken here.
    rng = np.random.default_rng(4)
    J0, B = rng.standard_normal((6, NY)), rng.standard_normal((ARM.size, 6, NY))
    h = 1e-6
    jacobians = np.array([J0 + sign * h * B[c] for c in range(ARM.size) for sign in (1.0, -1.0)])
    gradient = measure.MANIPULABILITY_DIFFERENCES(True)(jacobians, np.eye(NY), ARM, h)
    exact = []
    for c in range(ARM.size):  # d/dt det(A(t))^(1/2) = m/2 tr(A^-1 A'), A = J_a J_a^T
        J_arm, dJ_arm = J0[:, ARM], B[c][:, ARM]
        A, dA = J_arm @ J_arm.T, dJ_arm @ J_arm.T + J_arm @ dJ_arm.T
        exact.append(0.5 * np.sqrt(np.linalg.det(A)) * np.trace(np.linalg.solve(A, dA)))
    np.testing.assert_allclose(gradient, exact, rtol=1e-6)
    assert np.abs(exact).min() > 1e-3
