"""wbimp_drake.analysis.energy: eq. (24)'s energy and (25)'s balance on the 3-DOF robot,
against the hand model of tests/linear3dof_analytic.py."""

import types

import numpy as np
import pytest
from numpy.testing import assert_allclose

import linear3dof_analytic as analytic
from wbimp_drake.analysis.energy import analyze_run
from wbimp_drake.scenario.schema import Scenario


@pytest.fixture(scope="module")
def scenario():
    scenario = Scenario()
    scenario.impedance.stiffness = [3.0]
    scenario.impedance.joint_damping = [0.5, 2.0]
    scenario.admittance.mass = [2.0]
    scenario.admittance.damping = [4.0]
    return scenario


def _log(q, v, rd_des, tcp_des, push_force):
    return types.SimpleNamespace(time=np.arange(len(q)) * 0.1, q=np.array(q), v=np.array(v),
                                 rd_des=np.array(rd_des), tcp_des=np.array(tcp_des),
                                 push_force=np.array(push_force))


def test_energy_terms_by_hand(scenario):
    posture = np.array(scenario.robot.posture)
    at_rest = analyze_run(scenario, _log([posture], [np.zeros(3)], [[0.0]],
                                         [np.zeros(3)], [np.zeros(3)]))
    p0 = at_rest.tcp_position[0]
    # x = r + q1 + q2 moves the TCP along world x.
    dq = np.array([0.1, -0.05, 0.2])
    qd = np.array([0.4, -0.3])
    rd_des = 0.7
    target = p0 + np.array([0.05, 0.0, 0.0])
    force = np.array([2.0, 0.0, 0.0])
    run = analyze_run(scenario, _log([posture, posture + dq],
                                     [np.zeros(3), np.r_[9.0, qd]],  # the plant's rd is not used
                                     [[0.0], [rd_des]], [p0, target], [np.zeros(3), force]))
    error = dq.sum() - 0.05
    assert_allclose(run.tcp_position[1], p0 + [dq.sum(), 0.0, 0.0], rtol=0, atol=1e-12)
    assert_allclose(run.tcp_error, [0.0, abs(error)], rtol=0, atol=1e-12)
    kinetic = 0.5 * 2.0 * rd_des**2 + 0.5 * qd @ analytic.M_QQ @ qd
    assert_allclose(run.kinetic, [0.0, kinetic], rtol=1e-12, atol=1e-15)
    assert_allclose(run.potential, [0.0, 0.5 * 3.0 * error**2], rtol=1e-12, atol=1e-15)
    assert_allclose(run.storage, run.kinetic + run.potential, rtol=0, atol=0)
    dissipation = 4.0 * rd_des**2 + 0.5 * qd[0] ** 2 + 2.0 * qd[1] ** 2
    assert_allclose(run.dissipation, [0.0, dissipation], rtol=1e-12, atol=1e-15)
    # Only the upper body's share of the push does work: J_q qd . F.
    assert_allclose(run.external_power, [0.0, analytic.J_Q @ qd * 2.0], rtol=1e-12, atol=1e-15)
    assert_allclose(run.power_balance, run.external_power - run.dissipation, rtol=0, atol=0)
    assert set(run.arrays()) == {"time", "tcp_position", "tcp_error", "kinetic", "potential",
                                 "storage", "external_power", "dissipation"}
