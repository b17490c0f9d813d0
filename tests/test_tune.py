"""The admittance recommendation and the margin commands (wbimp_drake.studies.tune,
wbimp margins, wbimp tune, wbimp polemap --sampled)."""

import json

import numpy as np
import pytest

from wbimp_drake.analysis.margins import MarginSweep
from wbimp_drake.cli import main
from wbimp_drake.scenario.loading import preset
from wbimp_drake.studies.tune import recommend

LAG_3DOF = ["--model", "linear3dof", "--set", "platform.kind=lag", "--set",
            "platform.lag.bandwidth=5.0", "--stiffness", "10"]
SMALL_GRID = ["--m-adm", "0.01:10:7", "--d-adm", "0.01:0.05:3", "--log"]


@pytest.fixture(scope="module")
def lag_margins():
    scenario = preset("linear3dof")
    scenario.platform.kind = "lag"
    scenario.platform.lag.bandwidth = 5.0
    scenario.impedance.stiffness = [10.0]
    return MarginSweep(scenario)


def test_recommendation_is_the_lightest_admittance_that_keeps_the_margin(lag_margins):
    m_values, d_values = np.geomspace(0.01, 10.0, 7), np.geomspace(0.01, 0.05, 3)
    delay_map = lag_margins.delay_margins(m_values, d_values, True)
    target = 10.0
    assert delay_map[0].max() < target <= delay_map.max()  # the grid brackets the answer
    found = recommend(lag_margins, m_values, d_values, delay_map, target)
    assert found.found()
    assert found.delay_margin >= target
    assert lag_margins.delay_margin_at(found.m_adm, found.d_adm, True) >= target
    assert lag_margins.delay_margin_at(found.m_adm / 1.01, found.d_adm, True) < target
    lighter_rows = m_values < found.m_adm / 1.01
    assert np.all(delay_map[lighter_rows] < target)


def test_recommendation_also_needs_the_sampled_loop_stable(lag_margins):
    from wbimp_drake.analysis.sampled import SampledSweep

    m_values, d_values = np.geomspace(0.01, 10.0, 7), np.geomspace(0.01, 0.05, 3)
    delay_map = lag_margins.delay_margins(m_values, d_values, True)
    sampled = SampledSweep(lag_margins.sweep, 0.1)  # 10 Hz: too slow for the light ones
    rates = sampled.rates(m_values, d_values, True)
    found = recommend(lag_margins, m_values, d_values, delay_map, 1.0, sampled=sampled)
    unsampled = recommend(lag_margins, m_values, d_values, delay_map, 1.0)
    assert found.m_adm > 10 * unsampled.m_adm
    assert sampled.rate_at(found.m_adm, found.d_adm, True) < 0
    assert lag_margins.delay_margin_at(found.m_adm, found.d_adm, True) >= 1.0
    lighter = m_values < found.m_adm / 1.01
    assert not np.any((rates[lighter] < 0) & (delay_map[lighter] >= 1.0))
    assert "stable sampled at 0.1 s" in found.line()


def test_no_recommendation_when_no_admittance_reaches_the_margin(lag_margins):
    m_values, d_values = np.geomspace(0.01, 0.1, 3), np.geomspace(0.01, 0.05, 2)
    delay_map = lag_margins.delay_margins(m_values, d_values, True)
    found = recommend(lag_margins, m_values, d_values, delay_map, 1e3)
    assert not found.found()
    assert "no admittance" in found.line()


def test_wbimp_tune_reports_both_platforms_and_marks_the_map(tmp_path, capsys):
    out = tmp_path / "tune"
    assert main(["tune", *LAG_3DOF, *SMALL_GRID, "--delay-margin", "10", "--out", str(out)]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[0].startswith("ideal platform:")
    assert lines[1].startswith("lag platform (5 rad/s): m_adm = ")
    summary = json.loads((out / "tune.json").read_text())
    assert [entry["platform"] for entry in summary] == ["ideal platform", "lag platform (5 rad/s)"]
    assert summary[1]["delay_margin"] >= 10.0
    assert (out / "tune.png").stat().st_size > 0


def test_wbimp_margins_writes_maps_and_classic_margins(tmp_path, capsys):
    out = tmp_path / "margins"
    assert main(["margins", *LAG_3DOF, *SMALL_GRID, "--set", "admittance.damping=[0.05]",
                 "--set", "impedance.compensation=false", "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "SISO: python-control stability_margins" in printed
    with np.load(out / "margins.npz") as data:
        assert data["delay_margin_compensated"].shape == (7, 3)
        assert data["bandwidth_margin_uncompensated"].shape == (7, 3)
        np.testing.assert_allclose(np.radians(data["phase_margin_deg"]) / data["crossover"],
                                   data["delay_margin"], rtol=1e-6)
    for name in ("margins.png", "bode.png", "nyquist.png"):
        assert (out / name).stat().st_size > 0


def test_wbimp_polemap_sampled_carries_both_verdicts(tmp_path, capsys):
    out = tmp_path / "map"
    assert main(["polemap", "--model", "linear3dof", "--m-adm", "0.01:10:6", "--d-adm",
                 "0.01:10:5", "--log", "--sampled", "--set", "simulation.control_period=0.1",
                 "--out", str(out)]) == 0
    printed = capsys.readouterr().out.splitlines()
    assert printed[-1].startswith("sampled at 0.1 s: the verdict differs from the continuous one")
    with np.load(out / "polemap.npz") as data:
        assert data["sampled_rate_compensated"].shape == (6, 5)
        assert float(data["control_period"]) == 0.1
        differ = (data["sampled_rate_compensated"] > 1e-8) != (data["max_real_compensated"] > 1e-8)
    assert differ.any()  # 10 Hz is too slow for the light admittances


@pytest.mark.parametrize("argv, message", [
    (["tune", *LAG_3DOF, "--delay-margin", "-1"], "--delay-margin must be a number > 0"),
    (["margins", "--model", "linear3dof", "--set", "platform.kind=type12"],
     "margins need a linearizable platform"),
    (["polemap", "--model", "linear3dof", "--sampled", "--set", "simulation.control_period=0",
      "--set", "simulation.simulator.integration_scheme=runge_kutta3"],
     "polemap.sampled needs simulation.control_period > 0"),
])
def test_bad_input_is_one_line_and_writes_nothing(tmp_path, capsys, argv, message):
    out = tmp_path / "out"
    assert main([*argv, "--out", str(out)]) == 2
    error = capsys.readouterr().err
    assert message in error and error.count("\n") == 1, error
    assert not out.exists()
