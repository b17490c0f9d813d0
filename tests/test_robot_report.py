"""``wbimp robot``: the model as the toolkit sees it, on the fixture arm (issue 12, item 7)."""

import json
from pathlib import Path

import numpy as np

from wbimp_drake import cli
from wbimp_drake.scenario.loading import shipped_scenario

FIXTURES = Path(__file__).parent / "fixtures"


def _scenario(tmp_path, tcp_frame="tcp"):
    path = tmp_path / "arm.yaml"
    path.write_text(f"""
robot:
  model: {FIXTURES / 'no_base.urdf'}
  base: {{kind: planar, link: base_footprint}}
  locked_joints: [finger_joint]
  tcp_frame: {tcp_frame}
  posture_by_joint: {{shoulder_pitch_joint: 0.6, elbow_joint: 0.9}}
admittance: {{mass: [2.0, 2.0, 1.0], damping: [10.0, 10.0, 5.0]}}
impedance:
  translation_axes: xyz
  rotation: false
  stiffness: [200.0, 200.0, 200.0]
  joint_damping: [1.0, 1.0, 1.0]
""")
    return path


def _hand_gravity_torque():
    """Shoulder pitch: the arm's weight times each mass's horizontal lever (m, kg)."""
    s1, s12 = np.sin(0.6), np.sin(0.6 + 0.9)
    levers = [(2.0, 0.2 * s1), (1.0, 0.4 * s1 + 0.15 * s12), (0.05, 0.4 * s1 + 0.3 * s12)]
    return 9.81 * sum(m * x for m, x in levers)


def test_robot_json_lists_the_model_as_the_toolkit_sees_it(tmp_path, capsys):
    assert cli.main(["robot", str(_scenario(tmp_path)), "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    rows = report["coordinates"]
    assert [row["name"] for row in rows] == [
        "base_planar_x", "base_planar_y", "base_planar_qz",
        "shoulder_yaw_joint", "shoulder_pitch_joint", "elbow_joint"]
    assert [row["role"] for row in rows] == ["base"] * 3 + ["controlled"] * 3
    np.testing.assert_allclose([row["posture"] for row in rows], [0, 0, 0, 0, 0.6, 0.9], atol=0)
    np.testing.assert_allclose([row["torque_limit"] for row in rows[3:]], [60, 60, 30], rtol=0)
    np.testing.assert_allclose([rows[3]["lower"], rows[5]["upper"]], [-2.0, 2.5], rtol=0)
    np.testing.assert_allclose(abs(rows[4]["gravity_torque"]), _hand_gravity_torque(), rtol=1e-9)
    assert report["base_joints"] == ["base_planar"]
    assert report["locked_joints"] == [{"joint": "finger_joint", "value": 0.0}]
    assert {"tcp", "forearm", "finger"} <= set(report["tcp_candidates"])
    assert "caster_link" not in report["tcp_candidates"]
    np.testing.assert_allclose(report["total_mass"], 20 + 0.5 + 1 + 2 + 1 + 0.05, rtol=1e-12)
    assert report["manipulability"] > 0
    pole = report["fastest_pole"]
    assert pole["verdict"] == "stable" and pole["magnitude"] > 0
    np.testing.assert_allclose(pole["product"], pole["magnitude"] * 0.001, rtol=1e-12)


def test_robot_text_names_the_order_and_the_sampling_margin(tmp_path, capsys):
    assert cli.main(["robot", str(_scenario(tmp_path))]) == 0
    text = capsys.readouterr().out
    assert "coordinates (the order of robot.posture):" in text
    assert text.index("shoulder_yaw_joint") < text.index("shoulder_pitch_joint") < text.index("elbow_joint")
    assert "base joints: base_planar" in text
    assert "locked joints (1): finger_joint = 0" in text
    assert "fastest closed-loop pole:" in text and "x control period 0.001 s" in text


def test_robot_with_a_missing_tcp_frame_is_one_line(tmp_path, capsys):
    assert cli.main(["robot", str(_scenario(tmp_path, tcp_frame="tpc"))]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err[-1].startswith("wbimp robot: error: robot.tcp_frame: no frame 'tpc'")
    assert "closest frames: tcp" in err[-1]


def test_an_unresolved_fastest_pole_says_why(capsys):
    """A TCP stiffness of 1e12 N/m beside 1 kg links: double precision cannot decide the
    verdict, and the report says so with the guard's reason instead of a number."""
    scenario = str(shipped_scenario("fig4_linear3dof.yaml"))
    assert cli.main(["robot", scenario, "--set", "impedance.stiffness=[1e12]"]) == 0
    line = next(line for line in capsys.readouterr().out.splitlines()
                if line.startswith("fastest closed-loop pole:"))
    assert "max real part nan (unresolved: max real part" in line
    assert "beyond what double precision resolves)" in line
