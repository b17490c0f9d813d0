"""Which closed-loop modes move the TCP (analysis/modes.py)."""

import numpy as np
import pytest
from numpy.testing import assert_allclose

import linear3dof_analytic as analytic
from wbimp_drake.analysis.modes import (
    modes_of, sweep_modes, tcp_modes, tcp_share, whole_body_inertia, with_stiffness_exponents)


def oscillator(m, d, k):
    """x' = v, m v' = -k x - d v."""
    return np.array([[0.0, 1.0], [-k / m, -d / m]])


@pytest.mark.parametrize("m, d, k", [(2.0, 1.0, 8.0), (0.5, 0.3, 40.0)])
def test_a_mass_spring_damper_is_one_tcp_mode_with_its_known_damping_ratio(m, d, k):
    (mode,) = modes_of(oscillator(m, d, k), [1], np.eye(1), np.array([[m]]))
    assert mode.zeta == pytest.approx(d / (2.0 * np.sqrt(k * m)), rel=1e-12)
    assert mode.omega == pytest.approx(np.sqrt(k / m), rel=1e-12)
    assert mode.tcp_share == pytest.approx(1.0, rel=1e-12) and mode.moves_tcp


def test_two_uncoupled_oscillators_the_tcp_on_the_first():
    """z = (x1, x2, v1, v2), the TCP at x1: the first pair carries all of its energy
    at the TCP, the second none."""
    A = np.zeros((4, 4))
    A[0:2, 2:4] = np.eye(2)
    A[2:4, 0:2] = np.diag([-4.0, -25.0])  # k / m of (1 kg, 4 N/m) and (2 kg, 50 N/m)
    A[2:4, 2:4] = np.diag([-0.4, -0.5])   # d / m of 0.4 kg/s and 1 kg/s
    modes = modes_of(A, [2, 3], np.array([[1.0, 0.0]]), np.diag([1.0, 2.0]))
    by_omega = sorted(modes, key=lambda mode: mode.omega)
    assert [mode.omega for mode in by_omega] == pytest.approx([2.0, 5.0])
    assert [mode.zeta for mode in by_omega] == pytest.approx([0.4 / (2 * 2.0), 1.0 / (2 * np.sqrt(100.0))])
    assert [mode.tcp_share for mode in by_omega] == pytest.approx([1.0, 0.0], abs=1e-12)
    assert tcp_modes(modes) == [by_omega[0]]
    heavy = modes_of(oscillator(1.0, 1.98, 1.0), [1], np.eye(1), np.eye(1))  # zeta 0.99
    assert heavy[0].moves_tcp and tcp_modes(heavy) == []


def test_the_share_is_at_most_one_and_the_inertia_is_eq_20s():
    rng = np.random.default_rng(3)
    L = rng.normal(size=(5, 5))
    M = L @ L.T + 5 * np.eye(5)
    Mbar = whole_body_inertia(M, [3.0, 1.5])
    assert_allclose(Mbar[:2, :2], np.diag([3.0, 1.5]))
    assert_allclose(Mbar[:2, 2:], 0.0) and assert_allclose(Mbar[2:, :2], 0.0)
    assert_allclose(Mbar[2:, 2:], M[2:, 2:])
    J = rng.normal(size=(2, 5))
    shares = [tcp_share(rng.normal(size=5) + 1j * rng.normal(size=5), J, Mbar) for _ in range(50)]
    assert 0.0 <= min(shares) and max(shares) <= 1.0 + 1e-12
    # A velocity that the task's inertia-weighted directions span is all TCP.
    assert tcp_share(np.linalg.solve(Mbar, J.T) @ [1.0, -2.0], J, Mbar) == pytest.approx(1.0)


def test_the_3dof_loops_modes_against_the_hand_model(linear3dof_sweep):
    """With compensation the 3-DOF loop is Mbar ydd + Dbar yd = -K J^T x~ with
    Mbar = diag(m_adm, M_qq), x~ = r + q1 + q2: its poles and TCP shares from the
    hand model (tests/linear3dof_analytic.py) in (x~, rd, qd1, qd2)."""
    m_adm, d_adm = 2.0, 0.7
    modes = sweep_modes(linear3dof_sweep, m_adm, d_adm, True)
    Mbar = np.diag([m_adm, 0.0, 0.0])
    Mbar[1:, 1:] = analytic.M_QQ
    expected = modes_of(analytic.task_space_matrix(m_adm, d_adm, 1.0, True), [1, 2, 3],
                        np.array([[1.0, 1.0, 1.0]]), Mbar)
    assert len(modes) == len(expected)
    for mode, hand in zip(sorted(modes, key=lambda m: (m.pole.real, m.pole.imag)),
                          sorted(expected, key=lambda m: (m.pole.real, m.pole.imag))):
        assert mode.pole == pytest.approx(hand.pole, abs=1e-9)
        assert mode.tcp_share == pytest.approx(hand.tcp_share, abs=1e-9)


@pytest.fixture(scope="module")
def justin_modes():
    from wbimp_drake.analysis.admittance_sweep import AdmittanceSweep
    from wbimp_drake.studies.reproduce.shipped import scenario_file

    sweep = AdmittanceSweep(scenario_file("justin.yaml"))
    return {compensation: with_stiffness_exponents(sweep, 7.5, 24.0, compensation)
            for compensation in (True, False)}


def test_on_justin_the_modes_that_move_the_tcp_are_the_ones_its_stiffness_moves(justin_modes):
    """Table 3 with compensation: every oscillating pair (zeta < 0.95) that carries
    most of its kinetic energy at the TCP has |s| growing as about sqrt(K) (exponent
    1/2 for a pure spring mode; measured 0.47-0.64), and the torso-posture pair (-0.99 +/- 1.74j, zeta 0.50) neither moves the TCP nor
    moves with K."""
    modes = justin_modes[True]
    by_share = tcp_modes(modes)
    assert len(by_share) == 5
    for mode in by_share:
        assert mode.set_by_stiffness and 0.35 < mode.stiffness_exponent < 0.7
    posture = min(modes, key=lambda mode: abs(mode.pole - (-0.994 + 1.736j)))
    assert posture.pole == pytest.approx(-0.994 + 1.736j, abs=0.01)
    assert posture.tcp_share < 0.01 and abs(posture.stiffness_exponent) < 0.01
    assert posture not in tcp_modes(modes, by="stiffness")


def test_on_justin_the_slowest_tcp_mode_is_damped_far_below_the_design(justin_modes):
    """The slowest TCP pair with compensation is -4.30 +/- 16.87j, zeta 0.25 against
    the design's 0.7; without compensation, the slowest pair the stiffness moves is
    -0.72 +/- 12.47j, zeta 0.058 (most of its kinetic energy is off the TCP)."""
    slowest = tcp_modes(justin_modes[True])[0]
    assert slowest.pole == pytest.approx(-4.305 + 16.865j, abs=0.01)
    assert slowest.zeta == pytest.approx(0.247, abs=0.002)
    off = tcp_modes(justin_modes[False], by="stiffness")[0]
    assert off.pole == pytest.approx(-0.721 + 12.475j, abs=0.01)
    assert off.zeta == pytest.approx(0.058, abs=0.002) and not off.moves_tcp
