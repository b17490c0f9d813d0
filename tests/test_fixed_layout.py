"""wbimp_drake.output.fixed_layout: margins from the labels' sizes, kept figures."""

import numpy as np

from wbimp_drake.output import fixed_layout

from conftest import is_png


def _column(rows=3, title="a title\non two lines"):
    figure = fixed_layout.new_figure((6, 2 * rows), dpi=100)
    axes = figure.subplots(rows, 1, sharex=True)
    axes[-1].set_xlabel("time [s]")
    time = np.linspace(0.0, 2.0, 200)
    # Tick labels 8 characters wide, a two-line label, an offset (-3e-1) on the middle
    # axes and a legend.
    axes[0].plot(time, -2.5e-4 * np.sin(time), label="wide")
    axes[0].legend()
    axes[1].plot(time, -0.3 + 1e-5 * time)
    axes[2].plot(time, 40 * time)
    for axis, label in zip(axes, ["wide [m]", "offset [rad]", "two\nlines [Nm]"]):
        axis.set_ylabel(label)
    return figure, axes, title


def _extent(artist, renderer):
    return artist.get_window_extent(renderer)


def _drawn_tick_labels(axis, renderer, which="y"):
    """The extents of the tick labels drawn: visible, within the view limits, on
    either side (a colorbar's are on the right)."""
    axis_of = getattr(axis, f"{which}axis")
    low, high = sorted(axis_of.get_view_interval())
    return [_extent(label, renderer) for tick in axis_of.get_major_ticks()
            for label in (tick.label1, tick.label2)
            if label.get_visible() and label.get_text() and low <= tick.get_loc() <= high]


def test_a_column_keeps_every_label_inside_the_figure_and_clear_of_the_others(tmp_path):
    figure, axes, title = _column()
    fixed_layout.save_column(figure, tmp_path / "column.png", title=title)
    assert is_png(tmp_path / "column.png")
    renderer = figure.canvas.get_renderer()
    width, height = figure.bbox.width, figure.bbox.height
    suptitle = _extent(figure._suptitle, renderer)
    assert 0 < suptitle.y0 and suptitle.y1 <= height
    assert suptitle.y0 >= axes[0].get_tightbbox(renderer).y1  # clear of the axes below it
    for axis in axes:
        label = _extent(axis.yaxis.label, renderer)
        ticks = _drawn_tick_labels(axis, renderer)
        assert label.x0 >= 0  # not clipped
        # As matplotlib places it: labelpad (4 pt) left of the widest tick label.
        np.testing.assert_allclose(label.x1, min(t.x0 for t in ticks) - 4 / 72 * figure.dpi,
                                   atol=1.0)
        assert max(t.x1 for t in ticks) <= axis.bbox.x0
    offset = _extent(axes[1].yaxis.offsetText, renderer)
    # Below the x tick marks (3.5 pt) of the axes above.
    assert axes[1].yaxis.offsetText.get_text()
    assert offset.y1 <= axes[0].bbox.y0 - 3.5 / 72 * figure.dpi
    xlabel = _extent(axes[-1].xaxis.label, renderer)
    assert xlabel.y0 >= 0 and xlabel.y1 <= min(t.y0 for t in _drawn_tick_labels(axes[-1], renderer, "x"))
    assert axes[0].bbox.x1 <= width


def test_an_equal_aspect_grid_keeps_its_labels_and_titles_apart(tmp_path):
    figure = fixed_layout.new_figure((8, 5), dpi=90)
    axes = figure.subplots(2, 3)
    for k, axis in enumerate(axes.flat):
        axis.plot([0, 1 + k], [-0.5, 1.5], "k-")
        axis.set_aspect("equal", adjustable="datalim")
        axis.set_xlabel("x [m]")
        axis.set_ylabel("z [m]")
    for axis in axes[0]:
        axis.set_title("t = 1.00 s", y=1.0)
    fixed_layout.save_grid(figure, tmp_path / "grid.png", title="snapshots")
    renderer = figure.canvas.get_renderer()
    suptitle = _extent(figure._suptitle, renderer)
    for row in axes:
        for left, right in zip(row[:-1], row[1:]):  # a y label clear of the axes left of it
            assert _extent(right.yaxis.label, renderer).x0 >= left.bbox.x1
    for axis in axes[0]:
        title = _extent(axis.title, renderer)
        assert axis.bbox.y1 <= title.y0 and title.y1 <= suptitle.y0
    for upper, lower in zip(axes[0], axes[1]):  # the top row's x labels clear of the bottom row
        assert _extent(upper.xaxis.label, renderer).y0 >= lower.bbox.y1
    assert min(_extent(axis.xaxis.label, renderer).y0 for axis in axes[1]) >= 0
    assert _extent(axes[0, 0].yaxis.label, renderer).x0 >= 0


def _row(tmp_path):
    """Two log maps sharing y (mathtext tick labels, 10^k), two-line titles, and a
    colorbar with a two-line label."""
    figure = fixed_layout.new_figure((11, 4.6), dpi=110)
    axes = figure.subplots(1, 2, sharey=True)
    colorbar_axes = figure.add_axes((0.9, 0.1, 0.02, 0.8))
    edges = np.geomspace(1.0, 100.0, 9)  # 10^0 and 10^2 at the axes' sides
    for axis in axes:
        mesh = axis.pcolormesh(edges, edges, 1e-4 * np.outer(edges[1:], edges[1:]))
        axis.set_xscale("log")
        axis.set_yscale("log")
        axis.set_xlabel("d [kg/s]")
        axis.set_title("a title\non two lines", y=1.0)
    axes[0].set_ylabel("m [kg]")
    figure.colorbar(mesh, cax=colorbar_axes).set_label("a colorbar\non two lines")
    fixed_layout.save_row(figure, tmp_path / "row.png", title="a row", colorbar_axes=colorbar_axes)
    assert is_png(tmp_path / "row.png")
    return figure, axes, colorbar_axes


def test_a_row_with_a_colorbar_keeps_its_labels_inside_and_apart(tmp_path):
    figure, axes, colorbar_axes = _row(tmp_path)
    renderer = figure.canvas.get_renderer()
    width = figure.bbox.width
    suptitle = _extent(figure._suptitle, renderer)
    assert suptitle.y1 <= figure.bbox.height
    for axis in axes:
        title = _extent(axis.title, renderer)
        assert axis.bbox.y1 <= title.y0 and title.y1 <= suptitle.y0
        xlabel = _extent(axis.xaxis.label, renderer)
        x_ticks = _drawn_tick_labels(axis, renderer, "x")
        assert xlabel.y0 >= 0
        # As matplotlib places it: labelpad (4 pt) below the lowest tick label.
        np.testing.assert_allclose(xlabel.y1, min(t.y0 for t in x_ticks) - 4 / 72 * figure.dpi,
                                   atol=1.0)
    # Mathtext tick labels, taller than a line of text.
    assert "10^{2}" in "".join(tick.label1.get_text() for tick in axes[0].xaxis.get_major_ticks())
    ylabel = _extent(axes[0].yaxis.label, renderer)
    y_ticks = _drawn_tick_labels(axes[0], renderer)
    assert ylabel.x0 >= 0
    np.testing.assert_allclose(ylabel.x1, min(t.x0 for t in y_ticks) - 4 / 72 * figure.dpi, atol=1.0)
    # The left map's last x tick label (10^2) clear of the right map's first (10^0), at
    # the sides they share.
    left_ticks, right_ticks = (_drawn_tick_labels(axis, renderer, "x") for axis in axes)
    assert max(t.x1 for t in left_ticks) < min(t.x0 for t in right_ticks)
    # The colorbar: right of the maps and their labels, 0.9 as high and centred.
    assert colorbar_axes.bbox.x0 > max(t.x1 for t in right_ticks)
    np.testing.assert_allclose(colorbar_axes.bbox.height, 0.9 * axes[0].bbox.height, rtol=1e-9)
    np.testing.assert_allclose((colorbar_axes.bbox.y0 + colorbar_axes.bbox.y1) / 2,
                               (axes[0].bbox.y0 + axes[0].bbox.y1) / 2, rtol=1e-9)
    colorbar_ticks = _drawn_tick_labels(colorbar_axes, renderer)
    label = _extent(colorbar_axes.yaxis.label, renderer)
    assert colorbar_ticks and min(t.x0 for t in colorbar_ticks) >= colorbar_axes.bbox.x1
    np.testing.assert_allclose(label.x0, max(t.x1 for t in colorbar_ticks) + 4 / 72 * figure.dpi,
                               atol=1.0)
    assert label.x1 <= width


def _draw(figure_of, path, values, note):
    figure = fixed_layout.kept_figure("test", figure_of)
    axis = figure.axes[0]
    axis.plot(values, label="values")
    axis.plot(2 * values)  # the second colour of the cycle
    if note:
        axis.text(0.5, 0.5, note, transform=axis.transAxes)
    axis.legend()
    axis.set_ylabel("y")
    fixed_layout.save_column(figure, path, title="kept")
    return figure


def test_a_kept_figure_drawn_again_has_the_same_pixels(tmp_path, monkeypatch):
    monkeypatch.setattr(fixed_layout, "_KEPT", {})
    made = []

    def make():
        made.append(fixed_layout.new_figure((4, 3), dpi=80))
        made[-1].subplots(1, 1)
        return made[-1]

    first = _draw(make, tmp_path / "first.png", np.arange(5.0), note="")
    _draw(make, tmp_path / "other.png", np.linspace(-300.0, 1e4, 50), note="a note")
    again = _draw(make, tmp_path / "again.png", np.arange(5.0), note="")
    assert again is first and len(made) == 1
    assert (tmp_path / "again.png").read_bytes() == (tmp_path / "first.png").read_bytes()
    assert (tmp_path / "other.png").read_bytes() != (tmp_path / "first.png").read_bytes()
    # Only what the last call drew: two lines, its legend, no note.
    axis = again.axes[0]
    assert len(axis.lines) == 2 and not axis.texts
    assert [t.get_text() for t in axis.get_legend().get_texts()] == ["values"]
    assert axis.get_ylim()[1] < 10


def test_kept_figures_are_not_pyplots(tmp_path, monkeypatch):
    import matplotlib.pyplot as plt

    monkeypatch.setattr(fixed_layout, "_KEPT", {})
    open_before = plt.get_fignums()

    def make():
        figure = fixed_layout.new_figure((2, 2), dpi=50)
        figure.subplots(1, 1)
        return figure

    figure = fixed_layout.kept_figure("shape", make)
    assert plt.get_fignums() == open_before
    plt.close("all")
    assert fixed_layout.kept_figure("shape", make=None) is figure  # not made again
    fixed_layout.save_column(figure, tmp_path / "kept.png", title="after plt.close")
    assert is_png(tmp_path / "kept.png")
