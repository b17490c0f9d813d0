"""The numba-compiled float path of the impedance numerics equals the numpy path.

Every jitable function of control/impedance_numerics.py (and the damping helpers it
calls) is compiled here on its own and compared with the Python function it is
compiled from, on random inputs, to 1e-14 relative to the size of the result.
"""

import numba
import numpy as np
import pytest

from wbimp_drake.common import jit
from wbimp_drake.control import damping
from wbimp_drake.control import impedance_numerics as numerics


def random_spd(rng, n):
    B = rng.standard_normal((n, n))
    return B @ B.T / n + 0.5 * np.eye(n)


def unit(rng, n):
    v = rng.standard_normal(n)
    return v / np.linalg.norm(v)


def rotation(rng):
    Q, R = np.linalg.qr(rng.standard_normal((3, 3)))
    return np.ascontiguousarray(Q * np.sign(np.diag(R)))


NR, NY, AXES, ARM, TORSO = 3, 13, np.array([0, 1, 2]), np.arange(6, 13), np.array([3, 4, 5])


def kernel_arguments(rng, rotation_on=True, uses_mbar=True, double=True, nullspace=True,
                     shortfall=0.02):
    stiffness = rng.uniform(50.0, 1000.0, 6 if rotation_on else 3)
    return (
        rng.standard_normal(3), rotation(rng), unit(rng, 4), rng.standard_normal((6, NY)),
        random_spd(rng, NY), rng.standard_normal(NY), rng.standard_normal(NY),
        np.concatenate([rng.standard_normal(3), unit(rng, 4)]), stiffness, stiffness,
        rng.uniform(1.0, 3.0, NY - NR), rng.uniform(1.0, 8.0, NR), AXES,
        (rotation_on, uses_mbar, double, nullspace), 0.7,
        (rng.uniform(10, 50, 3), rng.uniform(5, 20, 3), rng.standard_normal(NY)),
        shortfall, rng.standard_normal(ARM.size), (1000.0, numerics.TASK_INERTIA_REGULARIZATION),
        (NR, TORSO, ARM),
    )


def task_space_arguments(rng):
    J = rng.standard_normal((6, NY))
    return J, rng.uniform(1.0, 8.0, NR), np.linalg.inv(random_spd(rng, NY - NR)), 1e-6


def coupling_matrix(rng):
    """Plant coordinates = S y: 14 plant coordinates, the last following two others."""
    S = np.vstack([np.eye(NY), np.zeros((1, NY))])
    S[NY, 4:6] = rng.uniform(-1.0, 1.0, 2)
    return S


CASES = {
    "over_independent": lambda rng: (rng.standard_normal((6, NY + 1)), random_spd(rng, NY + 1),
                                     coupling_matrix(rng), True),
    "over_independent_uncoupled": lambda rng: (rng.standard_normal((6, NY)), random_spd(rng, NY),
                                               np.eye(NY), False),
    "coupling_and_gravity_over_q": lambda rng: (coupling_matrix(rng), rng.standard_normal(NY + 1),
                                                rng.standard_normal(NY + 1),
                                                rng.standard_normal(NY + 1), NR),
    "task_jacobian": lambda rng: (rotation(rng), rng.standard_normal((6, NY)), AXES, True),
    "task_jacobian_translation": lambda rng: (rotation(rng), rng.standard_normal((6, NY)),
                                              np.array([0, 2]), False),
    "rotation_error": lambda rng: (unit(rng, 4), 2.0 * unit(rng, 4)),
    "task_error": lambda rng: (rng.standard_normal(3), unit(rng, 4),
                               np.concatenate([rng.standard_normal(3), unit(rng, 4)]), AXES, True),
    "spring": lambda rng: (rng.standard_normal(3), unit(rng, 4), rng.standard_normal((6, NY)),
                           np.concatenate([rng.standard_normal(3), unit(rng, 4)]),
                           rng.uniform(50.0, 1000.0, 6), AXES, True),
    "inertia_bar": lambda rng: (random_spd(rng, NY), rng.uniform(1, 8, NR), NR),
    "upper_inverse": lambda rng: (random_spd(rng, NY), NR),
    "solve_inertia_bar": lambda rng: (rng.uniform(1, 8, NR), np.linalg.inv(random_spd(rng, NY - NR)),
                                      rng.standard_normal(NY)),
    "solve_inertia_bar_columns": lambda rng: (rng.uniform(1, 8, NR),
                                              np.linalg.inv(random_spd(rng, NY - NR)),
                                              rng.standard_normal((NY, 6))),
    "task_space": task_space_arguments,
    "damping_matrix": lambda rng: (rng.uniform(1, 3, NY - NR), rng.standard_normal((6, NY)),
                                   random_spd(rng, 6), rng.uniform(50, 1000, 6), 0.7, NR, True),
    "manipulability": lambda rng: (rng.standard_normal((6, NY)), ARM),
    "manipulability_shortfall": lambda rng: (rng.standard_normal((6, NY)), ARM, 0.5),
    "torso_torque": lambda rng: (rng.standard_normal(NY), rng.standard_normal(NY), TORSO,
                                 rng.uniform(10, 50, 3), rng.uniform(5, 20, 3), rng.standard_normal(NY)),
    "add_manipulability_torque": lambda rng: (rng.standard_normal(NY), ARM, 1000.0, 0.01,
                                              rng.standard_normal(ARM.size)),
    "project_nullspace": lambda rng: (rng.standard_normal(NY), rng.standard_normal((6, NY)),
                                      random_spd(rng, 6), rng.uniform(1, 8, NR),
                                      np.linalg.inv(random_spd(rng, NY - NR))),
    "compensation_torque": lambda rng: (random_spd(rng, NY), rng.standard_normal(NR),
                                        rng.standard_normal(NY - NR), 1.0, NR),
    "upper_body_torque": lambda rng: (100 * rng.standard_normal(NY), random_spd(rng, NY),
                                      rng.standard_normal(NR), rng.standard_normal(NY - NR), 1.0,
                                      rng.standard_normal(NY - NR), NR, np.full(NY - NR, 50.0), True),
    "torque_kernel": kernel_arguments,
    "torque_kernel_constant_damping": lambda rng: kernel_arguments(
        rng, rotation_on=False, uses_mbar=False, double=False, nullspace=False, shortfall=0.0),
    "torque_kernel_torso_only": lambda rng: kernel_arguments(rng, shortfall=0.0),
}

# The function each case compiles: the case's name, or the one named here.
FUNCTIONS = {name: getattr(numerics, name, None) for name in CASES}
FUNCTIONS.update({
    "over_independent_uncoupled": numerics.over_independent,
    "task_jacobian_translation": numerics.task_jacobian,
    "torque_kernel_constant_damping": numerics.torque_kernel,
    "torque_kernel_torso_only": numerics.torque_kernel,
})


def assert_same(compiled, python):
    if isinstance(python, tuple):
        assert len(compiled) == len(python)
        for c, p in zip(compiled, python):
            assert_same(c, p)
        return
    python = np.asarray(python, dtype=float)
    scale = max(1.0, float(np.abs(python).max())) if python.size else 1.0
    np.testing.assert_allclose(compiled, python, rtol=1e-14, atol=1e-14 * scale)


@pytest.mark.parametrize("name", sorted(CASES))
def test_compiled_function_equals_the_numpy_path(name):
    function = FUNCTIONS[name]
    compiled = numba.njit(cache=True)(function)
    rng = np.random.default_rng(sorted(CASES).index(name))
    for _ in range(5):
        arguments = CASES[name](rng)
        assert_same(compiled(*arguments), function(*arguments))


def test_compiled_task_space_near_a_singularity():
    """Lambda is then the inverse of a matrix of condition ~1e12 (the regularization's
    doing): the two paths' inverses (LAPACK, Eigen) agree to that condition times 1e-14."""
    compiled = numba.njit(cache=True)(numerics.task_space)
    rng = np.random.default_rng(21)
    J = np.vstack([np.ones((2, NY)), rng.standard_normal((4, NY))])  # rank 5
    arguments = (J,) + task_space_arguments(rng)[1:]
    (inner_c, Lambda_c), (inner, Lambda) = compiled(*arguments), numerics.task_space(*arguments)
    np.testing.assert_allclose(inner_c, inner, rtol=1e-14, atol=1e-14 * np.abs(inner).max())
    assert np.linalg.eigvalsh(inner).min() == pytest.approx(1e-6, rel=1e-6)
    condition = np.linalg.cond(inner)
    assert condition > 1e6
    np.testing.assert_allclose(Lambda_c, Lambda, rtol=0, atol=1e-14 * condition * np.abs(Lambda).max())


@pytest.mark.parametrize("function", [damping.singularity_damping, damping.modal_damping_from_inverse])
def test_compiled_damping_helpers_equal_the_numpy_path(function):
    compiled = numba.njit(cache=True)(function)
    rng = np.random.default_rng(20)
    for _ in range(5):
        inner = random_spd(rng, 6)
        if function is damping.singularity_damping:
            inner[:, 0] = inner[0] = 0.0  # near singular: the eigenvalue branch
            inner[0, 0] = 1e-9
            arguments = (inner, 1e-6)
            assert function(*arguments) > 0
        else:
            arguments = (inner, rng.uniform(50, 1000, 6), 0.7)
        assert_same(compiled(*arguments), function(*arguments))


def test_the_kernels_compile_for_floats_and_stay_python_otherwise(monkeypatch):
    assert numerics.TORQUE_KERNEL(True) is numerics.TORQUE_KERNEL.compiled()
    assert numerics.TORQUE_KERNEL(False) is numerics.torque_kernel
    monkeypatch.setattr(jit, "COMPILED", False)  # WBIMP_NUMBA=0
    assert numerics.TORQUE_KERNEL(True) is numerics.torque_kernel
