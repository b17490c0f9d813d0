"""The figures of contact: the stability maps (max real part over (surface stiffness,
m_adm) and (surface stiffness, d_adm), with and without compensation) and a run in
contact (its forces, its error along the surface, the wiped path)."""

import matplotlib

matplotlib.use("Agg")

import matplotlib.patches  # noqa: E402

import typing  # noqa: E402

import numpy as np  # noqa: E402
from matplotlib.colors import TwoSlopeNorm  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402



class Pane(typing.Protocol):
    """What the run figure reads of a surface (environment.config.SurfaceConfig)."""

    point: list[float]

    def unit_normal(self) -> np.ndarray: ...

    def axes(self) -> tuple[np.ndarray, np.ndarray]: ...

    def half_size(self) -> np.ndarray | None: ...


COLORBAR_LABEL = "max real part [1/s] (< 0 stable, > 0 unstable)"


def plot_contact_maps(stiffness: np.ndarray, axes_values: dict[str, np.ndarray],
                      maps: dict[tuple[str, bool, bool], np.ndarray], path: str, *, title: str = "") -> None:
    """Four panels (axis m_adm, d_adm) x (compensation off, on), the continuous map in
    colour with its zero contour in black, the sampled one's zero contour dashed
    where there is one. ``maps`` is ContactMaps.maps (analysis/contact_maps.py)."""
    figure = Figure(figsize=(11, 8.5), dpi=100)
    panels = figure.subplots(2, 2, sharex=True)
    finite = np.concatenate([m[np.isfinite(m)] for m in maps.values()] + [np.zeros(1)])
    norm = TwoSlopeNorm(vmin=min(float(finite.min()), -1e-6), vcenter=0.0,
                        vmax=max(float(finite.max()), 1e-6))
    mesh = None
    for row, axis_name in enumerate(("m_adm", "d_adm")):
        values = axes_values[axis_name]
        for column, compensation in enumerate((False, True)):
            panel = panels[row, column]
            continuous = maps[(axis_name, compensation, False)]
            mesh = panel.pcolormesh(stiffness, values, continuous.T, cmap="coolwarm", norm=norm, shading="nearest")
            if continuous.shape[0] > 1 and continuous.shape[1] > 1 and np.nanmin(continuous) < 0 < np.nanmax(continuous):
                panel.contour(stiffness, values, continuous.T, levels=[0.0], colors="k")
            sampled = maps.get((axis_name, compensation, True))
            if (sampled is not None and sampled.shape[0] > 1 and sampled.shape[1] > 1
                    and np.nanmin(sampled) < 0 < np.nanmax(sampled)):
                panel.contour(stiffness, values, sampled.T, levels=[0.0], colors="k", linestyles="--")
            panel.set_xscale("log")
            panel.set_yscale("log")
            panel.set_title(f"{'with' if compensation else 'without'} compensation", fontsize=10)
            panel.set_ylabel(r"$m_\mathrm{adm}$ [kg]" if axis_name == "m_adm" else r"$d_\mathrm{adm}$ [kg/s]")
            if row == 1:
                panel.set_xlabel("surface stiffness [N/m]")
    figure.colorbar(mesh, ax=panels, label=COLORBAR_LABEL)
    figure.suptitle(title or "Stability in contact (dashed: sampled, zero contour)")
    figure.savefig(path)


def plot_contact_run(time: np.ndarray, force_W: np.ndarray, tcp_error_along: np.ndarray,
                     tcp_position: np.ndarray, surface: Pane, band: list[float], wiped: np.ndarray | None,
                     path: str, *, title: str = "") -> None:
    """A run in contact: the normal force (N) with its band and the force along the
    surface (friction's), the TCP error along the surface (mm), and the TCP's path
    over the pane in its own axes, thick where it touches (the wiped strip).

    ``surface`` is the SurfaceConfig, ``force_W`` (N x 3) the contact force on the
    TCP, ``tcp_position`` (N x 3, m), ``band`` the force band ([] for none), ``wiped``
    the pane's wiped cells (environment/wiping.py ``wiped_cells``) or None."""
    normal = surface.unit_normal()
    pressing = -(force_W @ normal)
    along = np.linalg.norm(force_W + np.outer(pressing, normal), axis=1)
    figure = Figure(figsize=(11, 7), dpi=100)
    grid = figure.add_gridspec(2, 2, width_ratios=(1.6, 1.0))
    forces, errors, pane = figure.add_subplot(grid[0, 0]), figure.add_subplot(grid[1, 0]), figure.add_subplot(grid[:, 1])
    forces.plot(time, pressing, label="normal")
    forces.plot(time, along, label="along the surface")
    if band:
        forces.axhspan(band[0], band[1], color="0.85", zorder=0, label=f"band {band[0]:g}-{band[1]:g} N")
    forces.set_ylabel("contact force [N]")
    forces.legend(loc="best", fontsize="small")
    errors.plot(time, 1000 * tcp_error_along)
    errors.set_ylabel("TCP error along\nthe surface [mm]")
    errors.set_xlabel("time [s]")
    u, v = surface.axes()
    offset = tcp_position - np.asarray(surface.point, dtype=float)
    half = surface.half_size()
    if half is not None and wiped is not None:
        pane.imshow(wiped, origin="lower", extent=(-half[0], half[0], -half[1], half[1]), cmap="Blues",
                    vmin=0, vmax=2, interpolation="nearest")
        pane.add_patch(matplotlib.patches.Rectangle((-half[0], -half[1]), 2 * half[0], 2 * half[1],
                                                    fill=False, edgecolor="k"))
        pane.set_title(f"wiped (shaded): {100 * wiped.mean():.1f} % of the pane", fontsize=10)
    pane.plot(offset @ u, offset @ v, color="k", linewidth=0.8, label="TCP path")
    pane.set_aspect("equal")
    pane.set_xlabel("along the pane's width [m]")
    pane.set_ylabel("along its height [m]")
    pane.legend(loc="upper center", fontsize="small", bbox_to_anchor=(0.5, -0.2))
    figure.suptitle(title or "In contact")
    figure.savefig(path)
