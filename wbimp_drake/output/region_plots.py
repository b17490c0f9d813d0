"""The figure of the hardware-like region (wbimp_drake.studies.reproduce.hardware_region)."""

from __future__ import annotations

import math
import os
import textwrap
from collections.abc import Mapping, Sequence
from typing import Protocol

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.colors import ListedColormap  # noqa: E402
from matplotlib.patches import Patch  # noqa: E402


class RegionCell(Protocol):
    """What a cell reads of studies/reproduce/hardware_region.py's RegionPoint."""

    poles: dict  # {(admittance label, compensation): (max real part 1/s, damping ratio)}
    limit_time: float  # s; nan: not simulated
    checks: dict  # "a", "b", "c" -> bool or None


# The classes a lag-platform cell is drawn in, worst first.
CLASSES = (
    ("(a) or (c) fails", "#bdbdbd"),
    ("(a), (c) hold; E3 without compensation stable", "#9ecae1"),
    ("(a), (c) hold; torso-pitch limit later, or not reached", "#fdae6b"),
    ("(a), (b), (c) hold", "#31a354"),
)


def cell_class(point: RegionCell) -> int:
    """The index into CLASSES of one RegionPoint."""
    checks = point.checks
    if not (checks.get("a") and checks.get("c")):
        return 0
    if checks.get("b"):
        return 3
    return 1 if math.isnan(point.limit_time) else 2  # nan: E3 stable, not simulated


def plot_region(points: Mapping[tuple[float, float], RegionCell], bandwidths: Sequence[float],
                delays: Sequence[float], path: str | os.PathLike, *, title: str = "",
                table3: str = "Table 3") -> None:
    """Cells over (bandwidth, delay), coloured by class, each annotated with Table 3's
    max real part without compensation and, where simulated, the time to the limit.

    ``points``: {(bandwidth, delay): RegionPoint}.
    """
    classes = np.array([[cell_class(points[b, d]) for b in bandwidths] for d in delays])
    figure, axes = plt.subplots(figsize=(1.5 * len(bandwidths) + 2.5, 0.9 * len(delays) + 2.4))
    axes.imshow(classes, cmap=ListedColormap([color for _, color in CLASSES]),
                vmin=-0.5, vmax=len(CLASSES) - 0.5, origin="lower", aspect="auto")
    for row, delay in enumerate(delays):
        for column, bandwidth in enumerate(bandwidths):
            point = points[bandwidth, delay]
            text = f"{point.poles[table3, False][0]:+.2f}/s"
            if not math.isnan(point.limit_time):
                text += "\n" + (f"{point.limit_time:.2f} s" if math.isfinite(point.limit_time)
                                else "no limit")
            axes.text(column, row, text, ha="center", va="center", fontsize=8)
    axes.set_xticks(range(len(bandwidths)), [f"{b:g}" for b in bandwidths])
    axes.set_yticks(range(len(delays)), [f"{d:g}" for d in delays])
    axes.set_xlabel("lag bandwidth (rad/s)")
    axes.set_ylabel("delay (s)")
    axes.legend(handles=[Patch(color=color, label=label) for label, color in CLASSES],
                loc="upper center", bbox_to_anchor=(0.5, -0.2), ncol=2, fontsize=8)
    figure.suptitle(textwrap.fill(title, 80), fontsize=10)
    figure.tight_layout()
    figure.savefig(path, dpi=110, format="png")
    plt.close(figure)
