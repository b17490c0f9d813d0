"""Short closed-loop simulations of the 3-DOF robot, and the run job's outputs."""

import json
from pathlib import Path

import numpy as np
import pytest

from wbimp_drake import cli
from wbimp_drake.analysis.energy import analyze_run
from wbimp_drake.analysis.run_summary import cumulative_integral, settle_time
from wbimp_drake.common.errors import ConfigError
from wbimp_drake.scenario.overrides import apply_overrides
from wbimp_drake.scenario.schema import Scenario
from wbimp_drake.loop.simulation import simulate


def push_scenario(m_adm, d_adm, compensation, duration=6.0):
    scenario = Scenario()
    scenario.admittance.mass, scenario.admittance.damping = [m_adm], [d_adm]
    scenario.impedance.compensation = compensation
    scenario.push.force, scenario.push.start, scenario.push.duration = [0.05, 0, 0], 0.2, 0.6
    scenario.simulation.duration = duration
    return scenario


def test_compensated_push_settles_and_is_passive():
    scenario = push_scenario(0.1, 0.1, True)
    scenario.simulation.control_period = 0.0  # the continuous loop that the proof covers
    scenario.simulation.accuracy = 1e-8
    log = simulate(scenario)
    run = analyze_run(scenario, log)
    assert not log.diverged
    assert run.tcp_error[-1] < 1e-3
    # Eq. (25): V(t) - V(0) = int yd^T tau_ext - int yd^T Dbar yd.
    balance = run.storage - run.storage[0] - cumulative_integral(run.power_balance, run.time)
    assert np.abs(balance).max() < 2e-4 * max(run.storage.max(), 1e-6) + 1e-7
    # With no external force V never increases.
    quiet = run.time > scenario.push.start + scenario.push.duration
    assert np.all(np.diff(run.storage[quiet]) <= 1e-9)


def test_uncompensated_known_unstable_point_grows():
    log = simulate(push_scenario(0.1, 0.1, False, duration=8.0))
    run = analyze_run(push_scenario(0.1, 0.1, False, duration=8.0), log)
    early = run.tcp_error[(run.time > 1.0) & (run.time < 4.0)].max()
    late = run.tcp_error[run.time > 5.0].max()
    assert late > 2.0 * early  # growth rate 0.357 1/s: e^(0.357 * 4) = 4.2


def test_a_divergent_run_stops_cleanly_at_the_torque_limit():
    scenario = push_scenario(0.1, 0.1, False, duration=30.0)
    scenario.simulation.max_torque = 0.5
    log = simulate(scenario)
    assert log.diverged
    assert "max_torque" in log.diverged_because
    assert log.time[-1] < 30.0
    assert 0 < log.diverged_at < 30.0
    assert np.all(np.isfinite(log.q))


@pytest.mark.parametrize("fast, path", [(True, "fast"), (False, "drake")])
def test_the_log_says_which_loop_ran(fast, path):
    scenario = push_scenario(2.0, 20.0, True, duration=0.01)
    log = simulate(scenario, fast=fast)
    assert log.path == path and "path" not in log.arrays()


def test_settle_time():
    time = np.linspace(0, 1, 11)
    error = np.array([0.0, 0.5, 0.5, 0.02, 0.005, 0.004, 0.003, 0.002, 0.001, 0.0, 0.0])
    assert settle_time(time, error, band=0.01) == pytest.approx(0.4)
    assert np.isnan(settle_time(time, np.full(11, 1.0), band=0.01))


def test_overrides():
    scenario = apply_overrides(Scenario(), ["admittance.mass=[3.5]", "impedance.compensation=false"])
    assert scenario.admittance.mass == [3.5]
    assert scenario.impedance.compensation is False
    with pytest.raises(ConfigError, match=r"unknown scenario key 'admittance.weight'"):
        apply_overrides(Scenario(), ["admittance.weight=3"])
    with pytest.raises(ConfigError, match=r"--set admittance.mass: not a YAML value"):
        apply_overrides(Scenario(), ["admittance.mass=[1"])
    with pytest.raises(ConfigError, match=r"--set must be key=value, got 'mass'"):
        apply_overrides(Scenario(), ["mass"])
    with pytest.raises(ConfigError, match=r"admittance.mass\[0\] must be > 0, got -1.0"):
        apply_overrides(Scenario(), ["admittance.mass=[-1]"])


def test_run_command_writes_every_output(tmp_path):
    from importlib import resources

    scenario = resources.files("wbimp_drake.diagrams") / "linear3dof_push.yaml"
    out = tmp_path / "push"
    code = cli.main(["run", str(scenario), "--out", str(out), "--set", "simulation.duration=2.0"])
    assert code == 0
    names = {p.name for p in out.iterdir()}
    assert {"summary.json", "log.npz", "tcp.png", "energy.png", "base.png", "joint.png",
            "recording.html", "scenario.yaml"} <= names
    summary = json.loads((out / "summary.json").read_text())
    for key in ("stable", "tcp_error_final", "settle_time", "max_abs_torque", "energy_increase_max",
                "all_finite", "sim_time", "wall_time"):
        assert key in summary
    assert summary["sim_time"] == pytest.approx(2.0)
    assert summary["all_finite"] is True
    assert "<html" in (out / "recording.html").read_text()[:2000].lower()


def test_fixed_step_runge_kutta2_agrees_with_the_error_controlled_integrator():
    results = {}
    for integrator in ("runge_kutta3", "runge_kutta2"):
        scenario = push_scenario(0.5, 1.0, True, duration=2.0)
        scenario.simulation.integrator = integrator
        results[integrator] = simulate(scenario).q
    np.testing.assert_allclose(results["runge_kutta2"], results["runge_kutta3"], atol=1e-6)


def test_unknown_integrator_is_named():
    scenario = Scenario()
    scenario.simulation.simulator.integration_scheme = "euler"
    with pytest.raises(ConfigError, match=r"simulation.simulator.integration_scheme must be one of "
                       r"bogacki_shampine3, .*runge_kutta2, runge_kutta3, .*got 'euler'"):
        scenario.validate()


def test_an_interrupted_run_leaves_the_previous_output_whole(tmp_path, monkeypatch, capsys):
    """A SIGINT after log.npz is written: neither a new log beside the old summary nor a
    half-written directory; the previous run's files stay as they were."""
    from wbimp_drake.output import plots

    out = tmp_path / "push"
    args = ["run", "diagrams/linear3dof_push.yaml", "--out", str(out), "--no-html",
            "--set", "simulation.duration=2.0"]
    monkeypatch.chdir(Path(__file__).resolve().parents[1])
    assert cli.main(args) == 0
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    assert {"log.npz", "summary.json", "scenario.yaml"} <= set(before)

    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(plots, "plot_energy", interrupted)  # after log.npz and tcp.png
    assert cli.main(args + ["--set", "admittance.mass=[0.2]"]) == 130
    assert "interrupted" in capsys.readouterr().err
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["push"]  # no temporary sibling


def test_a_bad_plot_joint_is_refused_before_the_simulation(tmp_path, monkeypatch):
    from wbimp_drake.studies import whole_body_run

    def no_simulation(*args, **kwargs):
        raise AssertionError("simulated before checking simulation.plot_joint")

    monkeypatch.setattr(whole_body_run, "simulate", no_simulation)
    scenario = push_scenario(0.1, 0.1, True, duration=2.0)
    scenario.simulation.plot_joint = "nosuch"
    with pytest.raises(ConfigError, match=r"simulation.plot_joint: 'nosuch' is not a controlled "
                       r"upper-body joint \(one of q1, q2\)"):
        whole_body_run.run_scenario(scenario, tmp_path / "out", html=False)
    assert not (tmp_path / "out").exists()


def test_run_scenario_returns_the_log_and_analysis_with_the_summary(tmp_path):
    from wbimp_drake.studies.whole_body_run import run_scenario

    # The push ends at 0.8 s: the verdict needs 2 s after it.
    result = run_scenario(push_scenario(0.1, 0.1, True, duration=2.8), tmp_path / "out", html=False,
                          show_progress=False)
    assert result.summary == json.loads((tmp_path / "out" / "summary.json").read_text())
    assert result.summary["verdict"] == "stable" and result.summary["stable"] is True
    assert result.summary["undetermined_because"] is None
    assert result.summary["push_force_peak"] == pytest.approx(0.05, rel=1e-6)
    np.testing.assert_allclose(result.analysis.time, result.log.time, rtol=0, atol=0)
    assert result.summary["sim_time"] == pytest.approx(result.log.time[-1], abs=1e-12)
