"""The bandwidth margin (wbimp_drake.analysis.bandwidth_margins): against the
lag-platform verdicts on both sides of it, and NaN where a verdict it rests on is
beyond what double precision resolves."""

import numpy as np
import pytest

from wbimp_drake import cli
from wbimp_drake.analysis.bandwidth_margins import BandwidthSweep
from wbimp_drake.analysis.stability import analyze
from wbimp_drake.scenario.loading import preset
from wbimp_drake.scenario.schema import GridConfig


def _linear(stiffness, *, kind="ideal", bandwidth=5.0):
    scenario = preset("linear3dof")
    scenario.platform.kind = kind
    scenario.platform.lag.bandwidth = bandwidth
    scenario.impedance.stiffness = [stiffness]
    scenario.polemap.m_adm = GridConfig(lo=0.05, hi=5.0, n=3)
    scenario.polemap.d_adm = GridConfig(lo=0.05, hi=5.0, n=3)
    return scenario.validate()


def test_bandwidth_margin_separates_stable_from_unstable_platforms():
    """Where compensation stops being enough (tests/test_platform_lag.py): at K = 1/32
    N/m, m_adm = 1, d_adm = 1/64, a 0.125 rad/s platform is unstable, 1 rad/s is not."""
    scenario = _linear(1 / 32, kind="lag")
    sweep = BandwidthSweep(scenario)
    margin = sweep.margins(np.array([1.0, 2.0]), np.array([1 / 64, 0.5]), True)[0, 0]
    assert 0.125 < margin < 1.0
    for factor, stable in ((1.001, True), (0.999, False)):
        sweep.set_bandwidth(margin * factor)
        report = analyze(sweep.sweep.linearize_at(1.0, 1 / 64, True), sweep.sweep.pole_filter)
        assert (report.max_real < 0) == stable, (factor, report.max_real)


def test_an_admittance_far_faster_than_the_plant_gets_no_bandwidth_margin():
    """m_adm = 1e-12 beside m_adm = 1 on the same grid: NaN on the first row, numbers
    on the second."""
    sweep = BandwidthSweep(_linear(1.0))
    margins = sweep.margins(np.array([1e-12, 1.0]), np.array([0.1, 1.0]), False)
    assert np.isnan(margins[0]).all(), margins
    assert not np.isnan(margins[1]).any(), margins


@pytest.mark.parametrize("compensation", [False, True])
def test_a_huge_stiffness_gives_no_confident_bandwidth_margin(compensation):
    """K = 1e12: the lag loop's verdicts at the scanned bandwidths are beyond double
    precision on most of the grid; no margin there."""
    sweep = BandwidthSweep(_linear(1e12))
    margins = sweep.margins(np.geomspace(0.05, 5.0, 3), np.geomspace(0.05, 5.0, 3), compensation)
    assert np.isnan(margins).mean() > 0.5, margins


def test_wbimp_margins_counts_the_unresolved_points(tmp_path, capsys):
    out = tmp_path / "margins"
    assert cli.main(["margins", "--model", "linear3dof", "--m-adm", "1e-12:1:2", "--log",
                     "--d-adm", "0.1:1:2", "--set", "platform.kind=lag", "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    for mode in ("without", "with"):
        assert (f"{mode} compensation: delay margin median inf s" in printed
                and "unresolved (no verdict) on 2 points; lowest stable lag bandwidth "
                    "unresolved on 2 points" in printed), printed
    with np.load(out / "margins.npz") as data:
        assert np.isnan(data["bandwidth_margin_compensated"][0]).all()
        assert not np.isnan(data["bandwidth_margin_compensated"][1]).any()
