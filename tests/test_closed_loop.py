"""The 3-DOF closed-loop Diagram against the hand-derived model of Sect. 3.5."""

import numpy as np
import pytest
import scipy.linalg

import linear3dof_analytic as analytic
from wbimp_drake.analysis.admittance_sweep import AdmittanceSweep
from wbimp_drake.scenario.schema import Scenario
from wbimp_drake.analysis.stability import STABLE, UNSTABLE, analyze, linearize

KP, KD = 400.0, 50.0


@pytest.fixture(scope="module")
def sweep():
    return AdmittanceSweep(Scenario())


def _set(sweep, m_adm, d_adm, stiffness, compensation):
    sweep.set_point(m_adm, d_adm, compensation)
    controller_context = sweep.loop.controller.GetMyMutableContextFromRoot(sweep.context)
    sweep.loop.controller.set_stiffness(controller_context, [stiffness])
    return linearize(sweep.loop, sweep.context)


def _paper_coordinates(A, layout):
    """A restricted to the invariant subspace r = r_des, in the paper's state order."""
    basis = np.zeros((layout.size, 6))
    for column, slots in enumerate(
        [
            (layout.q[0], layout.r_des[0]),
            (layout.q[1],),
            (layout.q[2],),
            (layout.v[0], layout.rd_des[0]),
            (layout.v[1],),
            (layout.v[2],),
        ]
    ):
        basis[list(slots), column] = 1.0
    return np.linalg.pinv(basis) @ A @ basis, basis


@pytest.mark.parametrize("compensation", [True, False])
@pytest.mark.parametrize("m_adm, d_adm, stiffness", [(0.1, 0.1, 1.0), (2.0, 0.7, 3.0), (7.5, 24.0, 1000.0)])
def test_diagram_matrix_equals_the_analytic_model(sweep, m_adm, d_adm, stiffness, compensation):
    A = _set(sweep, m_adm, d_adm, stiffness, compensation)
    layout = sweep.loop.state_layout(sweep.context)
    order = np.concatenate([layout.q, layout.v, layout.r_des, layout.rd_des])
    expected = analytic.full_diagram_matrix(m_adm, d_adm, stiffness, compensation, KP, KD)
    np.testing.assert_allclose(A[np.ix_(order, order)], expected, rtol=1e-12, atol=1e-9)

    paper, basis = _paper_coordinates(A, layout)
    np.testing.assert_allclose(A @ basis, basis @ paper, atol=1e-9)  # r = r_des is invariant
    np.testing.assert_allclose(
        paper, analytic.paper_state_matrix(m_adm, d_adm, stiffness, compensation), atol=1e-9
    )


def test_compensation_zeroes_row_5_of_table_2(sweep):
    """docs/architecture.md, section 5: entries (5,1)..(5,4) vanish with compensation, not without."""
    layout = sweep.loop.state_layout(sweep.context)
    with_comp, _ = _paper_coordinates(_set(sweep, 0.3, 0.4, 1.0, True), layout)
    without, _ = _paper_coordinates(_set(sweep, 0.3, 0.4, 1.0, False), layout)
    np.testing.assert_allclose(with_comp[4, 0:4], 0.0, atol=1e-12)
    assert np.all(np.abs(without[4, 0:4]) > 0.1)


def test_known_unstable_point_has_the_published_poles(sweep):
    """docs/architecture.md, section 5: K = 1, m_adm = d_adm = 0.1 without compensation: 0.357 +/- 1.308j."""
    A = _set(sweep, 0.1, 0.1, 1.0, False)
    report = analyze(A, sweep.pole_filter)
    assert report.verdict == UNSTABLE
    unstable = report.remaining[report.remaining.real > 0]
    np.testing.assert_allclose(np.sort_complex(unstable), [0.357 - 1.308j, 0.357 + 1.308j], atol=1e-3)
    assert report.max_real == pytest.approx(0.357, abs=1e-3)


def test_poles_split_into_paper_null_space_and_tracking_parts(sweep):
    """docs/architecture.md, section 3.1: eig(A) = analytic poles + {0, 0} + roots of s^2 + kd s + kp."""
    A = _set(sweep, 1.0, 2.0, 1.0, True)
    report = analyze(A, sweep.pole_filter)
    assert report.verdict == STABLE
    np.testing.assert_allclose(np.sort_complex(report.tracking), np.sort_complex(np.roots([1, KD, KP])), atol=1e-9)
    expected = np.linalg.eigvals(analytic.task_space_matrix(1.0, 2.0, 1.0, True))
    np.testing.assert_allclose(np.sort_complex(report.remaining), np.sort_complex(expected), atol=1e-9)
    assert report.structural.size == 2
    together = np.concatenate([report.tracking, report.structural, report.remaining])
    np.testing.assert_allclose(np.sort_complex(together), np.sort_complex(report.poles), atol=1e-8)


def test_structural_filter_finds_exactly_the_two_null_space_modes(sweep):
    _set(sweep, 1.0, 1.0, 1.0, True)
    N = sweep.pole_filter.structural_basis
    assert N.shape[1] == 2
    layout = sweep.loop.state_layout(sweep.context)
    # Position-only, with zero task error (x = r + q1 + q2 unchanged) and r_des = r.
    np.testing.assert_allclose(N[layout.v], 0, atol=1e-12)
    np.testing.assert_allclose(N[layout.rd_des], 0, atol=1e-12)
    np.testing.assert_allclose(N[layout.q].sum(axis=0), 0, atol=1e-12)
    np.testing.assert_allclose(N[layout.r_des], N[layout.q[:1]], atol=1e-12)
    # They are the whole null space of the task: 3 positions - 1 task dimension.
    null_y = scipy.linalg.null_space(np.ones((1, 3)))
    assert np.linalg.matrix_rank(np.hstack([N[layout.q], null_y]), tol=1e-9) == 2


def test_diagram_is_at_equilibrium_at_the_nominal_posture(sweep):
    derivatives = sweep.loop.diagram.EvalTimeDerivatives(sweep.context).CopyToVector()
    np.testing.assert_allclose(derivatives, 0.0, atol=1e-12)


def test_two_contexts_of_one_diagram_evaluate_interleaved_as_each_alone(sweep):
    """Every plant context lives in the Diagram's Context (cache entries), so two
    contexts of one Diagram do not disturb each other."""
    loop = sweep.loop
    contexts = [loop.create_context(), loop.create_context()]
    layout = loop.state_layout(contexts[0])
    rng = np.random.default_rng(7)
    for context in contexts:
        context.SetContinuousState(rng.normal(size=layout.size))
    alone = [loop.diagram.EvalTimeDerivatives(c.Clone()).CopyToVector() for c in contexts]
    assert not np.allclose(alone[0], alone[1])
    for _ in range(2):
        for context, expected in zip(contexts, alone):
            np.testing.assert_array_equal(loop.diagram.EvalTimeDerivatives(context).CopyToVector(), expected)
            contexts[0].SetTime(contexts[0].get_time() + 0.1)  # touch one between the two
