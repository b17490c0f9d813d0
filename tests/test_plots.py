"""wbimp_drake.output.plots: the figures are written, as PNGs, with their labels."""

import types

import numpy as np

from wbimp_drake.analysis.polemap import PoleMap
from wbimp_drake.output import plots

from conftest import is_png as _is_png


def _log(n=50, nr=1, nq=2, diverged=False):
    time = np.linspace(0.0, 0.2, n)
    return types.SimpleNamespace(
        time=time,
        q=np.outer(np.sin(time), np.ones(nr + nq)),
        v=np.outer(np.cos(time), np.ones(nr + nq)),
        r_des=np.outer(time, np.ones(nr)),
        tau_q=np.outer(time * time, np.ones(nq)),
        diverged=diverged,
        diverged_at=0.1 if diverged else np.nan,
    )


def test_polemap_figure(tmp_path, closed_figures):
    grid = np.array([0.1, 1.0, 10.0])
    values = np.array([[-1.0, -0.5, 0.2], [-1.0, 0.3, 0.5], [-2.0, -1.0, 1.0]])
    polemap = PoleMap(m_adm=grid, d_adm=grid, max_real_uncompensated=values,
                      max_real_compensated=-np.ones((3, 3)), stiffness=np.array([1.0]),
                      tolerance=1e-8)
    path = tmp_path / "polemap.png"
    plots.plot_polemap(polemap, path, markers={"E1": (1.0, 1.0)})
    assert _is_png(path)
    (figure,) = closed_figures
    left, right = figure.axes[:2]
    assert left.get_xlabel() == r"$d_\mathrm{adm}$ [kg/s]"
    assert left.get_ylabel() == r"$m_\mathrm{adm}$ [kg]"
    # 4 of 9 points unstable without compensation, none with it; a log grid.
    assert "unstable: 44.4 % of the grid" in left.get_title()
    assert "unstable: 0.0 % of the grid" in right.get_title()
    assert left.get_xscale() == "log"
    assert figure._suptitle.get_text() == "Closed-loop stability, K = [1.]"


def test_base_and_joint_figures(tmp_path, closed_figures):
    log = _log(diverged=True)
    plots.plot_base(log, tmp_path / "base.png", title="base")
    plots.plot_joint(log, 1, tmp_path / "joint.png", title="joint 2",
                     compensation_torque=np.zeros(log.time.size))
    assert _is_png(tmp_path / "base.png") and _is_png(tmp_path / "joint.png")
    base, joint = closed_figures
    assert base.axes[0].get_ylabel() == "base [m, rad]"
    assert base.axes[0].get_xlabel() == "time [s]"
    labels = [line.get_label() for line in base.axes[0].get_lines()]
    assert labels[:2] == ["r1", "r1 desired"] and "stopped: diverged" in labels
    assert [axis.get_ylabel() for axis in joint.axes] == [
        "position [rad]", "velocity [rad/s]", "torque [Nm]", "compensation\ntorque [Nm]"]
    # The joint's own column: q[:, nr + 1].
    np.testing.assert_allclose(joint.axes[0].get_lines()[0].get_ydata(), log.q[:, 2], rtol=0, atol=0)


def test_energy_figure(tmp_path, closed_figures):
    log = _log()
    run = types.SimpleNamespace(time=log.time, kinetic=log.time, potential=1 - log.time,
                                storage=np.ones(log.time.size))
    plots.plot_energy(log, run, tmp_path / "energy.png")
    assert _is_png(tmp_path / "energy.png")
    assert [axis.get_ylabel() for axis in closed_figures[0].axes] == [
        "kinetic [J]", "potential [J]", "total V [J]"]
