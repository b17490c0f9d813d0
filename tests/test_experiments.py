"""Short versions of the paper's experiments on Rollin' Justin (Sect. 5), and bad input."""

import json
from pathlib import Path

import numpy as np
import pytest

from wbimp_drake import cli
from wbimp_drake.loop.closed_loop import build_closed_loop
from wbimp_drake.common.errors import ConfigError
from wbimp_drake.robot.config import RobotConfig
from wbimp_drake.scenario.overrides import apply_overrides
from wbimp_drake.scenario.loading import load_scenario, preset, shipped_scenario
from wbimp_drake.loop.simulation import simulate


def run(tmp_path, name, *overrides):
    out = tmp_path / name.replace(".yaml", "")
    args = ["run", str(shipped_scenario(name)), "--out", str(out), "--no-html"]
    for override in overrides:
        args += ["--set", override]
    assert cli.main(args) == 0
    return json.loads((out / "summary.json").read_text())


def test_e1_smoke(tmp_path):
    summary = run(tmp_path, "justin_e1.yaml", "simulation.duration=4.5")
    assert summary["all_finite"]
    assert summary["stable"]
    assert summary["tcp_error_final"] < 0.01
    assert summary["base_travel_max"] > 0.05  # the base takes part in the motion
    assert set(summary["max_abs_torque"]) == {"torso", "arm"}
    assert summary["max_abs_torque"]["torso"] < 230.0
    assert 0 < summary["max_abs_torque"]["arm"] < 150.0


def test_e2_smoke(tmp_path):
    summary = run(tmp_path, "justin_e2.yaml", "simulation.duration=4.0")
    assert summary["stable"]
    # The hand moves its point 4 cm; the base gives way, so the TCP is less far off.
    assert 0.015 < summary["tcp_error_max"] < 0.04
    assert 50.0 < summary["push_force_peak"] < 160.0  # what the robot resists the hand with
    assert summary["base_travel_max"] > 0.2  # the base follows the pull


def test_a_run_cut_before_the_release_is_undetermined(tmp_path):
    """A run that ends while the push is on is undetermined, never "stable", and has
    no settle time after the run's end."""
    summary = run(tmp_path, "linear3dof_push.yaml", "simulation.duration=1.0")
    assert summary["verdict"] == "undetermined" and summary["stable"] is False
    assert summary["settle_time"] is None
    assert summary["cut"] == {"trajectory": False, "push": True, "judge_window": True}
    assert summary["undetermined_because"].startswith("the run ends at 1.000 s, which cuts the push")
    # The push (0.05 N, ramped in over 0.2 s from 0.5 s) was at full strength by 1.0 s.
    assert summary["push_force_peak"] == pytest.approx(0.05, rel=1e-9)


def test_e3_with_compensation_settles_fast(tmp_path):
    summary = run(tmp_path, "justin_e3.yaml", "simulation.duration=3.3")
    scenario = load_scenario(shipped_scenario("justin_e3.yaml"))
    release = scenario.operator_hand.release_time()
    assert summary["stable"]
    assert summary["tcp_error_max"] > 0.02  # well out of the 1 cm band
    assert summary["settle_time"] - release < 0.5


def test_e3_without_compensation_diverges_and_stops_cleanly(tmp_path):
    summary = run(
        tmp_path, "justin_e3.yaml", "impedance.compensation=false", "simulation.duration=9.0"
    )
    assert not summary["stable"]
    assert summary["diverged"]
    # The paper: torso pitch at 230 Nm within 1.5 s of the touch.
    assert summary["diverged_because"] == "torso2_joint reached its torque limit"
    assert summary["verdict"] == "unstable"  # with energy growth: not a saturation
    assert summary["diverged_at"] < 4.0
    assert summary["all_finite"]


def test_e3_type12_platform_smoke(tmp_path):
    summary = run(tmp_path, "justin_e3.yaml", "platform.kind=type12", "simulation.duration=2.0")
    assert summary["all_finite"]
    assert summary["tcp_error_final"] < 0.01


def test_type12_platform_needs_a_planar_base():
    scenario = apply_overrides(preset("linear3dof"), ["platform.kind=type12"])
    scenario.simulation.duration = 0.01
    with pytest.raises(ConfigError, match="needs a planar base"):
        simulate(scenario)


def test_physically_invalid_inertia_is_refused():
    urdf = Path(__file__).parent / "fixtures" / "bad_inertia_arm.urdf"  # also tests/test_bad_input.py
    scenario = preset("linear3dof")
    scenario.robot = RobotConfig(model=str(urdf), base_joints=["r"], tcp_frame="tcp", posture=[0, 0])
    scenario.impedance.joint_damping = [1.0]
    with pytest.raises(ConfigError, match=r"link 'arm' has a physically invalid inertia "
                       r"\(not positive or failing the triangle inequality\)"):
        build_closed_loop(scenario)


def test_a_trajectory_that_leaves_the_workspace_is_refused():
    scenario = load_scenario(shipped_scenario("justin_e1.yaml"))
    scenario.tcp_motion.displacement = [0.3, 0.0, 2.5]
    with pytest.raises(ConfigError, match=r"tcp_motion.displacement .* leaves the workspace"):
        simulate(scenario)


def test_a_missing_coupled_joint_is_named():
    scenario = preset("justin")
    scenario.robot.couplings[0].leaders = ["torso2_joint", "torso9_joint"]
    with pytest.raises(ConfigError, match=r"robot.couplings\[0\].leaders: no joint 'torso9_joint'"):
        build_closed_loop(scenario)


def test_justin_polemap_command(tmp_path):
    out = tmp_path / "justin"
    code = cli.main(["polemap", "--model", "justin", "--m-adm", "2:8:3", "--d-adm", "15:30:2",
                     "--log", "--out", str(out)])
    assert code == 0
    with np.load(out / "polemap.npz") as data:
        assert data["max_real_uncompensated"].shape == (3, 2)
        # m_adm = 2 kg, d_adm = 15 kg/s (Table 3's ratios): unstable without compensation.
        assert data["max_real_uncompensated"][0, 0] > 0
        assert np.all(data["max_real_compensated"] < 0)


def test_any_urdf_mobile_manipulator_runs(tmp_path, arm_robot):
    """The robot is data: the symbolic test arm on a planar base, through the same code."""
    scenario = preset("linear3dof")
    scenario.robot = arm_robot.config
    scenario.admittance.mass, scenario.admittance.damping = [5.0, 5.0, 1.0], [10.0, 10.0, 2.0]
    scenario.impedance.translation_axes = "xyz"
    scenario.impedance.stiffness = [200.0, 200.0, 200.0]
    scenario.impedance.joint_damping = [3.0, 3.0]
    loop = build_closed_loop(scenario)
    from wbimp_drake.analysis.stability import closed_loop_poles

    report = closed_loop_poles(loop, loop.create_context())
    assert report.verdict == "stable"
    scenario.push.force, scenario.push.start, scenario.push.duration = [5.0, 0, 0], 0.1, 0.4
    scenario.simulation.duration = 1.5
    log = simulate(scenario)
    assert not log.diverged and np.all(np.isfinite(log.q))


def test_the_balance_gain_is_the_storage_functions_gain_beyond_its_supply():
    import types

    from wbimp_drake.studies.reproduce.experiments import balance_gain

    time = np.linspace(0.0, 2.0, 2001)
    dissipation = np.full_like(time, 0.5)  # W: 1 J over the second after the release
    storage = 10.0 - 0.5 * np.clip(time - 1.0, 0.0, None)
    analysis = types.SimpleNamespace(time=time, storage=storage, power_balance=-dissipation)
    # Before the release the hand's supply is not logged well: only what follows counts.
    assert balance_gain(analysis, 1.0) == pytest.approx(0.0, abs=1e-12)
    analysis.storage = storage + 0.02 * np.clip(time - 1.5, 0.0, None)  # 0.01 J gained by 2 s
    assert balance_gain(analysis, 1.0) == pytest.approx(0.01 / 10.0, rel=1e-9)
    analysis.storage = storage - 0.3 * np.clip(time - 1.0, 0.0, None)  # lost energy: no gain
    assert balance_gain(analysis, 1.0) == pytest.approx(0.0, abs=1e-12)
    assert np.isnan(balance_gain(analysis, 3.0))
