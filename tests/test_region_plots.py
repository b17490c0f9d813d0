"""wbimp_drake.output.region_plots: the hardware-like region's classes and figure."""

import math
import types

import numpy as np

from conftest import is_png
from wbimp_drake.output.region_plots import CLASSES, cell_class, plot_region


def _point(a=True, b=False, c=True, limit_time=math.nan, rate=-0.1):
    return types.SimpleNamespace(checks={"a": a, "b": b, "c": c}, limit_time=limit_time,
                                 poles={("Table 3", False): (rate, 0.2)})


def test_cell_classes():
    assert CLASSES[cell_class(_point(a=False))][0] == "(a) or (c) fails"
    assert cell_class(_point(c=False, b=True)) == 0
    assert cell_class(_point(b=True)) == 3
    assert cell_class(_point()) == 1  # E3 stable, not simulated
    assert cell_class(_point(limit_time=math.inf)) == 2


def test_region_figure(tmp_path, closed_figures):
    bandwidths, delays = (50.0, 100.0), (0.0, 0.01)
    points = {(50.0, 0.0): _point(b=True), (100.0, 0.0): _point(limit_time=2.25, rate=0.31),
              (50.0, 0.01): _point(a=False), (100.0, 0.01): _point(limit_time=math.inf)}
    plot_region(points, bandwidths, delays, tmp_path / "region.png", title="region")
    assert is_png(tmp_path / "region.png")
    axis = closed_figures[0].axes[0]
    assert (axis.get_xlabel(), axis.get_ylabel()) == ("lag bandwidth (rad/s)", "delay (s)")
    assert [t.get_text() for t in axis.get_xticklabels()] == ["50", "100"]
    texts = sorted(t.get_text() for t in axis.texts)
    assert texts == sorted(["-0.10/s", "+0.31/s\n2.25 s", "-0.10/s", "-0.10/s\nno limit"])
    # Rows are delays, columns bandwidths, worst class 0.
    image = axis.get_images()[0].get_array()
    np.testing.assert_array_equal(image, [[3, 2], [0, 2]])
