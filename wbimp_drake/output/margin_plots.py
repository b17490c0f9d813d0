"""Figures of the margin study: delay and bandwidth margin maps, Bode and Nyquist plots."""

from __future__ import annotations

import os
import textwrap
from collections.abc import Mapping
from typing import Protocol

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.colors import ListedColormap, LogNorm  # noqa: E402


class MarginMapData(Protocol):
    """What plot_margin_maps reads of margin maps (studies/tune.py's MarginMaps)."""

    m_adm: np.ndarray
    d_adm: np.ndarray
    delay: dict[bool, np.ndarray]
    bandwidth: dict[bool, np.ndarray]


class LoopMarginData(Protocol):
    """What the Bode and Nyquist plots read of analysis/margins.py's ClassicMargins."""

    method: str
    gain_margin: float
    phase_margin: float
    crossover: float
    delay_margin: float
    frequencies: np.ndarray
    loci: np.ndarray


# Colours of the two ends a log scale cannot show.
UNSTABLE_COLOUR = "#8b0000"  # delay margin 0: unstable without any delay; no bandwidth helps
UNBOUNDED_COLOUR = "#d9d9d9"  # no crossing: any delay; every bandwidth down to the scan's lowest
UNRESOLVED_COLOUR = "#6e6e6e"  # NaN: a verdict the margin rests on is unresolved


def _panel(axis, maps, values, *, label, unit, low_is_bad, markers, contour=None):
    """One margin map: finite positive values on a log colour scale, 0, inf and NaN
    (unresolved) flat."""
    finite = np.isfinite(values) & (values > 0)
    shown = np.where(finite, values, np.nan)
    lo, hi = (np.nanmin(shown), np.nanmax(shown)) if finite.any() else (1.0, 10.0)
    hi = max(hi, lo * 1.01)
    bad_low, bad_high = (UNSTABLE_COLOUR, UNBOUNDED_COLOUR) if low_is_bad else (
        UNBOUNDED_COLOUR, UNSTABLE_COLOUR)
    flat = np.where(values == 0, 0.0, np.where(np.isinf(values), 1.0,
                                                np.where(np.isnan(values), 2.0, np.nan)))
    axis.pcolormesh(maps.d_adm, maps.m_adm, np.ma.masked_invalid(flat),
                    cmap=ListedColormap([bad_low, bad_high, UNRESOLVED_COLOUR]), vmin=0, vmax=2,
                    shading="nearest")
    unresolved = int(np.isnan(values).sum())
    if unresolved:
        label += f" ({unresolved} unresolved)"
    mesh = axis.pcolormesh(maps.d_adm, maps.m_adm, np.ma.masked_invalid(shown),
                           norm=LogNorm(vmin=lo, vmax=hi), cmap="viridis" if low_is_bad
                           else "viridis_r", shading="nearest")
    if contour is not None and finite.sum() > 3 and lo < contour < hi:
        lines = axis.contour(maps.d_adm, maps.m_adm, np.where(np.isinf(values), 1e9, values),
                             levels=[contour], colors="w", linewidths=1.5)
        axis.clabel(lines, fmt=lambda v: f"{v:g} {unit}", fontsize=8)
    for name, (m_adm, d_adm) in (markers or {}).items():
        axis.plot(d_adm, m_adm, "r*", markersize=12, markeredgecolor="w")
        axis.annotate(name, (d_adm, m_adm), textcoords="offset points", xytext=(-8, 6),
                      ha="right", fontsize=8, fontweight="bold", color="w")
    axis.set_title(label, fontsize=10)
    axis.set_xscale("log")
    axis.set_yscale("log")
    return mesh


def plot_margin_maps(maps: MarginMapData, path: str | os.PathLike, *, title: str = "",
                     markers: Mapping[str, tuple[float, float]] | None = None,
                     target: float | None = None) -> None:
    """Delay margins (top) and lowest stable lag bandwidths (bottom), without and with
    compensation. Dark red: unstable without delay / at every bandwidth; light grey: no
    delay destabilizes / every bandwidth is stable; dark grey: unresolved. ``markers`` ({name: (m_adm,
    d_adm)}) are drawn on the compensated delay margin map, with the ``target``
    delay margin's contour."""
    rows = [("delay margin", maps.delay, "s", True)]
    if maps.bandwidth:
        rows.append(("lowest stable lag bandwidth", maps.bandwidth, "rad/s", False))
    figure, axes = plt.subplots(len(rows), 2, figsize=(11, 4.4 * len(rows)), squeeze=False,
                                sharex=True, sharey=True, constrained_layout=True)
    for row, (what, values, unit, low_is_bad) in zip(axes, rows):
        for axis, compensation in zip(row, (False, True)):
            mode = "with compensation" if compensation else "without compensation"
            mesh = _panel(axis, maps, values[compensation], label=f"{what}, {mode}", unit=unit,
                          low_is_bad=low_is_bad,
                          markers=markers if compensation and unit == "s" else None,
                          contour=target if unit == "s" and compensation else None)
        figure.colorbar(mesh, ax=row, shrink=0.9).set_label(f"{what} [{unit}]")
    for axis in axes[-1]:
        axis.set_xlabel(r"$d_\mathrm{adm}$ [kg/s]")
    for row in axes:
        row[0].set_ylabel(r"$m_\mathrm{adm}$ [kg]")
    figure.suptitle(title or "Margins over the admittance")
    figure.savefig(path, dpi=110, format="png")
    plt.close(figure)


def plot_bode(classic: LoopMarginData, path: str | os.PathLike, *, title: str = "") -> None:
    """|lambda_i(L(j w))| and arg lambda_i: the Bode plot of each locus (one for SISO)."""
    figure, (magnitude, phase) = plt.subplots(2, 1, figsize=(8, 6), sharex=True,
                                              constrained_layout=True)
    w = classic.frequencies
    for k in range(classic.loci.shape[1]):
        magnitude.semilogx(w, 20 * np.log10(np.abs(classic.loci[:, k])), ".", markersize=1.5,
                           label="eigenvalues of L(jw)" if k == 0 else None)
        phase.semilogx(w, np.degrees(np.angle(classic.loci[:, k])), ".", markersize=1.5)
    magnitude.axhline(0.0, color="k", linewidth=0.8)
    phase.axhline(-180.0, color="k", linewidth=0.8)
    phase.axhline(180.0, color="k", linewidth=0.8)
    if np.isfinite(classic.crossover):
        for axis in (magnitude, phase):
            axis.axvline(classic.crossover, color="r", linestyle="--", linewidth=1)
    magnitude.set_ylabel("|L| [dB]")
    phase.set_ylabel("arg L [deg]")
    phase.set_xlabel(r"$\omega$ [rad/s]")
    magnitude.legend(fontsize=8)
    figure.suptitle(_wrapped(title, classic), fontsize=9)
    figure.savefig(path, dpi=110, format="png")
    plt.close(figure)


def plot_nyquist(classic: LoopMarginData, path: str | os.PathLike, *, title: str = "") -> None:
    """The loci of L(j w) in the complex plane, the unit circle and the point -1."""
    figure, axis = plt.subplots(figsize=(6.5, 6), constrained_layout=True)
    for k in range(classic.loci.shape[1]):
        locus = classic.loci[:, k]
        axis.plot(locus.real, locus.imag, ".", markersize=1.5, color="C0",
                  label="eigenvalues of L(jw), w > 0" if k == 0 else None)
        axis.plot(locus.real, -locus.imag, ".", markersize=0.8, color="0.6")
    circle = np.exp(1j * np.linspace(0, 2 * np.pi, 200))
    axis.plot(circle.real, circle.imag, "k:", linewidth=0.8)
    axis.plot([-1], [0], "r+", markersize=12)
    reach = np.abs(classic.loci)
    limit = min(5.0, max(1.5, float(np.percentile(reach, 99)) * 1.1))
    axis.set_xlim(-limit, limit)
    axis.set_ylim(-limit, limit)
    axis.set_aspect("equal")
    axis.set_xlabel("Re L")
    axis.set_ylabel("Im L")
    axis.legend(fontsize=8)
    figure.suptitle(_wrapped(title, classic), fontsize=9)
    figure.savefig(path, dpi=110, format="png")
    plt.close(figure)


def _wrapped(title, classic):
    return "\n".join(textwrap.wrap(title, 80) + textwrap.wrap(_margins_line(classic), 80))


def _margins_line(classic):
    return (f"{classic.method}: gain margin {classic.gain_margin:.3g}, phase margin "
            f"{classic.phase_margin:.1f} deg at {classic.crossover:.3g} rad/s, delay margin "
            f"{classic.delay_margin:.4g} s")
