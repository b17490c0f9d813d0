"""impedance.damping_design (control/damping.py): D_x over the whole body, against hand
computations on the 3-DOF linear robot, its passivity on random postures of Justin and
the dissipation of eq. (25), Linearize, the fast path and bad input.

The 3-DOF robot (tests/linear3dof_analytic.py) has x = r + q1 + q2, so J = [1, 1, 1],
Lambda = 1 / (1/m_adm + J_q M_qq^-1 J_q^T) = 1 / (1/m_adm + 1) and, for one axis,
D_x = 2 xi sqrt(K Lambda).
"""

import copy
import types

import numpy as np
import pytest

from cholesky_damping import cholesky_route_damping
from impedance_at_state import LawAtState
from linear3dof_analytic import J_Q, M_QQ
from wbimp_drake import cli
from wbimp_drake.analysis.energy import analyze_run
from wbimp_drake.analysis.stability import closed_loop_poles
from wbimp_drake.common.errors import ConfigError
from wbimp_drake.control.damping import DAMPING_DESIGNS, damping_over_y, modal_damping
from wbimp_drake.control.impedance import WholeBodyImpedanceController
from wbimp_drake.control.impedance_config import ImpedanceConfig, ImpedanceLawSetup
from wbimp_drake.loop.closed_loop import build_closed_loop
from wbimp_drake.loop.simulation import simulate
from wbimp_drake.robot.config import RobotConfig
from wbimp_drake.robot.model import RobotPlants
from wbimp_drake.scenario.loading import load_scenario, preset, shipped_scenario
from wbimp_drake.scenario.schema import Scenario
from wbimp_drake.studies.reproduce.observers import base_push_run, storage_balance
from wbimp_drake.studies.reproduce.passivity import Passivity, balance_scenario

STATE = [0.1, 0.5, 0.4, 0.2, -0.1, 0.3]  # (r, q1, q2, rd, qd1, qd2) of the 3-DOF robot


def linear_config(design, stiffness=1000.0, joint_damping=(1.5, 2.5)):
    return ImpedanceConfig(stiffness=[stiffness], damping="double_diagonalization",
                           damping_ratio=0.7, damping_design=design,
                           joint_damping=list(joint_damping))


def hand_damping(design, m_adm, stiffness, joint_damping, xi=0.7):
    """D over (r, q1, q2) by hand: D_x = 2 xi sqrt(K Lambda) on the entries of
    J^T J = ones that the design applies, plus the joint damping on q."""
    Lambda = 1.0 / (1.0 / m_adm + J_Q @ np.linalg.solve(M_QQ, J_Q))
    D_x = 2 * xi * np.sqrt(stiffness * Lambda)
    entries = {"paper": [[0, 0, 0], [0, 1, 1], [0, 1, 1]],
               "whole_body": np.ones((3, 3)),
               "block": [[1, 0, 0], [0, 1, 1], [0, 1, 1]]}[design]
    return D_x * np.array(entries, dtype=float) + np.diag([0.0, *joint_damping])


def controller_torques(controller, m_adm, state):
    context = controller.CreateDefaultContext()
    controller.get_m_adm_input_port().FixValue(context, [m_adm])
    controller.get_rdd_des_input_port().FixValue(context, [0.0])
    controller.get_state_input_port().FixValue(context, state)
    return np.concatenate([controller.get_tau_virt_output_port().Eval(context),
                           controller.get_tau_q_output_port().Eval(context)])


@pytest.mark.parametrize("design", DAMPING_DESIGNS)
@pytest.mark.parametrize("m_adm", [0.5, 7.5])
def test_the_controller_damps_as_the_hand_computation(design, m_adm):
    """tau_virt and tau_q at a moving state less the same state at rest are -D yd,
    D by hand: the base rows reach the admittance through tau_virt."""
    joint_damping = (1.5, 2.5)
    controller = WholeBodyImpedanceController(RobotPlants(RobotConfig()),
                                              linear_config(design, joint_damping=joint_damping))
    moving = controller_torques(controller, m_adm, STATE)
    resting = controller_torques(controller, m_adm, STATE[:3] + [0.0, 0.0, 0.0])
    expected = hand_damping(design, m_adm, 1000.0, joint_damping)
    np.testing.assert_allclose(moving - resting, -expected @ STATE[3:], rtol=1e-12, atol=1e-12)
    if design != "paper":  # the base gets damping from D_x
        assert abs(moving[0] - resting[0]) > 1.0


def test_damping_over_y_against_the_cholesky_route():
    """damping_over_y's whole-body matrix is J^T D_x J + diag(0, joint damping), D_x
    the textbook double diagonalization of Lambda = (J Mbar^-1 J^T)^-1."""
    rng = np.random.default_rng(3)
    nr, n = 3, 13
    J = rng.standard_normal((6, n))
    B = rng.standard_normal((n, n))
    Mbar_inv = np.linalg.inv(B @ B.T / n + 0.5 * np.eye(n))
    inner = J @ Mbar_inv @ J.T
    stiffness = rng.uniform(50.0, 1000.0, 6)
    joint = rng.uniform(1.0, 3.0, n - nr)
    D_x = modal_damping(inner, stiffness, 0.7)
    textbook = cholesky_route_damping(np.linalg.inv(inner), np.diag(stiffness), 0.7)
    np.testing.assert_allclose(D_x, textbook, rtol=1e-9, atol=1e-9)
    whole = damping_over_y(D_x, J, joint, nr, DAMPING_DESIGNS.index("whole_body"))
    np.testing.assert_allclose(whole, J.T @ textbook @ J + np.diag(np.r_[np.zeros(nr), joint]),
                               rtol=1e-9, atol=1e-9)
    block = damping_over_y(D_x, J, joint, nr, DAMPING_DESIGNS.index("block"))
    np.testing.assert_allclose(block[:nr, nr:], 0.0)
    np.testing.assert_allclose(block[:nr, :nr], whole[:nr, :nr], rtol=1e-14)
    np.testing.assert_allclose(block[nr:, nr:], whole[nr:, nr:], rtol=1e-14)


# --- passivity: the loop's whole damping stays positive definite ---------------------


def total_damping(at_state, d_adm, design, flip=1.0):
    """yd^T D_total yd, the dissipation of eq. (25): the design's damping over y plus
    D_adm on the base. ``flip`` = -1 breaks the design (D_x with the wrong sign)."""
    _, (inner_values, _) = at_state.task_space()
    D_x = flip * modal_damping(inner_values, at_state.stiffness, at_state.setup.damping_ratio)
    D = damping_over_y(D_x, at_state.task_jacobian(), at_state.joint_damping, at_state.setup.nr,
                       DAMPING_DESIGNS.index(design))
    D[: len(d_adm), : len(d_adm)] += np.diag(d_adm)
    return D


def smallest_damping_eigenvalues(design, flip=1.0, count=12, seed=7):
    """The smallest eigenvalue of the symmetric part of D_total on random postures of
    Justin (nominal +/- 0.4 rad per joint), at Table 3's gains."""
    scenario = preset("justin")
    scenario.impedance.damping_design = design
    plants = RobotPlants(scenario.robot)
    model = plants.model
    rng = np.random.default_rng(seed)
    found = []
    for _ in range(count):
        q = np.array(model.posture, dtype=float)
        q[model.num_base:] += rng.uniform(-0.4, 0.4, q.size - model.num_base)
        x = np.concatenate([q, rng.standard_normal(q.size)])
        at_state = LawAtState(plants, scenario.impedance, x, m_adm=scenario.admittance.mass)
        D = total_damping(at_state, np.asarray(scenario.admittance.damping), design, flip)
        found.append(np.linalg.eigvalsh(0.5 * (D + D.T)).min())
    return np.array(found)


@pytest.mark.parametrize("design", DAMPING_DESIGNS)
def test_the_total_damping_is_positive_definite_on_random_postures(design):
    assert smallest_damping_eigenvalues(design).min() > 0.0


def test_a_design_with_the_wrong_sign_is_caught():
    """The same check on D_x with its sign flipped: not positive definite."""
    assert smallest_damping_eigenvalues("whole_body", flip=-1.0).min() < 0.0


# --- Linearize: the TCP pair of the 3-DOF robot gets exactly xi ----------------------


def linear_scenario(design, d_adm):
    scenario = preset("linear3dof")
    scenario.admittance.mass, scenario.admittance.damping = [2.0], [d_adm]
    scenario.impedance = linear_config(design, stiffness=50.0, joint_damping=(1e-9, 1e-9))
    return scenario


def tcp_pair(scenario):
    """The remaining pole with the largest |Im s| of the Linearized loop."""
    loop = build_closed_loop(scenario)
    report = closed_loop_poles(loop, loop.create_context())
    return report.remaining[np.argmax(report.remaining.imag)]


def test_linearize_gives_the_tcp_pair_the_design_ratio():
    """Whole-body damping without D_adm and joint damping: the TCP obeys
    Lambda x~'' + D_x x~' + K x~ = 0 exactly, a pair of zeta = xi and |s| = sqrt(K / Lambda);
    the paper's design damps it less (the base adds no D_x)."""
    pole = tcp_pair(linear_scenario("whole_body", 0.0))
    Lambda = 1.0 / (1.0 / 2.0 + 1.0)
    np.testing.assert_allclose(abs(pole), np.sqrt(50.0 / Lambda), rtol=1e-6)
    np.testing.assert_allclose(-pole.real / abs(pole), 0.7, rtol=1e-6)
    paper = tcp_pair(linear_scenario("paper", 0.0))
    assert -paper.real / abs(paper) < 0.6


# --- the fast path applies the option --------------------------------------------------


def test_the_fast_path_runs_as_the_drake_loop_with_whole_body_damping():
    scenario = load_scenario(shipped_scenario("justin_e1.yaml"))
    scenario.impedance.damping_design = "whole_body"
    scenario.simulation.duration = 0.8
    drake = simulate(scenario, fast=False)
    fast = simulate(scenario)
    assert np.abs(drake.q - drake.q[0]).max() > 1e-4
    np.testing.assert_allclose(fast.q, drake.q, rtol=0, atol=1e-12)
    np.testing.assert_allclose(fast.rd_des, drake.rd_des, rtol=0, atol=1e-9)
    paper = load_scenario(shipped_scenario("justin_e1.yaml"))
    paper.simulation.duration = 0.8
    assert np.abs(simulate(paper).q - fast.q).max() > 1e-6  # the option changes the run


# --- bad input ---------------------------------------------------------------------


@pytest.mark.parametrize("change, message", [
    ({"damping_design": "full"},
     r"^impedance.damping_design must be one of paper, whole_body, block, got 'full'$"),
    ({"damping_design": "whole_body", "damping": "constant"},
     r"^impedance.damping_design 'whole_body' needs impedance.damping: double_diagonalization"),
])
def test_bad_damping_design(change, message):
    with pytest.raises(ConfigError, match=message):
        ImpedanceConfig(**change).validate()


@pytest.mark.parametrize("value, expected", [
    ("sideways", "impedance.damping_design must be one of paper, whole_body, block, got 'sideways'"),
    ("block", "impedance.damping_design 'block' needs impedance.damping: double_diagonalization"),
])
def test_a_bad_damping_design_in_yaml_is_one_line(tmp_path, capsys, value, expected):
    path = tmp_path / "bad.yaml"
    path.write_text(f"extends: linear3dof\nimpedance:\n  damping_design: {value}\n")
    out = tmp_path / "out"
    code = cli.main(["run", str(path), "--out", str(out)])
    err = capsys.readouterr().err
    assert code == 2, err
    assert err.count("\n") == 1 and "Traceback" not in err and expected in err, err
    assert not out.exists()


def test_the_setup_carries_the_design():
    model = RobotPlants(RobotConfig()).model
    for index, design in enumerate(DAMPING_DESIGNS):
        assert ImpedanceLawSetup.from_config(model, linear_config(design)).damping_design == index
    assert ImpedanceLawSetup.from_config(model, ImpedanceConfig()).damping_design == 0


@pytest.mark.parametrize("design", DAMPING_DESIGNS)
def test_the_dissipation_of_eq_25_is_the_designs(design):
    """analysis/energy.py's yd^T Dbar yd with the design's D over (rd_des, qd), by hand."""
    scenario = Scenario()
    scenario.admittance.mass, scenario.admittance.damping = [2.0], [4.0]
    scenario.impedance = linear_config(design, stiffness=3.0, joint_damping=(0.5, 2.0))
    posture = np.array(scenario.robot.posture) + [0.1, -0.05, 0.2]
    yd = np.array([0.7, 0.4, -0.3])  # (rd_des, qd)
    log = types.SimpleNamespace(time=np.array([0.0]), q=posture[None],
                                v=np.r_[9.0, yd[1:]][None],  # the plant's rd is not used
                                rd_des=yd[None, :1], tcp_des=np.zeros((1, 7)),
                                push_force=np.zeros((1, 3)))
    run = analyze_run(scenario, log)
    expected = 4.0 * yd[0] ** 2 + yd @ hand_damping(design, 2.0, 3.0, (0.5, 2.0)) @ yd
    np.testing.assert_allclose(run.dissipation, [expected], rtol=1e-12)


def test_the_storage_balance_holds_with_whole_body_damping():
    """Sect. 4.2's balance (25) along Justin pushed at the TCP (the passivity section's
    run) with whole-body damping: to 1 % of the largest V (0.08 % measured). Counted
    with the paper's dissipation instead, the base's share of yd^T D yd is missing."""
    scenario = balance_scenario(Passivity(), 0.0, True)
    scenario.impedance.damping_design = "whole_body"
    run = base_push_run(scenario)
    residual, peak = storage_balance(scenario, run)
    assert np.abs(residual).max() < 0.01 * peak
    paper = copy.deepcopy(scenario)
    paper.impedance.damping_design = "paper"
    wrong, _ = storage_balance(paper, run)
    assert np.abs(wrong).max() > 0.05 * peak
