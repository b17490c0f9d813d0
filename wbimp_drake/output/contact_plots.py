"""The figure of the contact stability maps: max real part over (surface stiffness,
m_adm) and (surface stiffness, d_adm), with and without compensation."""

import matplotlib

matplotlib.use("Agg")

import numpy as np  # noqa: E402
from matplotlib.colors import TwoSlopeNorm  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402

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
