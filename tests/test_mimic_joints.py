"""URDF <mimic> joints as couplings of the plant (robot/mimic_joints.py), on a
fixture arm whose elbow mimics the shoulder pitch (q_e = -0.5 q_s + 0.4) and whose
right finger mimics the left (q_r = -q_l)."""

import numpy as np
import pytest

from test_robot_parsing import fixture_robot, fixture_scenario
from wbimp_drake.analysis.polemap import compute_polemap
from wbimp_drake.common.errors import ConfigError
from wbimp_drake.loop.simulation import simulate
from wbimp_drake.robot import parsing
from wbimp_drake.robot.couplings import coupling_error, joint_couplings
from wbimp_drake.robot.mimic_joints import on_root_leaders
from wbimp_drake.robot.model import RobotPlants
from wbimp_drake.robot.model_file import Mimic
from wbimp_drake.scenario.schema import GridConfig

POSTURE = {"shoulder_pitch_joint": 0.6, "wrist_joint": 0.3, "finger_left_joint": 0.02}
# Plant coordinates: base x, y, yaw | shoulder yaw, shoulder pitch, elbow, wrist, fingers l, r.
PITCH, ELBOW, WRIST, LEFT, RIGHT = 4, 5, 6, 7, 8


def mimic_robot(**fields):
    return fixture_robot("two_mimics", **{"locked_joints": [], "posture_by_joint": dict(POSTURE), **fields})


@pytest.fixture(scope="module")
def plants():
    return RobotPlants(mimic_robot())


def test_each_mimic_is_a_coupling_of_the_continuous_plant(plants):
    model, plant = plants.model, plants.float_plant
    assert plant.time_step() == 0.0 and plant.num_constraints() == 0
    assert model.joint_names[3:] == ("shoulder_yaw_joint", "shoulder_pitch_joint", "wrist_joint",
                                     "finger_left_joint")
    assert model.coupled.tolist() == [ELBOW, RIGHT]
    S = model.coupling_matrix
    np.testing.assert_array_equal(S[ELBOW], np.eye(7)[4] * -0.5)
    np.testing.assert_array_equal(S[RIGHT], -np.eye(7)[6])
    # Followers take no motor torque: no torque limit either.
    assert model.torque_limits.size == model.num_upper == 4


def test_the_rest_posture_is_the_mimic_plus_the_springs_deflection(plants):
    """q_e = -0.5 q_s + 0.4 + tau_g,e / k and q_r = -q_l + tau_g,r / k: the mechanism's
    spring holds the follower's gravity load (tau_g on the mimic, to first order)."""
    model, plant = plants.model, plants.float_plant
    q = model.posture
    on_mimic = q.copy()
    on_mimic[ELBOW], on_mimic[RIGHT] = -0.5 * q[PITCH] + 0.4, -q[LEFT]
    context = plant.CreateDefaultContext()
    plant.SetPositions(context, on_mimic)
    tau_g = plant.CalcGravityGeneralizedForces(context)
    k = np.array([c.stiffness for c in model.config.couplings])
    x = np.concatenate([q, np.zeros(model.num_velocities)])
    phi = coupling_error(model, x)
    np.testing.assert_allclose(phi, tau_g[[ELBOW, RIGHT]] / k, rtol=1e-12, atol=1e-15)
    assert q[ELBOW] == pytest.approx(-0.5 * 0.6 + 0.4 + phi[0], abs=1e-15)
    assert abs(phi[0]) > 1e-5  # the elbow carries the forearm


def test_the_mechanisms_force_vanishes_on_the_mimic_and_pulls_back_off_it(plants):
    model = plants.model
    system = joint_couplings(model)
    context = system.CreateDefaultContext()
    q, v = model.posture.copy(), np.zeros(model.num_velocities)
    q[ELBOW], q[RIGHT] = -0.5 * q[PITCH] + 0.4, -q[LEFT]
    system.get_input_port().FixValue(context, np.concatenate([q, v]))
    np.testing.assert_allclose(system.get_output_port().Eval(context), 0.0, atol=1e-10)
    q[ELBOW] += 0.01
    system.get_input_port().FixValue(context, np.concatenate([q, v]))
    force = system.get_output_port().Eval(context)  # on the plant's upper coordinates
    k = model.config.couplings[0].stiffness
    # -(k phi) dphi/dq with dphi/dq = +1 on the elbow, +0.5 on the shoulder pitch.
    np.testing.assert_allclose(force[[PITCH - 3, ELBOW - 3]], [-0.5 * k * 0.01, -k * 0.01], rtol=1e-9)


def test_pole_map_and_both_simulation_paths_hold_the_mimics(plants):
    scenario = fixture_scenario(mimic_robot())
    scenario.impedance.joint_damping = [1.0, 1.0, 0.3, 0.5]
    scenario.polemap.m_adm = GridConfig(lo=0.5, hi=20.0, n=3, log=True)
    scenario.polemap.d_adm = GridConfig(lo=1.0, hi=50.0, n=3, log=True)
    polemap = compute_polemap(scenario, show_progress=False)
    assert polemap.unstable_share(True) == 0.0 and polemap.unstable_share(False) > 0.0
    scenario.push.force = [10.0, 0.0, 0.0]
    scenario.push.start, scenario.push.duration, scenario.push.ramp = 0.02, 0.1, 0.02
    scenario.simulation.duration = 0.2
    fast, drake = simulate(scenario, fast=True), simulate(scenario, fast=False)
    assert (fast.path, drake.path) == ("fast", "drake")
    for log in (fast, drake):
        assert not log.diverged and np.all(np.isfinite(log.q))
        assert np.ptp(log.q[:, PITCH]) > 1e-4  # the push moves the arm
        phi = [coupling_error(plants.model, np.concatenate([q, v])) for q, v in zip(log.q, log.v)]
        # The springs hold the mimics to 1.5 mrad / 0.1 mm (0.9 mrad at rest, under gravity).
        assert np.max(np.abs(phi)) < 2e-3
    np.testing.assert_allclose(fast.q, drake.q, rtol=0, atol=1e-6)


def test_locking_a_leader_locks_its_followers_where_the_mimic_puts_them():
    posture = dict(POSTURE, finger_left_joint=0.03)
    plants = RobotPlants(mimic_robot(locked_joints=["finger_left_joint"], posture_by_joint=posture))
    locked = dict(parsing.load_report(plants.config).locked_joints)
    assert locked == {"finger_left_joint": 0.03, "finger_right_joint": -0.03}
    plant = plants.float_plant
    context = plant.CreateDefaultContext()
    X_HF = plant.CalcRelativeTransform(
        context, plant.GetFrameByName("hand"), plant.GetFrameByName("finger_right"))
    np.testing.assert_allclose(X_HF.translation(), [0.0, -0.02 - 0.03, 0.06], atol=1e-15)
    assert plants.model.coupled.tolist() == [ELBOW]


def test_locking_a_follower_without_its_leader_is_one_line():
    with pytest.raises(ConfigError, match=(
            r"^robot.locked_joints: 'finger_right_joint' mimics 'finger_left_joint'; "
            r"lock 'finger_left_joint' instead \(its followers are locked with it\)$")):
        RobotPlants(mimic_robot(locked_joints=["finger_right_joint"]))


def test_the_load_report_says_what_became_of_each_mimic(plants):
    warnings = parsing.load_report(plants.config).warnings
    assert any(w.startswith("<mimic>: joint 'elbow_joint' follows 'shoulder_pitch_joint' as "
                            "q = -0.5 q_leader + 0.4: a coupling of the plant") for w in warnings)
    assert any("'finger_right_joint' follows 'finger_left_joint' as q = -1 q_leader + 0" in w
               for w in warnings)


def test_mimic_chains_compose_and_cycles_are_refused():
    chain = (Mimic("c", "b", 2.0, 0.1), Mimic("b", "a", -0.5, 0.3))
    composed = on_root_leaders(chain)
    # c = 2 (-0.5 a + 0.3) + 0.1 = -a + 0.7
    assert composed["c"] == Mimic("c", "a", -1.0, 0.7)
    assert composed["b"] == chain[1]
    cycle = r"^robot.model: the <mimic> joints a, b follow each other in a cycle$"
    with pytest.raises(ConfigError, match=cycle):
        on_root_leaders((Mimic("a", "b"), Mimic("b", "a")))


def test_a_scenario_coupling_for_a_follower_replaces_its_mimic():
    from wbimp_drake.robot.config import JointCouplingConfig

    own = JointCouplingConfig(joint="elbow_joint", leaders=["shoulder_pitch_joint"], ratios=[-0.5],
                              offset=0.4, stiffness=1000.0, damping=10.0)
    plants = RobotPlants(mimic_robot(couplings=[own]))
    model, plant = plants.model, plants.float_plant
    assert [(c.joint, c.stiffness) for c in model.config.couplings][0] == ("elbow_joint", 1000.0)
    assert [c.joint for c in model.config.couplings] == ["elbow_joint", "finger_right_joint"]
    # The mimic's own gains: critically damped at 300 rad/s on the inertia of the
    # coupling error q_r + q_l at the posture, 1 / (g M^-1 g^T) with g = e_r + e_l.
    context = plant.CreateDefaultContext()
    plant.SetPositions(context, _plant_posture(plant))
    gradient = np.zeros(plant.num_velocities())
    gradient[[LEFT, RIGHT]] = 1.0
    inertia = 1.0 / (gradient @ np.linalg.solve(plant.CalcMassMatrix(context), gradient))
    assert 0.01 < inertia < 0.1  # the fingers, lighter than their 0.2 kg each: the wrist yields
    finger = model.config.couplings[1]
    assert (finger.stiffness, finger.damping) == pytest.approx(
        (inertia * 300.0 * 300.0, 2.0 * inertia * 300.0), rel=1e-12)


def _plant_posture(plant):
    """POSTURE in the plant's order, 0 elsewhere (the followers too)."""
    q = np.zeros(plant.num_positions())
    for name, value in POSTURE.items():
        q[plant.GetJointByName(name).position_start()] = value
    return q
