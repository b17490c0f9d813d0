"""The claims of Sect. 3.5 on the 3-DOF robot, for all parameters (hypothesis)."""

import functools

from hypothesis import given
from hypothesis import strategies as st

import linear3dof_analytic as analytic
from wbimp_drake.analysis.polemap import AdmittanceSweep
from wbimp_drake.scenario.schema import Scenario
from wbimp_drake.analysis.stability import STABLE, UNSTABLE, analyze, linearize

positive = st.floats(min_value=1e-2, max_value=1e2, allow_nan=False, allow_infinity=False)


@functools.lru_cache(maxsize=None)
def _sweep():
    return AdmittanceSweep(Scenario())


def _report(m_adm, d_adm, stiffness, compensation):
    sweep = _sweep()
    sweep.set_point(m_adm, d_adm, compensation)
    controller = sweep.loop.controller
    controller.set_stiffness(controller.GetMyMutableContextFromRoot(sweep.context), [stiffness])
    return analyze(linearize(sweep.loop, sweep.context), sweep.pole_filter)


@given(m_adm=positive, d_adm=positive, stiffness=positive)
def test_with_compensation_every_admittance_is_stable(m_adm, d_adm, stiffness):
    report = _report(m_adm, d_adm, stiffness, compensation=True)
    assert report.verdict == STABLE, (m_adm, d_adm, stiffness, report.remaining)
    assert report.structural.size == 2


@given(m_adm=positive, d_adm=positive, stiffness=positive, compensation=st.booleans())
def test_diagram_verdict_agrees_with_the_hand_model(m_adm, d_adm, stiffness, compensation):
    report = _report(m_adm, d_adm, stiffness, compensation)
    expected = analytic.max_real(m_adm, d_adm, stiffness, compensation)
    assert abs(report.max_real - expected) <= 1e-7 * max(1.0, abs(expected))


def test_without_compensation_the_known_point_is_unstable():
    assert _report(0.1, 0.1, 1.0, compensation=False).verdict == UNSTABLE
    assert _report(0.1, 0.1, 1.0, compensation=True).verdict == STABLE


@given(stiffness=positive)
def test_without_compensation_small_admittances_are_unstable_for_every_stiffness(stiffness):
    # docs/architecture.md, section 5: an unstable region at small m_adm and d_adm
    # exists for every K > 0.
    scale = min(1.0, stiffness) * 1e-2
    report = _report(scale, scale, stiffness, compensation=False)
    assert report.verdict == UNSTABLE, (stiffness, report.remaining)
