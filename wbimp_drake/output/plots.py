"""Figures of the studies, drawn with matplotlib (no display needed)."""

from __future__ import annotations

import os
import textwrap
from collections.abc import Mapping
from typing import Protocol

import matplotlib

matplotlib.use("Agg")

import numpy as np  # noqa: E402
from matplotlib.axes import Axes  # noqa: E402
from matplotlib.collections import LineCollection  # noqa: E402
from matplotlib.colors import ListedColormap, TwoSlopeNorm  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402
from pydrake.multibody.plant import MultibodyPlant  # noqa: E402
from pydrake.multibody.tree import RigidBody  # noqa: E402

from wbimp_drake.output import fixed_layout  # noqa: E402


class MapFigureData(Protocol):
    """What plot_polemap reads of a pole map (analysis/polemap.py's PoleMap)."""

    m_adm: np.ndarray
    d_adm: np.ndarray
    stiffness: np.ndarray
    tolerance: float
    sampled_rate: dict[bool, np.ndarray] | None
    control_period: float

    def max_real(self, compensated: bool) -> np.ndarray: ...

    def unstable_share(self, compensated: bool) -> float: ...

    def unresolved_mask(self, compensated: bool) -> np.ndarray: ...

    def disagreement(self, compensated: bool) -> np.ndarray: ...


class LogFigureData(Protocol):
    """What the run figures read of a run's log (loop/simulation.py's SimulationLog)."""

    time: np.ndarray
    q: np.ndarray
    v: np.ndarray
    r_des: np.ndarray
    tau_q: np.ndarray
    tcp_des: np.ndarray
    diverged: bool
    diverged_at: float


class RunFigureData(Protocol):
    """What the run figures read of a run's analysis (analysis/energy.py's RunAnalysis)."""

    time: np.ndarray
    tcp_position: np.ndarray
    tcp_error: np.ndarray
    kinetic: np.ndarray
    potential: np.ndarray
    storage: np.ndarray


COLORBAR_LABEL = "max real part of the closed-loop poles [1/s]\n(< 0 stable, > 0 unstable)"


def plot_polemap(polemap: MapFigureData, path: str | os.PathLike, *, title: str = "",
                 markers: Mapping[str, tuple[float, float]] | None = None) -> None:
    """Fig. 4: max_real over (m_adm, d_adm) without and with compensation, side by side.

    Blue is stable, red unstable, grey unresolved (no verdict: analysis/resolution.py);
    the black line is the zero contour, where a pole pair crosses the imaginary axis.
    ``markers`` maps labels to (m_adm, d_adm) points to mark on both maps.
    """
    maps = [
        ("without compensation", polemap.max_real(False), polemap.unstable_share(False)),
        ("with compensation (17)", polemap.max_real(True), polemap.unstable_share(True)),
    ]
    finite = np.concatenate([m[np.isfinite(m)] for _, m, _ in maps])
    low = min(float(finite.min(initial=0.0)), -1e-6)
    high = max(float(finite.max(initial=0.0)), 1e-6)
    norm = TwoSlopeNorm(vmin=low, vcenter=0.0, vmax=high)
    log_scale = _is_geometric(polemap.m_adm) and _is_geometric(polemap.d_adm)
    figure = fixed_layout.kept_figure(("polemap", log_scale), lambda: _polemap_figure(log_scale))
    axes = figure.axes[:2]
    for axis, (label, values, unstable), compensated in zip(axes, maps, (False, True)):
        mesh = _draw_map(axis, polemap, values, norm)
        unresolved = polemap.unresolved_mask(compensated)
        _draw_unresolved(axis, polemap, unresolved)
        for marker, (m_adm, d_adm) in (markers or {}).items():
            axis.plot(d_adm, m_adm, "k*", markersize=11, markeredgecolor="w")
            axis.annotate(marker, (d_adm, m_adm), textcoords="offset points", xytext=(6, 4),
                          fontsize=9, fontweight="bold")
        # At y = 1, as fixed_layout.save_row expects.
        axis.set_title(f"{label}\nunstable: {100 * unstable:.1f} % of the grid"
                       + (f", unresolved: {int(unresolved.sum())} points" if unresolved.any()
                          else "")
                       + _mark_disagreement(axis, polemap, compensated), y=1.0)
    stiffness = np.atleast_1d(polemap.stiffness)
    fixed_layout.save_row(
        figure, path, colorbar_axes=_colorbar(figure, mesh),
        title=title or f"Closed-loop stability, K = {np.array2string(stiffness, precision=3)}")


def _polemap_figure(log_scale):
    """Two maps side by side sharing m_adm."""
    figure = fixed_layout.new_figure((11, 4.6), dpi=110)
    axes = figure.subplots(1, 2, sharey=True)
    for axis in axes:
        axis.set_xlabel(r"$d_\mathrm{adm}$ [kg/s]")
        if log_scale:
            axis.set_xscale("log")
            axis.set_yscale("log")
    axes[0].set_ylabel(r"$m_\mathrm{adm}$ [kg]")
    return figure


def _colorbar(figure, mesh):
    """The axes of the maps' colorbar (placed by fixed_layout.save_row), new at each
    call: a Colorbar made again on the last one's axes would keep that one alive."""
    for axis in figure.axes[2:]:
        figure.delaxes(axis)
    axis = figure.add_axes((0.9, 0.1, 0.02, 0.8), label="<colorbar>")
    figure.colorbar(mesh, cax=axis).set_label(COLORBAR_LABEL)
    return axis


def _draw_map(axis, polemap, values, norm):
    """One map: the colours, the zero contour and the unstable region hatched."""
    mesh = axis.pcolormesh(
        polemap.d_adm, polemap.m_adm, values, norm=norm, cmap="RdBu_r", shading="nearest"
    )
    finite = values[np.isfinite(values)]
    crossing = finite.size and finite.min() < 0 < finite.max()
    if values.shape[0] > 1 and values.shape[1] > 1 and crossing:
        axis.contour(polemap.d_adm, polemap.m_adm, values, levels=[0.0], colors="k", linewidths=1.5)
        axis.contourf(
            polemap.d_adm,
            polemap.m_adm,
            values,
            levels=[polemap.tolerance, np.inf],
            colors="none",
            hatches=["//"],
        )
    return mesh


def _draw_unresolved(axis, polemap, unresolved):
    """The unresolved points in grey, the third colour of the map."""
    if not unresolved.any():
        return
    grey = np.ma.masked_where(~unresolved, np.ones(unresolved.shape))
    axis.pcolormesh(polemap.d_adm, polemap.m_adm, grey, cmap=ListedColormap(["0.6"]),
                    shading="nearest", vmin=0.0, vmax=1.0)


def _mark_disagreement(axis, polemap, compensated):
    """Crosses where the sampled verdict differs from the continuous one; the title's line."""
    if polemap.sampled_rate is None:
        return ""
    where = polemap.disagreement(compensated)
    m_grid, d_grid = np.meshgrid(polemap.m_adm, polemap.d_adm, indexing="ij")
    axis.plot(d_grid[where], m_grid[where], "x", color="orange", markersize=4,
              label="sampled verdict differs")
    if where.any():
        axis.legend(loc=free_corner(axis, d_grid[where], m_grid[where]), fontsize=8)
    return (f"\nsampled at {polemap.control_period:g} s: unstable "
            f"{100 * np.mean(polemap.sampled_rate[compensated] > polemap.tolerance):.1f} %, "
            f"{int(where.sum())} points differ")


# The share of the axes a corner's legend takes (width, height), in axes fractions.
_LEGEND_BOX = (0.45, 0.18)
# Corners in the order they are preferred, with where each sits in axes fractions.
_CORNERS = (("lower right", (1, 0)), ("upper right", (1, 1)), ("upper left", (0, 1)),
            ("lower left", (0, 0)))


def free_corner(axis: Axes, x: np.ndarray, y: np.ndarray) -> str:
    """The corner of ``axis`` whose legend box covers the fewest of the data points (x, y)."""
    axis.get_xlim(), axis.get_ylim()  # the pending autoscale, so that transData is final
    points = axis.transAxes.inverted().transform(
        axis.transData.transform(np.column_stack([np.ravel(x), np.ravel(y)])))
    width, height = _LEGEND_BOX

    def covered(corner: tuple[int, int]) -> int:
        cx, cy = corner
        inside_x = points[:, 0] >= 1 - width if cx else points[:, 0] <= width
        inside_y = points[:, 1] >= 1 - height if cy else points[:, 1] <= height
        return int(np.sum(inside_x & inside_y))

    return min(_CORNERS, key=lambda item: covered(item[1]))[0]


def _is_geometric(values):
    values = np.asarray(values)
    if values.size < 3 or np.any(values <= 0):
        return False
    ratios = values[1:] / values[:-1]
    return bool(np.allclose(ratios, ratios[0])) and not np.allclose(ratios, 1.0)


def _time_axes(rows, figsize=(9, 2.4)):
    """A column of ``rows`` empty axes over time, kept for the next figure of its shape."""

    def make() -> Figure:
        figure = fixed_layout.new_figure((figsize[0], figsize[1] * rows), dpi=100)
        figure.subplots(rows, 1, sharex=True, squeeze=False)[-1, 0].set_xlabel("time [s]")
        return figure

    figure = fixed_layout.kept_figure(("time", rows, figsize), make)
    return figure, np.array(figure.axes)


def _save_time_figure(figure, path, title):
    fixed_layout.save_column(figure, path, title=textwrap.fill(title, 90))


def _mark_divergence(axes, log):
    if log.diverged:
        for axis in axes:
            axis.axvline(log.diverged_at, color="r", linestyle=":", label="stopped: diverged")


def plot_tcp_response(log: LogFigureData, run: RunFigureData, path: str | os.PathLike, *,
                      title: str = "TCP response") -> None:
    """Fig. 6 / Fig. 9 top: TCP position against its target, and the error norm."""
    figure, axes = _time_axes(2)
    for i, name in enumerate("xyz"):
        if np.ptp(log.tcp_des[:, i]) > 0 or np.ptp(run.tcp_position[:, i]) > 1e-4:
            line = axes[0].plot(run.time, run.tcp_position[:, i], label=f"{name}")[0]
            axes[0].plot(run.time, log.tcp_des[:, i], "--", color=line.get_color(), label=f"{name} desired")
    axes[0].set_ylabel("TCP position [m]")
    if axes[0].get_lines():
        axes[0].legend(loc="best", fontsize="small")
    else:  # a run stopped at once, or a target that never moved
        axes[0].text(0.5, 0.5, "no TCP coordinate moved by more than 0.1 mm", ha="center",
                     transform=axes[0].transAxes)
    axes[1].plot(run.time, 100 * run.tcp_error)
    axes[1].axhline(1.0, color="0.6", linestyle="--", linewidth=0.8, label="1 cm band")
    axes[1].set_ylabel("TCP error [cm]")
    axes[1].legend(loc="best", fontsize="small")
    _mark_divergence(axes, log)
    _save_time_figure(figure, path, title)


def plot_energy(log: LogFigureData, run: RunFigureData, path: str | os.PathLike, *,
                title: str = "Energy of eq. (24)") -> None:
    """Fig. 7: kinetic energy with the admittance inertia, potential V_imp, their sum."""
    figure, axes = _time_axes(3)
    for axis, values, label in [
        (axes[0], run.kinetic, "kinetic [J]"),
        (axes[1], run.potential, "potential [J]"),
        (axes[2], run.storage, "total V [J]"),
    ]:
        axis.plot(run.time, values)
        axis.set_ylabel(label)
    _mark_divergence(axes, log)
    _save_time_figure(figure, path, title)


def plot_base(log: LogFigureData, path: str | os.PathLike, *, title: str = "Base position") -> None:
    """Fig. 9 centre: the base coordinates and the admittance's desired ones."""
    figure, axes = _time_axes(1)
    for i in range(log.r_des.shape[1]):
        line = axes[0].plot(log.time, log.q[:, i], label=f"r{i + 1}")[0]
        axes[0].plot(log.time, log.r_des[:, i], "--", color=line.get_color(), label=f"r{i + 1} desired")
    axes[0].set_ylabel("base [m, rad]")
    axes[0].legend(loc="best", fontsize="small")
    _mark_divergence(axes, log)
    _save_time_figure(figure, path, title)


def plot_joint(log: LogFigureData, joint: int, path: str | os.PathLike, *, title: str,
               compensation_torque: np.ndarray | None = None) -> None:
    """Fig. 8: one upper-body joint's position, velocity, torque (and compensation)."""
    rows = 4 if compensation_torque is not None else 3
    figure, axes = _time_axes(rows)
    nr = log.r_des.shape[1]
    axes[0].plot(log.time, log.q[:, nr + joint])
    axes[0].set_ylabel("position [rad]")
    axes[1].plot(log.time, log.v[:, nr + joint])
    axes[1].set_ylabel("velocity [rad/s]")
    axes[2].plot(log.time, log.tau_q[:, joint])
    axes[2].set_ylabel("torque [Nm]")
    if compensation_torque is not None:
        axes[3].plot(log.time, compensation_torque)
        axes[3].set_ylabel("compensation\ntorque [Nm]")
    _mark_divergence(axes, log)
    _save_time_figure(figure, path, title)


def drawn_links(plant: MultibodyPlant) -> list[tuple[RigidBody, RigidBody]]:
    """(parent, child) body pairs a snapshot draws: the joints the upper body moves.

    A link welded to the base (a caster, an antenna) would draw a stray segment
    from the base's origin, so only bodies that a non-base joint moves are drawn.
    """
    joints = [plant.get_joint(index) for index in plant.GetJointIndices()]
    world = plant.world_body().index()
    moving = [j.index() for j in joints if j.num_velocities() and j.parent_body().index() != world]
    moved = set(plant.GetBodiesKinematicallyAffectedBy(moving)) if moving else set()
    return [
        (joint.parent_body(), joint.child_body())
        for joint in joints
        if joint.parent_body().index() != world and joint.child_body().index() in moved
    ]


def plot_snapshots(plant: MultibodyPlant, log: LogFigureData, run: RunFigureData,
                   path: str | os.PathLike, *, title: str, count: int = 4) -> None:
    """Figs. 10-11: the robot from the side and from above at a few instants.

    Green + is the initial platform position, green x the initial and desired TCP;
    red + and red x are the actual platform and TCP.
    """
    context = plant.CreateDefaultContext()
    links = drawn_links(plant)
    end = log.time[-1] if not log.diverged else log.diverged_at
    times = np.linspace(log.time[0], end, count)
    figure = fixed_layout.kept_figure(("snapshots", count), lambda: _snapshot_grid(count))
    axes = np.array(figure.axes).reshape(2, count)
    for column, time in enumerate(times):
        k = int(np.searchsorted(log.time, time, side="left").clip(0, log.time.size - 1))
        plant.SetPositions(context, log.q[k])
        # (link, end, xyz): each drawn link from its parent's origin to its child's.
        segments = np.array([[body.EvalPoseInWorld(context).translation() for body in pair]
                             for pair in links]).reshape(-1, 2, 3)
        for row, (i, j, label) in enumerate([(0, 2, "z [m]"), (0, 1, "y [m]")]):
            axis = axes[row, column]
            axis.add_collection(LineCollection(segments[:, :, [i, j]], colors="0.35",
                                               linewidths=2, capstyle="projecting"))
            tcp = run.tcp_position[k]
            axis.plot(log.q[0, 0], 0 if j == 2 else log.q[0, 1], "g+", markersize=14, mew=2)
            axis.plot(log.tcp_des[0, i], log.tcp_des[0, j], "gx", markersize=10, mew=2)
            axis.plot(log.q[k, 0], 0 if j == 2 else log.q[k, 1], "r+", markersize=14, mew=2)
            axis.plot(tcp[i], tcp[j], "rx", markersize=10, mew=2)
            axis.set_aspect("equal", adjustable="datalim")
            axis.set_xlabel("x [m]")
            axis.set_ylabel(label)
            if row == 0:
                # At y = 1, as fixed_layout.save_grid expects.
                axis.set_title(f"t = {log.time[k]:.2f} s", y=1.0)
    fixed_layout.save_grid(figure, path, title=textwrap.fill(title, 30 * count))


def _snapshot_grid(count):
    figure = fixed_layout.new_figure((3.2 * count, 6.4), dpi=90)
    figure.subplots(2, count)
    return figure


def plot_comparison(logs: Mapping[str, Mapping[str, np.ndarray]], path: str | os.PathLike, *,
                    title: str, joint_name: str) -> None:
    """Figs. 6-9 as in the paper: with and without compensation on the same axes.

    Args:
        logs: label -> the arrays of a run's log.npz.
        joint_name: the joint of the joint-level panels (Fig. 8).
    """
    figure, axes = _time_axes(6, figsize=(9, 1.9))
    for label, log in logs.items():
        time = log["time"]
        names = [str(n) for n in log["joint_names"]]
        j = names.index(joint_name)
        forward = log["analysis_tcp_position"][:, 0] - log["analysis_tcp_position"][0, 0]
        axes[0].plot(time, forward, label=label)
        axes[1].plot(time, 100 * log["analysis_tcp_error"], label=label)
        axes[2].plot(time, log["analysis_storage"], label=label)
        axes[3].plot(time, log["q"][:, 0], label=label)
        axes[4].plot(time, log["q"][:, int(log["joint_positions"][j])], label=label)
        axes[5].plot(time, log["tau_q"][:, j], label=label)
    for axis, ylabel in zip(axes, [
        "TCP forward [m]", "TCP error [cm]", "energy V [J]", "base x [m]",
        f"{joint_name}\nposition [rad]", f"{joint_name}\ntorque [Nm]",
    ]):
        axis.set_ylabel(ylabel)
        axis.legend(loc="best", fontsize="small")
    _save_time_figure(figure, path, title)
