"""Figures of the studies, drawn with matplotlib (no display needed)."""

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.colors import TwoSlopeNorm  # noqa: E402


def plot_polemap(polemap, path, *, title=""):
    """Fig. 4: max_real over (m_adm, d_adm) without and with compensation, side by side.

    Blue is stable, red unstable; the black line is the zero contour, where a pole
    pair crosses the imaginary axis.
    """
    maps = [
        ("without compensation", polemap.max_real_uncompensated),
        ("with compensation (17)", polemap.max_real_compensated),
    ]
    finite = np.concatenate([m[np.isfinite(m)] for _, m in maps])
    low = min(float(finite.min()), -1e-6)
    high = max(float(finite.max()), 1e-6)
    norm = TwoSlopeNorm(vmin=low, vcenter=0.0, vmax=high)
    figure, axes = plt.subplots(1, 2, figsize=(11, 4.6), sharey=True, constrained_layout=True)
    log_scale = _is_geometric(polemap.m_adm) and _is_geometric(polemap.d_adm)
    for axis, (label, values) in zip(axes, maps):
        mesh = axis.pcolormesh(
            polemap.d_adm, polemap.m_adm, values, norm=norm, cmap="RdBu_r", shading="nearest"
        )
        if values.shape[0] > 1 and values.shape[1] > 1 and values.min() < 0 < values.max():
            axis.contour(polemap.d_adm, polemap.m_adm, values, levels=[0.0], colors="k", linewidths=1.5)
            axis.contourf(
                polemap.d_adm,
                polemap.m_adm,
                values,
                levels=[polemap.tolerance, np.inf],
                colors="none",
                hatches=["//"],
            )
        unstable = float(np.mean(values > polemap.tolerance)) * 100.0
        axis.set_title(f"{label}\nunstable: {unstable:.1f} % of the grid")
        axis.set_xlabel(r"$d_\mathrm{adm}$ [kg/s]")
        if log_scale:
            axis.set_xscale("log")
            axis.set_yscale("log")
    axes[0].set_ylabel(r"$m_\mathrm{adm}$ [kg]")
    colorbar = figure.colorbar(mesh, ax=axes, shrink=0.9)
    colorbar.set_label("max real part of the closed-loop poles [1/s]\n(< 0 stable, > 0 unstable)")
    stiffness = np.atleast_1d(polemap.stiffness)
    figure.suptitle(title or f"Closed-loop stability, K = {np.array2string(stiffness, precision=3)}")
    figure.savefig(path, dpi=110, format="png")
    plt.close(figure)


def _is_geometric(values):
    values = np.asarray(values)
    if values.size < 3 or np.any(values <= 0):
        return False
    ratios = values[1:] / values[:-1]
    return bool(np.allclose(ratios, ratios[0])) and not np.allclose(ratios, 1.0)
