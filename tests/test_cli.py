import subprocess
import sys

import numpy as np
import pytest

import linear3dof_analytic as analytic
from wbimp_drake import cli
from wbimp_drake.analysis import polemap


def run_cli(*args):
    return subprocess.run(
        [sys.executable, "-m", "wbimp_drake.cli", *args], capture_output=True, text=True, timeout=300
    )


def test_polemap_command_matches_the_analytic_model(tmp_path):
    """The 'done when' command of the foundation issue."""
    out = tmp_path / "check"
    result = run_cli(
        "polemap", "--model", "linear3dof", "--stiffness", "1",
        "--m-adm", "0.05:5:41", "--d-adm", "0.05:5:41", "--out", str(out),
    )
    assert result.returncode == 0, result.stderr
    with np.load(out / "polemap.npz") as data:
        m_adm, d_adm = data["m_adm"], data["d_adm"]
        assert m_adm.shape == d_adm.shape == (41,)
        assert float(data["stiffness"]) == 1.0
        for key, compensation in [("max_real_uncompensated", False), ("max_real_compensated", True)]:
            expected = np.array([[analytic.max_real(m, d, 1.0, compensation) for d in d_adm] for m in m_adm])
            np.testing.assert_allclose(data[key], expected, atol=1e-6)
    assert (out / "polemap.png").stat().st_size > 10_000


def test_polemap_on_the_lag_platform_from_the_command_line(tmp_path):
    """--set picks the platform; one grid point at the 3-DOF hand model's values."""
    out = tmp_path / "lag"
    result = run_cli(
        "polemap", "--set", "platform.kind=lag", "--set", "platform.lag.bandwidth=5",
        "--m-adm", "0.3:0.3:1", "--d-adm", "0.4:0.4:1", "--out", str(out),
    )
    assert result.returncode == 0, result.stderr
    with np.load(out / "polemap.npz") as data:
        for key, compensation in [("max_real_uncompensated", False), ("max_real_compensated", True)]:
            expected = analytic.lag_max_real(0.3, 0.4, 1.0, compensation, 5.0)
            np.testing.assert_allclose(data[key], [[expected]], atol=1e-9)


@pytest.mark.parametrize("overrides, title", [
    ((), ": K = [1], ideal platform"),
    (("platform.kind=lag", "platform.lag.delay=0.1"), ": K = [1], lag platform (20 rad/s, 0.1 s delay)"),
])
def test_the_map_title_names_the_platform(tmp_path, monkeypatch, overrides, title):
    from wbimp_drake.output import plots

    titles = []
    monkeypatch.setattr(plots, "plot_polemap", lambda polemap, path, *, title, markers: titles.append(title)
                        or open(path, "wb").close())
    sets = [arg for override in overrides for arg in ("--set", override)]
    code = cli.main(["polemap", *sets, "--m-adm", "1:1:1", "--d-adm", "1:1:1", "--out", str(tmp_path / "o")])
    assert code == 0 and len(titles) == 1 and titles[0].endswith(title)


def test_the_package_runs_as_the_command_line():
    """wbimp_drake.__main__: ``python -m wbimp_drake`` is ``wbimp``; the background
    warm-up runs its ``warm-up`` command so (common/jit_cache.py)."""
    from wbimp_drake.common import jit_cache

    command = jit_cache.warm_up_command()
    result = subprocess.run([*command, "--help"], capture_output=True, text=True, timeout=120)
    assert result.returncode == 0, result.stderr
    assert result.stdout.startswith("usage: wbimp warm-up")


@pytest.mark.parametrize(
    "args, message",
    [
        (["--set", "platform.kind=type12", "--model", "justin"],
         "wbimp polemap: error: platform.kind 'type12' is simulated only; the stability study "
         "linearizes the loop with the ideal or the lag platform"),
        (["--set", "platform.lag.bandwidth=0"],
         "wbimp polemap: error: platform.lag.bandwidth must be a finite number > 0, got 0.0"),
        (["--m-adm", "0.05:5"], "wbimp polemap: error: --m-adm must be LO:HI:N, got '0.05:5'"),
        (["--d-adm=-1:5:3"], "wbimp polemap: error: --d-adm.lo must be a finite number > 0, got -1.0"),
        (["--stiffness=-2"], "wbimp polemap: error: --stiffness must be a finite number > 0, got -2.0"),
        (["--model", "robby"], "wbimp polemap: error: --model must be one of justin, linear3dof, got 'robby'"),
        (["--bogus"], "wbimp: error: unrecognized arguments: --bogus (see --help)"),
    ],
)
def test_bad_input_is_one_line_without_traceback(tmp_path, args, message):
    out = tmp_path / "out"
    result = run_cli("polemap", *args, "--out", str(out))
    assert result.returncode == 2
    assert result.stderr.strip() == message
    assert "Traceback" not in result.stderr
    assert not out.exists()


def test_bad_scenario_file_is_one_line(tmp_path):
    scenario = tmp_path / "bad.yaml"
    scenario.write_text("impedance:\n  stifness: [1.0]\n")
    result = run_cli("polemap", str(scenario), "--out", str(tmp_path / "out"))
    assert result.returncode == 2
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1
    assert lines[0].startswith("wbimp polemap: error: unknown scenario key 'impedance.stifness' "
                               "(known: translation_axes, rotation, stiffness,")


def test_an_aborted_sweep_leaves_no_map_behind(tmp_path, monkeypatch, capsys):
    calls = []

    def interrupted(*args, **kwargs):
        calls.append(args)
        if len(calls) == 2:  # the first map is done, the second is interrupted
            raise KeyboardInterrupt
        return original(*args, **kwargs)

    original = polemap.max_real_fast
    monkeypatch.setattr(polemap, "max_real_fast", interrupted)
    out = tmp_path / "out"
    code = cli.main(["polemap", "--m-adm", "0.1:1:3", "--d-adm", "0.1:1:3", "--out", str(out)])
    assert code == 130
    assert "interrupted" in capsys.readouterr().err
    assert not (out / "polemap.npz").exists()



def test_reproduce_refuses_an_out_that_is_a_file(tmp_path, capsys):
    # The reproduction itself, on a small manifest: tests/test_reproduce.py.
    target = tmp_path / "out"
    target.write_text("not a directory")
    assert cli.main(["reproduce", "--quick", "--out", str(target)]) == 2
    error = capsys.readouterr().err
    assert "wbimp reproduce: error: --out:" in error and "is not a directory" in error
    assert target.read_text() == "not a directory"


@pytest.mark.parametrize("workers", ["0", "-2"])
def test_reproduce_refuses_workers_below_one(tmp_path, capsys, workers):
    assert cli.main(["reproduce", "--quick", "--workers", workers, "--out", str(tmp_path / "out")]) == 2
    error = capsys.readouterr().err
    assert error.strip().splitlines() == [f"wbimp reproduce: error: --workers must be a whole number >= 1, got {workers}"]
    assert not (tmp_path / "out").exists()


def test_reproduce_refuses_an_unknown_section(tmp_path, capsys):
    assert cli.main(["reproduce", "--sections", "paper,nope", "--out", str(tmp_path / "out")]) == 2
    error = capsys.readouterr().err.strip().splitlines()
    assert len(error) == 1 and error[0].startswith("wbimp reproduce: error: --sections: 'nope' is not a section")
    assert not (tmp_path / "out").exists()


def test_a_map_interrupted_after_its_npz_leaves_nothing(tmp_path, monkeypatch, capsys):
    from wbimp_drake.output import plots

    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(plots, "plot_polemap", interrupted)  # polemap.npz is written first
    out = tmp_path / "out"
    code = cli.main(["polemap", "--m-adm", "0.1:1:2", "--d-adm", "0.1:1:2", "--out", str(out)])
    assert code == 130
    assert "interrupted" in capsys.readouterr().err
    assert list(tmp_path.iterdir()) == []
