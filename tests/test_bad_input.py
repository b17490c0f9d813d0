"""Bad input across wbimp polemap, run and sweep: exit code 2, one line on stderr that
names the field and the value, no traceback, nothing new under --out.

The CLI runs in-process (cli.main with capsys); every case is refused before any
simulation or map, so the table stays fast.
"""

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from wbimp_drake import cli

E2 = "diagrams/justin_e2.yaml"
LINEAR = "diagrams/linear3dof_push.yaml"
CIRCLE = "diagrams/platform_circle.yaml"
SWEEP = "diagrams/sweep_linear3dof_stiffness.yaml"
ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def shipped(name):
    return os.path.join(ROOT, name)


# (command, arguments before --out, what the one line must contain)
RUN_CASES = [
    ([LINEAR, "--set", "admittance.mass=[-1]"], "admittance.mass[0] must be > 0, got -1.0"),
    ([LINEAR, "--set", "admittance.damping=[.nan]"], "admittance.damping[0] must be finite, got nan"),
    ([LINEAR, "--set", "push.ramp=1000"], "push.ramp must be at most half of push.duration (1.0 s), got 1000.0"),
    ([LINEAR, "--set", "push.ramp=0"], "push.ramp must be a finite number > 0, got 0.0"),
    ([LINEAR, "--set", "push.start=-1"], "push.start must be a finite number >= 0, got -1.0"),
    ([LINEAR, "--set", "push.duration=-2"], "push.duration must be a finite number >= 0, got -2.0"),
    ([LINEAR, "--set", "push.force=[1, 2]"], "push.force must have 3 entries, got 2"),
    ([LINEAR, "--set", "tcp_motion.start=-1"], "tcp_motion.start must be a finite number >= 0, got -1.0"),
    ([LINEAR, "--set", "tcp_motion.duration=-1"], "tcp_motion.duration must be a finite number >= 0, got -1.0"),
    ([LINEAR, "--set", "simulation.duration=0"], "simulation.duration must be a finite number > 0, got 0.0"),
    ([LINEAR, "--set", "simulation.log_period=100"],
     "simulation.log_period must be at most simulation.duration (10.0 s), got 100.0"),
    ([LINEAR, "--set", "simulation.control_period=20"],
     "simulation.control_period must be at most simulation.duration (10.0 s), got 20.0"),
    ([LINEAR, "--set", "simulation.control_period=-1"],
     "simulation.control_period must be a finite number >= 0, got -1.0"),
    ([LINEAR, "--set", "simulation.simulator.integration_scheme=rk9"],
     "simulation.simulator.integration_scheme must be one of"),
    ([LINEAR, "--set", "simulation.simulator.max_step_size=0"],
     "simulation.simulator.max_step_size must be a finite number > 0, got 0.0"),
    ([LINEAR, "--set", "simulation.control_period=0"],
     "simulation.simulator.integration_scheme runge_kutta2 has no error estimate"),
    ([LINEAR, "--set", "simulation.plot_joint=nosuch"],
     "simulation.plot_joint: 'nosuch' is not a controlled upper-body joint"),
    ([LINEAR, "--set", "simulation.integrator=runge_kutta3"], "unknown scenario key 'simulation.integrator'"),
    ([LINEAR, "--set", "admittance.weight=3"], "unknown scenario key 'admittance.weight'"),
    ([LINEAR, "--set", "mass"], "--set must be key=value, got 'mass'"),
    ([LINEAR, "--set", "admittance.mass=[1"], "--set admittance.mass: not a YAML value: '[1'"),
    ([LINEAR, "--set", "robot.model=nosuch.urdf"], "robot.model: no such file 'nosuch.urdf'"),
    ([LINEAR, "--set", "robot.tcp_frame=hand"], "robot.tcp_frame: no frame 'hand' in the model"),
    ([LINEAR, "--set", "robot.base_joints=[q9]"], "robot.base_joints: no joint 'q9' in the model"),
    ([LINEAR, "--set", "robot.posture=[0, 1]"], "robot.posture must have 3 entries, got 2"),
    ([LINEAR, "--set", "platform.kind=wheels"], "platform.kind must be one of"),
    ([LINEAR, "--set", "platform.ideal.kp=-1"], "platform.ideal.kp must be a finite number > 0, got -1.0"),
    ([LINEAR, "--set", "study=wheels"], "study must be one of whole_body, platform, got 'wheels'"),
    ([LINEAR, "--set", "tcp_motion.displacement=[0, 0]"], "tcp_motion.displacement must have 3 entries"),
    (["nosuch.yaml"], "scenario file not found: 'nosuch.yaml'"),
    ([CIRCLE, "--set", "simulation.control_period=0.01"],
     "unknown scenario key 'simulation.control_period' (known: duration, log_period, simulator)"),
    ([CIRCLE, "--set", "robot.model=x.urdf"],
     "unknown scenario key 'robot' (known: description, study, platform, simulation, base_trajectory)"),
    ([CIRCLE, "--set", "platform.kind=ideal"], "platform.kind must be 'type12' for study: platform"),
    ([CIRCLE, "--set", "study=whole_body"], "study 'whole_body' is set in the scenario file"),
    ([CIRCLE, "--set", "simulation.log_period=100"],
     "simulation.log_period must be at most simulation.duration (12.0 s), got 100.0"),
]
POLEMAP_CASES = [
    (["--m-adm", "0.05:5"], "--m-adm must be LO:HI:N, got '0.05:5'"),
    (["--m-adm", "a:b:3"], "--m-adm must be LO:HI:N with numbers, got 'a:b:3'"),
    (["--d-adm=-1:5:3"], "--d-adm.lo must be a finite number > 0, got -1.0"),
    (["--d-adm", "5:1:3"], "--d-adm: hi must be >= lo, got lo=5.0 hi=1.0"),
    (["--m-adm", "0.1:1:0"], "--m-adm.n must be a whole number >= 1, got 0"),
    (["--stiffness=-2"], "--stiffness must be a finite number > 0, got -2.0"),
    (["--stiffness", "soft"], "--stiffness must be a number, got 'soft'"),
    (["--model", "robby"], "--model must be one of justin, linear3dof, got 'robby'"),
    (["--set", "impedance.stiffness=[.nan]"], "impedance.stiffness[0] must be finite, got nan"),
    (["--set", "platform.lag.bandwidth=0"], "platform.lag.bandwidth must be a finite number > 0, got 0.0"),
    (["--set", "polemap.marginal_tolerance=-1"],
     "polemap.marginal_tolerance must be a finite number > 0, got -1.0"),
    (["--set", "platform.kind=type12"], "platform.kind 'type12' is simulated only"),
    ([shipped(CIRCLE)], "study: 'platform' in"),
    (["--m-adm", "1e-300:1:3"], "--m-adm.lo must be between 1e-150 and 1e+150"),
    (["--set", "polemap.marginal_tolerance=1e6"],
     "polemap.marginal_tolerance must be at most 0.001 1/s"),
    (["--m-adm", "0.1:5:1"], "--m-adm: n = 1 takes one value, but lo=0.1 and hi=5.0 differ"),
    (["--sampled", "--m-adm", "0.1:1:2", "--d-adm", "0.1:1:2", "--set",
      "simulation.control_period=1e300", "--set", "simulation.duration=1e300"],
     "simulation.control_period = 1e+300 s: polemap.sampled resolves no point"),
    (["--set", "extends=other.yaml"], "--set extends: extends is read when the scenario file loads"),
    (["--set", "preset=justin"], "unknown scenario key 'preset' (known: description, extends,"),
    (["--set", "description=x\nrobot: {model: y.urdf}"], "--set description: a value must be one line"),
    (["--set", "push.force=[" + ", ".join(["0.0"] * 30000) + "]"],
     "push.force must have 3 entries, got 30000: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, ...]"),
]
SWEEP_CASES = [
    (["nosuch.yaml"], "sweep file not found: 'nosuch.yaml'"),
    (["{scenario_with_bad_key}"], "unknown sweep key 'varients'"),
    ([SWEEP, "--workers", "0"], "--workers"),
]


def bad_yaml(tmp_path, text, name="bad.yaml"):
    path = tmp_path / name
    path.write_text(text)
    return str(path)


FILE_CASES = [
    ("impedance:\n  stifness: [1.0]\n", "unknown scenario key 'impedance.stifness'"),
    ("admittance: [1, 2]\n", "admittance must be a mapping, got [1, 2]"),
    ("- 1\n- 2\n", "a scenario file must be a mapping, got [1, 2]"),
    ("admittance:\n  mass: [1\n", "not valid YAML"),
    ("admittance:\n  mass: heavy\n", "a value has the wrong type"),
    ("preset: justin\n", "preset: is replaced by extends: (write extends: justin)"),
    ("extends: robby\n", "extends: no such file"),
    ("study: platform\nrobot:\n  model: x.urdf\n", "unknown scenario key 'robot'"),
]


def check_refused(capsys, argv, out, expected):
    before = sorted(os.listdir(out.parent)) if out.parent.exists() else []
    try:
        code = cli.main(argv)
    except SystemExit as stop:  # argparse's own errors
        code = stop.code
    err = capsys.readouterr().err
    assert code == 2, err
    assert err.count("\n") == 1 and err.endswith("\n"), err
    assert "Traceback" not in err
    assert expected in err
    assert not out.exists()
    assert sorted(os.listdir(out.parent)) == before  # no temporary sibling left either


@pytest.fixture(autouse=True)
def in_repository(monkeypatch):
    monkeypatch.chdir(ROOT)


@pytest.fixture(autouse=True)
def law_in_numpy(monkeypatch):
    """The impedance law in numpy, as the CLI runs it while numba's cache is cold: a
    case that settles the loop before it is refused (polemap --sampled) does not wait
    for the foreground compile of the fast path (tests/conftest.py)."""
    from wbimp_drake.common import jit_cache

    monkeypatch.setattr(jit_cache, "compiled_path_ready", lambda *, start=False: False)


@pytest.mark.parametrize("args, expected", RUN_CASES)
def test_run_refuses(tmp_path, capsys, args, expected):
    out = tmp_path / "out"
    check_refused(capsys, ["run", *args, "--no-html", "--out", str(out)], out, expected)


@pytest.mark.parametrize("args, expected", POLEMAP_CASES)
def test_polemap_refuses(tmp_path, capsys, args, expected):
    out = tmp_path / "out"
    check_refused(capsys, ["polemap", *args, "--out", str(out)], out, expected)


@pytest.mark.parametrize("args, expected", SWEEP_CASES)
def test_sweep_refuses(tmp_path, capsys, args, expected):
    out = tmp_path / "out.h5"
    spec = bad_yaml(tmp_path, "model: linear3dof\nvarients: [[]]\n", "sweep.yaml")
    args = [spec if a == "{scenario_with_bad_key}" else a for a in args]
    check_refused(capsys, ["sweep", *args, "--out", str(out)], out, expected)


@pytest.mark.parametrize("command", ["run", "polemap"])
@pytest.mark.parametrize("text, expected", FILE_CASES)
def test_a_bad_scenario_file_is_refused(tmp_path, capsys, command, text, expected):
    out = tmp_path / "out"
    argv = [command, bad_yaml(tmp_path, text), "--out", str(out)]
    check_refused(capsys, argv + (["--no-html"] if command == "run" else []), out, expected)


@pytest.mark.parametrize("command, args", [
    ("run", [LINEAR, "--no-html"]), ("polemap", []), ("reproduce", [])])
def test_an_empty_out_is_refused(tmp_path, capsys, command, args):
    code = cli.main([command, *args, "--out", ""])
    err = capsys.readouterr().err
    assert code == 2 and err == f"wbimp {command}: error: --out must name a path, got ''\n"


@pytest.mark.parametrize("command, args", [("run", [LINEAR, "--no-html"]), ("polemap", []),
                                           ("reproduce", [])])
def test_an_out_that_is_a_file_is_refused(tmp_path, capsys, command, args):
    target = tmp_path / "file"
    target.write_text("mine")
    code = cli.main([command, *args, "--out", str(target)])
    err = capsys.readouterr().err
    assert code == 2
    assert err == f"wbimp {command}: error: --out: {str(target)!r} exists and is not a directory\n"
    assert target.read_text() == "mine"


def test_an_out_whose_polemap_npz_is_a_directory_is_refused(tmp_path, capsys):
    out = tmp_path / "out"
    (out / "polemap.npz").mkdir(parents=True)
    code = cli.main(["polemap", "--m-adm", "0.1:1:2", "--d-adm", "0.1:1:2", "--out", str(out)])
    err = capsys.readouterr().err
    assert code == 2
    assert err.startswith(f"wbimp polemap: error: --out: {str(out)!r} holds 'polemap.npz', a directory")
    assert sorted(os.listdir(out)) == ["polemap.npz"]


def test_an_out_holding_other_files_is_refused_not_emptied(tmp_path, capsys):
    out = tmp_path / "out"
    out.mkdir()
    (out / "notes.txt").write_text("mine")
    code = cli.main(["run", LINEAR, "--no-html", "--out", str(out)])
    assert code == 2
    assert "holds 'notes.txt'" in capsys.readouterr().err
    assert (out / "notes.txt").read_text() == "mine"


def _unprivileged(argv):
    """argv run as root without the capability to bypass file permissions."""
    drop = "-dac_override,-dac_read_search"
    prefix = ["setpriv", f"--bounding-set={drop}", f"--inh-caps={drop}"] if os.geteuid() == 0 else []
    return subprocess.run(prefix + [sys.executable, "-m", "wbimp_drake.cli", *argv],
                          capture_output=True, text=True, timeout=120, cwd=ROOT)


@pytest.mark.parametrize("command, args", [("run", [LINEAR, "--no-html"]), ("polemap", [])])
def test_a_read_only_out_is_refused_before_any_work(tmp_path, command, args):
    parent = tmp_path / "read_only"
    parent.mkdir()
    parent.chmod(0o555)
    try:
        result = _unprivileged([command, *args, "--out", str(parent / "out")])
    finally:
        parent.chmod(0o755)
    assert result.returncode == 2, result.stderr
    assert result.stderr == (f"wbimp {command}: error: --out: {str(parent / 'out')!r}: "
                             f"{str(parent)!r} is not writable\n")
    assert os.listdir(parent) == []


def test_an_out_in_a_read_only_parent_is_refused_even_if_it_exists(tmp_path):
    parent = tmp_path / "read_only"
    (parent / "out").mkdir(parents=True)
    parent.chmod(0o555)
    try:
        result = _unprivileged(["polemap", "--out", str(parent / "out")])
    finally:
        parent.chmod(0o755)
    assert result.returncode == 2, result.stderr
    assert result.stderr == (f"wbimp polemap: error: --out: {str(parent / 'out')!r}: "
                             f"{str(parent)!r} is not writable\n")
    assert os.listdir(parent / "out") == []


# The arm link's inertia fails the triangle inequality (izz > ixx + iyy).
BAD_INERTIA_URDF = Path(__file__).parent / "fixtures" / "bad_inertia_arm.urdf"


@pytest.mark.parametrize("command", ["run", "polemap"])
def test_the_readme_cases_inertia_and_workspace(tmp_path, capsys, command):
    """The README's list: a physically invalid inertia (a model next to its scenario
    file, named by a relative path) and a trajectory that leaves the workspace."""
    shutil.copy(BAD_INERTIA_URDF, tmp_path / "bad.urdf")
    scenario = bad_yaml(tmp_path, "robot:\n  model: bad.urdf\n  posture: [0, 0]\n"
                        "impedance:\n  joint_damping: [1.0]\n")
    out = tmp_path / "out"
    extra = ["--no-html"] if command == "run" else []
    check_refused(capsys, [command, scenario, *extra, "--out", str(out)], out,
                  "link 'arm' has a physically invalid inertia")


def test_model_beside_an_extends_chain_is_refused(tmp_path, capsys):
    """--model used to replace the chain's parent (K = 50 on 3 x 3) by its preset."""
    bad_yaml(tmp_path, "impedance:\n  stiffness: [50.0]\npolemap:\n  m_adm: {lo: 0.1, hi: 1.0, n: 3}\n"
             "  d_adm: {lo: 0.1, hi: 1.0, n: 3}\n", "parent.yaml")
    child = bad_yaml(tmp_path, "extends: parent.yaml\ndescription: child\n", "child.yaml")
    out = tmp_path / "out"
    check_refused(capsys, ["polemap", child, "--model", "linear3dof", "--out", str(out)], out,
                  "--model 'linear3dof' and extends: 'parent.yaml' of")


def test_sampled_inside_a_sweep_is_refused(tmp_path, capsys):
    spec = bad_yaml(tmp_path, "model: linear3dof\nvariants:\n  - ['polemap.sampled=true', "
                    "'polemap.m_adm.n=2', 'polemap.d_adm.n=2']\n", "sweep.yaml")
    out = tmp_path / "out.h5"
    check_refused(capsys, ["sweep", spec, "--workers", "1", "--out", str(out)], out,
                  "polemap.sampled is true, but a sweep stores the continuous maps only")


def test_margins_at_an_unresolved_admittance_are_refused(tmp_path, capsys):
    out = tmp_path / "out"
    check_refused(capsys, ["margins", "--m-adm", "0.1:1:2", "--d-adm", "0.1:1:2", "--set",
                           "admittance.mass=[1e-12]", "--set", "admittance.damping=[0.4]",
                           "--out", str(out)], out,
                  "admittance (mass 1e-12, damping 0.4): the loop's verdict there is beyond")


def test_a_trajectory_that_leaves_the_workspace(tmp_path, capsys):
    out = tmp_path / "out"
    check_refused(capsys, ["run", "diagrams/justin_e1.yaml", "--no-html", "--set",
                           "tcp_motion.displacement=[0.3, 0.0, 2.5]", "--out", str(out)], out,
                  "tcp_motion.displacement [0.3, 0.0, 2.5] leaves the workspace")
