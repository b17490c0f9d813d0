"""wbimp_drake.analysis.stability: the verdict, the pole split, and Linearize."""

import numpy as np
import pytest
from numpy.testing import assert_allclose

import linear3dof_analytic as analytic
from wbimp_drake.analysis.stability import (
    MARGINAL,
    STABLE,
    UNSTABLE,
    PoleFilter,
    analyze,
    classify,
    linearize,
)


@pytest.mark.parametrize(
    "max_real, verdict",
    [(-1e-3, STABLE), (1e-3, UNSTABLE), (0.0, MARGINAL), (5e-9, MARGINAL), (-5e-9, MARGINAL)],
)
def test_classify_against_the_tolerance(max_real, verdict):
    assert classify(max_real, 1e-8) == verdict


def test_analyze_with_a_hand_made_filter():
    # z = (e, y1, y2): e' = -3 e is the tracking error; y1 is a structural zero
    # mode; y2' = 2 y2 + e decides the verdict (unstable).
    A = np.array([[-3.0, 0.0, 0.0], [0.0, 0.0, 0.0], [1.0, 0.0, 2.0]])
    pole_filter = PoleFilter(
        tracking_rows=np.array([[1.0, 0.0, 0.0]]),
        keep=np.array([[0.0], [0.0], [1.0]]),
        structural_basis=np.array([[0.0], [1.0], [0.0]]),
    )
    report = analyze(A, pole_filter)
    assert_allclose(report.tracking, [-3.0], rtol=0, atol=1e-12)
    assert_allclose(report.remaining, [2.0], rtol=0, atol=1e-12)
    assert_allclose(report.structural, [0.0], rtol=0, atol=0)
    assert_allclose(np.sort(report.poles.real), [-3.0, 0.0, 2.0], rtol=0, atol=1e-12)
    assert report.max_real == pytest.approx(2.0, abs=1e-12)
    assert report.verdict == UNSTABLE
    A[2, 2] = -0.5
    assert analyze(A, pole_filter).verdict == STABLE


def test_analyze_with_nothing_left_is_stable():
    pole_filter = PoleFilter(
        tracking_rows=np.zeros((0, 2)), keep=np.zeros((2, 0)), structural_basis=np.eye(2))
    report = analyze(np.zeros((2, 2)), pole_filter)
    assert report.max_real == -np.inf
    assert report.verdict == STABLE
    assert report.tracking.size == 0


def test_linearize_the_3dof_loop_matches_the_hand_model(linear3dof_sweep):
    sweep = linear3dof_sweep
    sweep.set_point(2.0, 0.7, True)
    A = linearize(sweep.loop, sweep.context)
    report = analyze(A, sweep.pole_filter)
    expected = np.linalg.eigvals(analytic.task_space_matrix(2.0, 0.7, 1.0, True))
    assert_allclose(np.sort_complex(report.remaining), np.sort_complex(expected), rtol=0, atol=1e-9)
    assert report.verdict == STABLE
