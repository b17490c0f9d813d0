"""The numba-compiled float path of the impedance numerics equals the numpy path.

Every jitable function of control/impedance_numerics.py (and the null-space tasks it
calls) is compiled here on its own and compared with the Python function it is
compiled from, on random inputs, to 1e-14 relative to the size of the result.
"""

import numba
import numpy as np
import pytest

from wbimp_drake.common import jit
from wbimp_drake.control import impedance_numerics as numerics
from wbimp_drake.control.impedance_config import ImpedanceLawSetup
from wbimp_drake.control.impedance_numerics import CompensationScales
from wbimp_drake.control.nullspace import SingularityAvoidance, TorsoTask
from wbimp_drake.control.self_collision import NO_COLLISION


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
SCALES = CompensationScales(1.0, 1.0, 1.0)


def law_setup(rng, rotation_on=True, uses_mbar=True, double=True, nullspace=True, coupled=False):
    """An ImpedanceLawSetup of NY coordinates (NY + 1 plant coordinates when coupled),
    its tasks ordered and typed as from_config makes them (the collision task without
    capsules here), so numba's cache serves its kernels and the product's alike."""
    S = coupling_matrix(rng) if coupled else np.eye(NY)
    torso = TorsoTask(TORSO, rng.uniform(10, 50, 3), rng.uniform(5, 20, 3), rng.standard_normal(NY))
    avoidance = SingularityAvoidance(ARM, ARM, 1000.0 if nullspace else 0.0, 0.5)
    return ImpedanceLawSetup(
        nr=NR, S=S, has_couplings=coupled, num_positions=S.shape[0],
        independent=np.arange(NY), axes=AXES, rotation=rotation_on, double_diagonalization=double,
        damping_ratio=0.7, regularization=numerics.TASK_INERTIA_REGULARIZATION,
        nullspace_tasks=(NO_COLLISION, torso, avoidance), avoidance=avoidance,
        has_nullspace_tasks=nullspace,
        uses_mbar=uses_mbar, compensation_scales=CompensationScales(*rng.uniform(-1, 2, 3)),
        torque_limits=np.full(NY - NR, 50.0), limited=True)


def gains(rng, rotation_on=True):
    stiffness = rng.uniform(50.0, 1000.0, 6 if rotation_on else 3)
    return numerics.Gains(stiffness, stiffness, rng.uniform(1.0, 3.0, NY - NR),
                          rng.uniform(1.0, 8.0, NR))


def robot_at_state(rng):
    return numerics.RobotAtState(rng.standard_normal(3), rotation(rng), unit(rng, 4),
                                 rng.standard_normal((6, NY)), random_spd(rng, NY))


def pose(rng):
    return np.concatenate([rng.standard_normal(3), unit(rng, 4)])


def kernel_arguments(rng, rotation_on=True, uses_mbar=True, double=True, nullspace=True,
                     shortfall=0.02):
    return (robot_at_state(rng), rng.standard_normal(NY), rng.standard_normal(NY), pose(rng),
            gains(rng, rotation_on), law_setup(rng, rotation_on, uses_mbar, double, nullspace),
            shortfall, rng.standard_normal(ARM.size))


def plant_terms(rng, coupled):
    n = NY + 1 if coupled else NY
    return numerics.PlantTerms(rng.standard_normal(3), rotation(rng), unit(rng, 4),
                               0.3 * rng.standard_normal((6, n)), random_spd(rng, n),
                               rng.standard_normal(n), rng.standard_normal(n), rng.standard_normal(n))


def step_arguments(rng, gradient_known=True, coupled=True):
    """step_terms' arguments where the singularity avoidance acts (threshold 0.5 above
    the small random Jacobian's manipulability)."""
    setup = law_setup(rng, coupled=coupled)
    gradient = rng.standard_normal(ARM.size) if gradient_known else np.empty(0)
    n = setup.num_positions
    return (gradient, plant_terms(rng, coupled), rng.standard_normal(2 * n), pose(rng),
            gains(rng), setup)


def step_terms_result(rng):
    return numerics.StepTerms(100 * rng.standard_normal(NY), 1.0, random_spd(rng, NY),
                              rng.standard_normal(NY - NR), rng.standard_normal(NY - NR))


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
    "project_nullspace": lambda rng: (rng.standard_normal(NY), rng.standard_normal((6, NY)),
                                      random_spd(rng, 6), rng.uniform(1, 8, NR),
                                      np.linalg.inv(random_spd(rng, NY - NR))),
    "compensation_torque": lambda rng: (random_spd(rng, NY), rng.standard_normal(NR),
                                        rng.standard_normal(NY - NR), 1.0,
                                        CompensationScales(*rng.uniform(-1, 2, 3)), NR),
    "upper_body_torque": lambda rng: (step_terms_result(rng), rng.standard_normal(NR), 1.0,
                                      law_setup(rng)),
    "torque_kernel": kernel_arguments,
    "torque_kernel_constant_damping": lambda rng: kernel_arguments(
        rng, rotation_on=False, uses_mbar=False, double=False, nullspace=False, shortfall=0.0),
    "torque_kernel_torso_only": lambda rng: kernel_arguments(rng, shortfall=0.0),
    "step_terms": step_arguments,
    "step_terms_uncoupled": lambda rng: step_arguments(rng, coupled=False),
    "step_terms_gradient_unknown": lambda rng: step_arguments(rng, gradient_known=False),
    "commands_kernel": lambda rng: step_arguments(rng) + (rng.standard_normal(NR), 1.0),
}

# The function each case compiles: the case's name, or the one named here.
FUNCTIONS = {name: getattr(numerics, name, None) for name in CASES}
FUNCTIONS.update({
    "over_independent_uncoupled": numerics.over_independent,
    "task_jacobian_translation": numerics.task_jacobian,
    "torque_kernel_constant_damping": numerics.torque_kernel,
    "torque_kernel_torso_only": numerics.torque_kernel,
    "step_terms_uncoupled": numerics.step_terms,
    "step_terms_gradient_unknown": numerics.step_terms,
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


def test_step_terms_ask_for_the_gradient_where_the_avoidance_acts():
    """Without the gradient the terms are empty where m_0 - m > 0; with it, the torque
    is the one of torque_kernel with that gradient, and no gradient is asked for where
    the avoidance does not act."""
    rng = np.random.default_rng(30)
    gradient, *arguments = step_arguments(rng)
    terms, shortfall = numerics.step_terms(np.empty(0), *arguments)
    assert shortfall > 0 and terms.tau.size == 0
    known, shortfall_known = numerics.step_terms(gradient, *arguments)
    assert shortfall_known == shortfall and known.tau.size == NY
    without = numerics.step_terms(gradient * 0.0, *arguments)[0]
    assert np.abs(known.tau - without.tau).max() > 1e-6  # the gradient does act
    setup = arguments[-1]
    asleep = setup._replace(avoidance=setup.avoidance._replace(threshold=0.0),
                            nullspace_tasks=(*setup.nullspace_tasks[:2],
                                             setup.avoidance._replace(threshold=0.0)))
    terms, shortfall = numerics.step_terms(np.empty(0), *arguments[:-1], asleep)
    assert shortfall == 0.0 and terms.tau.size == NY


def test_the_float_kernels_run_compiled_unless_turned_off(monkeypatch):
    """The compiled path is numba's (it rejects object arrays) and equals the Python
    path; with WBIMP_NUMBA=0 both are Python (and take AutoDiffXd's object arrays)."""
    rng = np.random.default_rng(31)
    arguments = step_arguments(rng)
    objects = (arguments[0].astype(object),) + arguments[1:]
    assert_same(numerics.STEP_TERMS(True)(*arguments), numerics.STEP_TERMS(False)(*arguments))
    numerics.STEP_TERMS(False)(*objects)
    with pytest.raises(numba.core.errors.TypingError):
        numerics.STEP_TERMS(True)(*objects)
    monkeypatch.setattr(jit, "COMPILED", False)  # WBIMP_NUMBA=0
    numerics.STEP_TERMS(True)(*objects)
