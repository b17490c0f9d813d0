"""Two stock arms of example-robot-data on a planar base, from YAML only: Panda,
whose fingers <mimic> each other, and UR5, whose URDF welds it to `world`."""

import numpy as np
import pytest

from robot_runs import short_run_summary
from wbimp_drake.analysis.polemap import compute_polemap
from wbimp_drake.robot import parsing
from wbimp_drake.robot.model import RobotPlants
from wbimp_drake.scenario.loading import load_scenario, shipped_scenario
from wbimp_drake.scenario.schema import GridConfig

# Grids of 3 x 3 that reach into each uncompensated unstable region
# (Panda's is small: m_adm 2-4 kg at the lightest damping).
COARSE = {
    "panda.yaml": (GridConfig(lo=1.0, hi=3.0, n=3), GridConfig(lo=1.0, hi=30.0, n=3, log=True)),
    "ur5.yaml": (GridConfig(lo=1.0, hi=30.0, n=3, log=True), GridConfig(lo=1.0, hi=30.0, n=3, log=True)),
}


@pytest.mark.parametrize("name", sorted(COARSE))
def test_compensated_map_is_stable_and_the_uncompensated_is_not(name):
    scenario = load_scenario(shipped_scenario(name))
    scenario.polemap.m_adm, scenario.polemap.d_adm = COARSE[name]
    polemap = compute_polemap(scenario, show_progress=False)
    assert polemap.unstable_share(True) == 0.0
    assert polemap.unstable_share(False) > 0.0


# Short runs: the motion and the push start at once.
SHORT = {
    "panda_e1.yaml": ["tcp_motion.start=0.02", "tcp_motion.duration=0.2"],
    "ur5_e2.yaml": ["push.start=0.02", "push.duration=0.2", "push.ramp=0.05"],
}


@pytest.mark.parametrize("name", sorted(SHORT))
def test_their_experiments_run(tmp_path, capsys, name):
    summary = short_run_summary(tmp_path / "run", capsys, name, SHORT[name])
    assert summary["all_finite"] and not summary["diverged"]


def test_pandas_fingers_lock_together_or_move_as_a_coupling():
    robot = load_scenario(shipped_scenario("panda.yaml")).robot
    locked = RobotPlants(robot)
    assert dict(parsing.load_report(robot).locked_joints) == {
        "panda_finger_joint1": 0.0, "panda_finger_joint2": 0.0}
    assert not locked.model.has_couplings()
    robot.locked_joints = []
    robot.posture_by_joint["panda_finger_joint1"] = 0.03
    moving = RobotPlants(robot)
    model = moving.model
    assert model.joint_names[-1] == "panda_finger_joint1"
    (coupling,) = model.config.couplings
    assert (coupling.joint, coupling.leaders, coupling.ratios) == (
        "panda_finger_joint2", ["panda_finger_joint1"], [1.0])
    follower = moving.float_plant.GetJointByName("panda_finger_joint2").position_start()
    assert model.coupled.tolist() == [follower]
    assert model.posture[follower] == pytest.approx(0.03, abs=1e-4)
    # Scaled to the 15 g fingers: the coupling error's double pole at -300 1/s.
    assert np.sqrt(coupling.stiffness / (coupling.damping / 600.0)) == pytest.approx(300.0)
