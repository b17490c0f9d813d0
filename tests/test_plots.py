"""wbimp_drake.output.plots: the figures are written, as PNGs, with their labels."""

import dataclasses
import gc
import types
import weakref

import numpy as np
import pytest
from matplotlib.collections import LineCollection
from matplotlib.contour import ContourSet
from matplotlib.figure import Figure

from wbimp_drake.analysis.polemap import PoleMap
from wbimp_drake.output import plots

from conftest import is_png as _is_png


@pytest.fixture
def saved_figures(monkeypatch):
    """The figures saved during a test: the run figures are kept for the next call
    (output/fixed_layout.py), not closed."""
    saved = []
    savefig = Figure.savefig

    def keep(figure, *args, **kwargs):
        saved.append(figure)
        return savefig(figure, *args, **kwargs)

    monkeypatch.setattr(Figure, "savefig", keep)
    return saved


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


def _polemap(grid, uncompensated, sampled=False):
    polemap = PoleMap(m_adm=grid, d_adm=grid, max_real_uncompensated=uncompensated,
                      max_real_compensated=-np.ones((3, 3)), stiffness=np.array([1.0]),
                      tolerance=1e-8)
    if sampled:  # the sampled verdict differs at one stable point
        rate = {False: uncompensated.copy(), True: -np.ones((3, 3))}
        rate[False][0, 0] = 0.1
        polemap = dataclasses.replace(polemap, sampled_rate=rate, control_period=1e-3)
    return polemap


UNSTABLE = np.array([[-1.0, -0.5, 0.2], [-1.0, 0.3, 0.5], [-2.0, -1.0, 1.0]])


def test_polemap_figure(tmp_path, saved_figures):
    polemap = _polemap(np.array([0.1, 1.0, 10.0]), UNSTABLE)
    path = tmp_path / "polemap.png"
    plots.plot_polemap(polemap, path, markers={"E1": (1.0, 1.0)})
    assert _is_png(path)
    (figure,) = saved_figures
    left, right, colorbar = figure.axes
    assert left.get_xlabel() == right.get_xlabel() == r"$d_\mathrm{adm}$ [kg/s]"
    assert left.get_ylabel() == r"$m_\mathrm{adm}$ [kg]"
    # 4 of 9 points unstable without compensation, none with it; a log grid.
    assert "unstable: 44.4 % of the grid" in left.get_title()
    assert "unstable: 0.0 % of the grid" in right.get_title()
    assert left.get_xscale() == left.get_yscale() == right.get_xscale() == "log"
    assert figure._suptitle.get_text() == "Closed-loop stability, K = [1.]"
    assert colorbar.get_ylabel() == plots.COLORBAR_LABEL
    contours = [[(c.filled, list(c.levels), list(c.hatches)) for c in axis.collections
                 if isinstance(c, ContourSet)] for axis in (left, right)]
    # The zero contour and the hatched unstable region, on the left map only.
    assert contours == [[(False, [0.0], [None]), (True, [1e-8, np.inf], ["//"])], []]
    for axis in (left, right):  # the marker and its name on both
        (star,) = axis.get_lines()
        assert star.get_marker() == "*" and (star.get_xdata()[0], star.get_ydata()[0]) == (1.0, 1.0)
        assert [text.get_text() for text in axis.texts] == ["E1"]


def test_polemap_on_a_linear_grid_with_a_sampled_verdict(tmp_path, saved_figures):
    polemap = _polemap(np.array([0.0, 1.0, 2.0]), UNSTABLE, sampled=True)
    plots.plot_polemap(polemap, tmp_path / "polemap.png", title="sampled")
    assert _is_png(tmp_path / "polemap.png")
    left, right, _ = saved_figures[0].axes
    assert left.get_xscale() == left.get_yscale() == "linear"
    assert left.get_title().endswith("sampled at 0.001 s: unstable 55.6 %, 1 points differ")
    assert [t.get_text() for t in left.get_legend().get_texts()] == ["sampled verdict differs"]
    assert right.get_legend() is None


@pytest.mark.parametrize("rows, columns", [
    (slice(0, 4), slice(14, 21)), (slice(17, 21), slice(0, 7))])
def test_the_legend_never_covers_a_disagreement_marker(tmp_path, saved_figures, rows, columns):
    grid = np.linspace(1.0, 21.0, 21)
    stable = -np.ones((21, 21))
    rate = {False: stable.copy(), True: stable.copy()}
    rate[False][rows, columns] = 0.1  # the sampled verdict differs in a corner of the map
    polemap = PoleMap(m_adm=grid, d_adm=grid, max_real_uncompensated=stable,
                      max_real_compensated=stable, stiffness=np.array([1.0]), tolerance=1e-8,
                      sampled_rate=rate, control_period=1e-3)
    plots.plot_polemap(polemap, tmp_path / "polemap.png")
    figure = saved_figures[0]
    left = figure.axes[0]
    box = left.get_legend().get_window_extent(figure.canvas.get_renderer())
    (cross,) = [line for line in left.get_lines() if line.get_marker() == "x"]
    points = left.transData.transform(np.column_stack([cross.get_xdata(), cross.get_ydata()]))
    assert len(points) == 28
    assert not any(box.contains(x, y) for x, y in points)


def test_a_polemap_drawn_again_has_the_same_pixels(tmp_path, saved_figures):
    grid = np.array([0.1, 1.0, 10.0])
    first, other = _polemap(grid, UNSTABLE), _polemap(grid, 10 * UNSTABLE.T, sampled=True)
    for name, polemap, markers in [("first", first, {"E1": (1.0, 1.0)}), ("other", other, None),
                                   ("again", first, {"E1": (1.0, 1.0)})]:
        plots.plot_polemap(polemap, tmp_path / f"{name}.png", markers=markers)
        if name == "first":  # the colorbar of the right map's colours
            colorbar = weakref.ref(saved_figures[0].axes[1].collections[0].colorbar)
    assert (tmp_path / "again.png").read_bytes() == (tmp_path / "first.png").read_bytes()
    assert (tmp_path / "other.png").read_bytes() != (tmp_path / "first.png").read_bytes()
    # One kept figure, its two maps and one colorbar; the first call's colorbar is gone.
    assert all(figure is saved_figures[0] for figure in saved_figures)
    assert len(saved_figures[0].axes) == 3
    gc.collect()
    assert colorbar() is None


def test_base_and_joint_figures(tmp_path, saved_figures):
    log = _log(diverged=True)
    plots.plot_base(log, tmp_path / "base.png", title="base")
    plots.plot_joint(log, 1, tmp_path / "joint.png", title="joint 2",
                     compensation_torque=np.zeros(log.time.size))
    assert _is_png(tmp_path / "base.png") and _is_png(tmp_path / "joint.png")
    base, joint = saved_figures
    assert base.axes[0].get_ylabel() == "base [m, rad]"
    assert base.axes[0].get_xlabel() == "time [s]"
    labels = [line.get_label() for line in base.axes[0].get_lines()]
    assert labels[:2] == ["r1", "r1 desired"] and "stopped: diverged" in labels
    assert [axis.get_ylabel() for axis in joint.axes] == [
        "position [rad]", "velocity [rad/s]", "torque [Nm]", "compensation\ntorque [Nm]"]
    # The joint's own column: q[:, nr + 1].
    np.testing.assert_allclose(joint.axes[0].get_lines()[0].get_ydata(), log.q[:, 2], rtol=0, atol=0)


def test_energy_figure(tmp_path, saved_figures):
    log = _log()
    run = types.SimpleNamespace(time=log.time, kinetic=log.time, potential=1 - log.time,
                                storage=np.ones(log.time.size))
    plots.plot_energy(log, run, tmp_path / "energy.png")
    assert _is_png(tmp_path / "energy.png")
    assert [axis.get_ylabel() for axis in saved_figures[0].axes] == [
        "kinetic [J]", "potential [J]", "total V [J]"]


def _tcp_run(log, moved):
    tcp = np.outer(np.ones(log.time.size), [0.5, -0.2, 1.2])
    if moved:
        tcp[:, 0] += log.time
    return types.SimpleNamespace(time=log.time, tcp_position=tcp, tcp_error=0.01 * log.time)


def test_tcp_figure_legends_the_moving_coordinates_or_says_none_moved(tmp_path, saved_figures):
    log = _log()
    for moved in (True, False):
        log.tcp_des = _tcp_run(log, moved).tcp_position.copy()
        plots.plot_tcp_response(log, _tcp_run(log, moved), tmp_path / f"tcp_{moved}.png")
        assert _is_png(tmp_path / f"tcp_{moved}.png")
        position, error = saved_figures[-1].axes
        if moved:  # only x moved
            assert [t.get_text() for t in position.get_legend().get_texts()] == ["x", "x desired"]
            assert not position.texts
        else:
            assert position.get_legend() is None and not position.get_lines()
            assert position.texts[0].get_text() == "no TCP coordinate moved by more than 0.1 mm"
        assert [t.get_text() for t in error.get_legend().get_texts()] == ["1 cm band"]
        assert error.get_xlabel() == "time [s]"


def _snapshot_log(robot, diverged=False):
    log = _log(n=40, nr=3, nq=2, diverged=diverged)
    log.q = np.tile(robot.posture, (log.time.size, 1))
    log.q[:, 0] += log.time  # the base drives forward
    log.tcp_des = np.tile([0.4, 0.0, 0.5], (log.time.size, 1))
    return log, types.SimpleNamespace(tcp_position=log.tcp_des + 0.01)


def test_snapshots_draw_each_link_once_per_panel(tmp_path, saved_figures, arm_robot):
    log, run = _snapshot_log(arm_robot.model, diverged=True)
    plant = arm_robot.float_plant
    plots.plot_snapshots(plant, log, run, tmp_path / "snapshots.png", title="snapshots")
    assert _is_png(tmp_path / "snapshots.png")
    (figure,) = saved_figures
    axes = np.array(figure.axes).reshape(2, 4)
    links = len(plots.drawn_links(plant))
    for axis in axes.flat:
        (collection,) = [c for c in axis.collections if isinstance(c, LineCollection)]
        assert len(collection.get_segments()) == links
        assert len(axis.get_lines()) == 4  # start and actual platform, desired and actual TCP
    # Up to the divergence (0.1 s), on the side view (x, z) and from above (x, y).
    titles = [axis.get_title() for axis in axes[0]]
    assert titles[0] == "t = 0.00 s" and titles[-1] == "t = 0.10 s" and len(set(titles)) == 4
    assert {axis.get_ylabel() for axis in axes[0]} == {"z [m]"}
    assert {axis.get_ylabel() for axis in axes[1]} == {"y [m]"}
    assert figure._suptitle.get_text() == "snapshots"


def test_a_run_figure_drawn_again_has_the_same_pixels(tmp_path, arm_robot):
    log, run = _snapshot_log(arm_robot.model)
    other, other_run = _snapshot_log(arm_robot.model, diverged=True)
    plant = arm_robot.float_plant
    for name, (each_log, each_run, title) in [("first", (log, run, "run")),
                                              ("other", (other, other_run, "another run")),
                                              ("again", (log, run, "run"))]:
        plots.plot_snapshots(plant, each_log, each_run, tmp_path / f"{name}.png", title=title)
        plots.plot_base(each_log, tmp_path / f"base_{name}.png", title=title)
    for stem in ("", "base_"):
        first = (tmp_path / f"{stem}first.png").read_bytes()
        assert (tmp_path / f"{stem}again.png").read_bytes() == first
        assert (tmp_path / f"{stem}other.png").read_bytes() != first


def test_comparison_figure(tmp_path, saved_figures):
    time = np.linspace(0.0, 1.0, 30)
    log = {"time": time, "joint_names": np.array(["torso", "elbow"]), "q": np.zeros((30, 5)),
           "joint_positions": np.array([3, 4]), "tau_q": np.ones((30, 2)),
           "analysis_tcp_position": np.zeros((30, 3)), "analysis_tcp_error": time,
           "analysis_storage": time}
    plots.plot_comparison({"with compensation": log, "without compensation": log},
                          tmp_path / "comparison.png", title="E1", joint_name="elbow")
    assert _is_png(tmp_path / "comparison.png")
    (figure,) = saved_figures
    assert [axis.get_ylabel() for axis in figure.axes] == [
        "TCP forward [m]", "TCP error [cm]", "energy V [J]", "base x [m]",
        "elbow\nposition [rad]", "elbow\ntorque [Nm]"]
    for axis in figure.axes:
        assert [t.get_text() for t in axis.get_legend().get_texts()] == [
            "with compensation", "without compensation"]


def test_unresolved_points_are_grey_and_counted(tmp_path, saved_figures):
    values = UNSTABLE.copy()
    values[0, :] = np.nan  # the lightest row has no verdict
    polemap = dataclasses.replace(
        _polemap(np.array([0.1, 1.0, 10.0]), values),
        unresolved={False: np.isnan(values), True: np.zeros((3, 3), dtype=bool)})
    plots.plot_polemap(polemap, tmp_path / "polemap.png")
    (figure,) = saved_figures
    left, right = figure.axes[:2]
    assert "unresolved: 3 points" in left.get_title()
    assert "unresolved" not in right.get_title()
    grey = [mesh for mesh in left.collections
            if getattr(mesh.get_cmap(), "colors", None) == ["0.6"]]
    assert len(grey) == 1 and grey[0].get_array().count() == 3
