"""The claims of Sect. 3.5 on the 3-DOF robot, for all parameters (hypothesis)."""

import functools

from hypothesis import given
from hypothesis import strategies as st

import linear3dof_analytic as analytic
from wbimp_drake.analysis.admittance_sweep import AdmittanceSweep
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


def _apparent_inertia(scenario, m_adm, compensation):
    """The closed loop's inertia with the admittance (Sect. 3.5 and 4.1): the base obeys
    M_adm rdd = ..., the upper body M_qr rdd + M_qq qdd = tau_q + ...; the compensation
    tau_comp = M_qr rdd + ... removes M_qr from the upper body's row."""
    import numpy as np

    from wbimp_drake.robot.model import RobotPlants

    plants = RobotPlants(scenario.robot)
    plant, nr = plants.float_plant, plants.model.num_base
    context = plant.CreateDefaultContext()
    plant.SetPositions(context, plants.model.posture)
    M = plant.CalcMassMatrix(context)
    apparent = M.copy()
    apparent[:nr, :nr] = np.diag(m_adm)
    apparent[:nr, nr:] = 0.0  # the admittance does not feel the upper body
    if compensation:
        apparent[nr:, :nr] = 0.0
    return apparent


def _min_symmetric_eigenvalue(matrix):
    import numpy as np

    return float(np.linalg.eigvalsh(0.5 * (matrix + matrix.T)).min())


def test_the_overall_inertia_is_positive_definite_only_with_compensation():
    """Sect. 3.5: "the resulting inertia matrix is positive definite, while this is not
    the case if the coupling M_qr is uncompensated" (also Sect. 4.1: compensation makes
    it symmetric again). Checked where the uncompensated loop is unstable: Fig. 4's
    small-admittance corner of the 3-DOF robot and E3's admittance on Justin."""
    import numpy as np

    from wbimp_drake.scenario.loading import load_scenario, preset, shipped_scenario

    linear = preset("linear3dof")
    justin = load_scenario(shipped_scenario("justin_e3.yaml"))
    for scenario, m_adm in ((linear, [0.1]), (justin, justin.admittance.mass)):
        without = _apparent_inertia(scenario, m_adm, compensation=False)
        with_compensation = _apparent_inertia(scenario, m_adm, compensation=True)
        assert np.abs(without - without.T).max() > 1.0  # M_qr of kg
        assert _min_symmetric_eigenvalue(without) < -0.1, scenario.description
        np.testing.assert_allclose(with_compensation, with_compensation.T, rtol=0, atol=1e-12)
        assert _min_symmetric_eigenvalue(with_compensation) > 0, scenario.description
    assert _report(0.1, 0.1, 1.0, compensation=False).verdict == UNSTABLE
    # Indefinite also at Table 3's admittance, which is stable without compensation: the
    # remark names the risk, it does not decide stability.
    table3 = load_scenario(shipped_scenario("justin.yaml"))
    assert _min_symmetric_eigenvalue(_apparent_inertia(table3, table3.admittance.mass, False)) < -0.1
