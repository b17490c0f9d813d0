"""Figures laid out once from their labels' sizes, and kept from one call to the next.

The figures of a run (output/plots.py) are drawn for every run of a sweep or of
``wbimp reproduce``, so what they cost besides drawing adds up:

- a layout engine (constrained_layout) measures every tick label twice more and draws
  the whole figure once more at each savefig, and matplotlib places each axis label by
  measuring the tick labels once more; here the labels are measured once, with the
  renderer savefig draws with, and the margins and the axis labels are placed from
  that (save_column, save_grid, save_row);
- a new Figure makes its axes and all their tick artists anew, about a third of what
  drawing a run figure costs; kept_figure keeps one figure per shape and empties it
  for the next call instead. Drawn again, a figure has the same pixels.

The kept figures are not pyplot's: no figure manager holds them, and plt.close("all")
leaves them alone.
"""

import os
from collections.abc import Callable, Hashable

import matplotlib as mpl
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.font_manager import FontProperties
from matplotlib.text import Text
from matplotlib.transforms import ScaledTranslation

PAD = 0.05  # inches between a label and the figure's edge
RIGHT = 0.1  # inches right of the axes: half of a last x tick label, at most
ROW_GAP = 0.15  # inches between stacked axes that share x
COLUMN_GAP = 0.15  # inches at least between axes side by side
COLORBAR_GAP = 0.5  # inches between a row of axes and its colorbar
COLORBAR_SHRINK = 0.9  # a colorbar's height, a fraction of its row's
COLORBAR_ASPECT = 20  # a colorbar's height over its width, as figure.colorbar's

_KEPT = {}


def new_figure(figsize: tuple[float, float], *, dpi: float) -> Figure:
    """A Figure drawn by Agg at ``dpi``, so its canvas's renderer is savefig's."""
    figure = Figure(figsize=figsize, dpi=dpi)
    FigureCanvasAgg(figure)
    return figure


def kept_figure(shape: Hashable, make: Callable[[], Figure]) -> Figure:
    """The figure kept for ``shape`` (a hashable key; ``make()`` makes the figure the
    first time), emptied of the lines, collections, texts and legends the last call
    drew and with its data limits and colour cycle reset; its axes, their labels and
    titles stay as the last call left them."""
    figure = _KEPT.get(shape)
    if figure is None:
        figure = _KEPT[shape] = make()
        return figure
    for axis in figure.axes:
        for artist in [*axis.lines, *axis.collections, *axis.texts]:
            artist.remove()
        if axis.get_legend() is not None:
            axis.get_legend().remove()
        axis.set_prop_cycle(None)
        axis.relim()
        axis.autoscale()
    return figure


def save_column(figure: Figure, path: str | os.PathLike, *, title: str) -> None:
    """Titles, lays out and writes a column of axes that share x (x tick labels and
    x label on the bottom axes only)."""
    axes = figure.axes
    renderer = figure.canvas.get_renderer()
    top = _suptitle(figure, title, renderer)
    bottom = PAD + max(_place_x_label(axis, renderer) for axis in axes)
    # Heights first: the number of y ticks, hence their labels, depends on them.
    _place_grid(figure, left=PAD, right=RIGHT, top=top, bottom=bottom, row_gap=ROW_GAP)
    rooms = [_place_y_label(axis, renderer) for axis in axes]
    if any(has_offset for _, has_offset in rooms):
        # An offset (1e-3, +0.3) is written above the axes' top left corner: below the
        # title, or below the x tick marks of the axes above.
        offset = (axes[0].yaxis.OFFSETTEXTPAD / 72
                  + _line_height(renderer, mpl.rcParams["ytick.labelsize"]))
        top += offset if rooms[0][1] else 0.0
        below_ticks = mpl.rcParams["xtick.major.size"] / 72 + PAD
        gap = max(ROW_GAP, below_ticks + offset) if any(o for _, o in rooms[1:]) else ROW_GAP
        _place_grid(figure, left=PAD, right=RIGHT, top=top, bottom=bottom, row_gap=gap)
        rooms = [_place_y_label(axis, renderer) for axis in axes]  # at the final heights
    figure.subplots_adjust(left=(PAD + max(room for room, _ in rooms)) / figure.get_figwidth())
    figure.savefig(path, dpi=figure.dpi)


def save_grid(figure: Figure, path: str | os.PathLike, *, title: str) -> None:
    """Titles, lays out and writes a grid of axes, each with its x and y labels, the
    top row's with a title set at y=1 (``set_title(..., y=1.0)``: where matplotlib
    would put it after measuring the axes for tick labels on top)."""
    axes = figure.axes
    renderer = figure.canvas.get_renderer()
    titles = _text_height(axes[0].title, renderer) + mpl.rcParams["axes.titlepad"] / 72
    top = _suptitle(figure, title, renderer) + titles
    below = max(_place_x_label(axis, renderer) for axis in axes)
    rows = dict(top=top, bottom=PAD + below, row_gap=below)
    # An equal aspect sets the limits from the axes' shapes, and the limits the tick
    # labels: first the shapes with typical margins, then the margins for the labels.
    _place_grid(figure, left=PAD + 0.6, right=RIGHT, column_gap=0.7, **rows)
    for axis in axes:
        axis.apply_aspect()
    room = max(_place_y_label(axis, renderer)[0] for axis in axes)
    _place_grid(figure, left=PAD + room, right=RIGHT, column_gap=room + RIGHT, **rows)
    figure.savefig(path, dpi=figure.dpi)


def save_row(figure: Figure, path: str | os.PathLike, *, title: str,
             colorbar_axes: Axes) -> None:
    """Titles, lays out and writes a row of axes that share y (y tick labels and y label
    on the first only), each with an x label and a title set at y=1, and right of them
    ``colorbar_axes``: a vertical colorbar, as high as COLORBAR_SHRINK of the row and
    centred on it, with its tick labels and label on its right."""
    axes = [axis for axis in figure.axes if axis is not colorbar_axes]
    renderer = figure.canvas.get_renderer()
    titles = (max(_text_height(axis.title, renderer) for axis in axes)
              + mpl.rcParams["axes.titlepad"] / 72)
    rows = dict(top=_suptitle(figure, title, renderer) + titles,
                bottom=PAD + max(_place_x_label(axis, renderer) for axis in axes))
    right = COLORBAR_GAP + _place_colorbar(colorbar_axes, renderer, **rows)
    # The axes' widths set their x ticks: first typical margins, then the margins and
    # gaps for the y tick labels and for x tick labels reaching past the axes' sides.
    _place_grid(figure, left=PAD + 0.6, right=right, column_gap=COLUMN_GAP, **rows)
    reach = [_x_reach(axis, renderer) for axis in axes]
    left = PAD + max(_place_y_label(axes[0], renderer)[0], reach[0][0])
    gap = max([COLUMN_GAP] + [PAD + past_right + past_left for (_, past_right), (past_left, _)
                              in zip(reach[:-1], reach[1:])])
    _place_grid(figure, left=left, right=right, column_gap=gap, **rows)
    figure.savefig(path, dpi=figure.dpi)


def _place_colorbar(axis, renderer, *, top, bottom):
    """Places a vertical colorbar's axes at the figure's right edge, centred between
    the ``top`` and ``bottom`` margins (inches), and its label right of its tick labels;
    returns the inches from the colorbar's left side to the figure's edge."""
    width, height = axis.get_figure().get_size_inches()
    span = height - top - bottom
    length = COLORBAR_SHRINK * span
    bounds = (length / COLORBAR_ASPECT / width, length / height)
    y0 = (bottom + (1 - COLORBAR_SHRINK) / 2 * span) / height
    # Its height sets its ticks, their labels the room right of it.
    axis.set_position((0.0, y0, *bounds))
    widest = max((w for _, w, _ in _tick_labels(axis.yaxis, renderer)), default=0.0)
    ticks = _tick_room("y") + widest + mpl.rcParams["axes.labelpad"] / 72
    axis.yaxis.set_label_coords(1.0, 0.5, transform=_shifted(axis, ticks, 0.0))
    label = axis.yaxis.label.get_window_extent(renderer).width / renderer.dpi
    room = length / COLORBAR_ASPECT + ticks + label + PAD
    axis.set_position((1 - room / width, y0, *bounds))
    return room


def _x_reach(axis, renderer):
    """Inches the x tick labels reach past the axes' (left, right) sides; 0 within."""
    box = axis.bbox
    low = axis.get_ylim()[0]
    past_left = past_right = 0.0
    for loc, width, _ in _tick_labels(axis.xaxis, renderer):
        x = (axis.transData.transform((loc, low))[0] - box.x0) / renderer.dpi
        past_left = max(past_left, width / 2 - x)
        past_right = max(past_right, x + width / 2 - box.width / renderer.dpi)
    return past_left, past_right


def _text_height(text, renderer):
    return text.get_window_extent(renderer).height / renderer.dpi


def _line_height(renderer, size):
    """Inches of a one-line label of ``size`` (points or a name: "medium"), as
    matplotlib sizes one: the ascent of "l" and the descent of "p"."""
    _, height, _ = renderer.get_text_width_height_descent("lp", FontProperties(size=size), False)
    return height / renderer.dpi


def _suptitle(figure, title, renderer):
    """Writes the figure's title at its top edge; returns the inches it takes."""
    text = figure.suptitle(title, y=1 - PAD / figure.get_size_inches()[1], va="top")
    return 2 * PAD + _text_height(text, renderer)


def _tick_room(name):
    """Inches from an axes' edge to its ``name`` ("x", "y") tick labels."""
    return (mpl.rcParams[f"{name}tick.major.size"] + mpl.rcParams[f"{name}tick.major.pad"]) / 72


def _shifted(axis, dx, dy):
    """The axes' coordinates moved by (dx, dy) inches."""
    return axis.transAxes + ScaledTranslation(dx, dy, axis.get_figure().dpi_scale_trans)


def _tick_labels(axis_of, renderer):
    """(location, width, height) in inches of each tick label ``axis_of`` (an Axis)
    draws at its axes' current size: major and minor (a log axis labels some minor
    ticks), within the view limits, sized by a Text as the ticks' own are (mathtext
    too: a log axis writes 10^k)."""
    low, high = sorted(axis_of.get_view_interval())
    slack = 1e-9 * (high - low)
    size = mpl.rcParams[f"{axis_of.axis_name}tick.labelsize"]
    probe = Text(fontproperties=FontProperties(size=size))
    probe.set_figure(axis_of.get_figure(root=True))
    sizes = []
    for locs, formatter in [(axis_of.get_majorticklocs(), axis_of.get_major_formatter()),
                            (axis_of.get_minorticklocs(), axis_of.get_minor_formatter())]:
        for loc, label in zip(locs, formatter.format_ticks(locs)):
            if label and low - slack <= loc <= high + slack:
                probe.set_text(label)
                box = probe.get_window_extent(renderer)
                sizes.append((loc, box.width / renderer.dpi, box.height / renderer.dpi))
    return sizes


def _place_x_label(axis, renderer):
    """Places the x label below the x tick labels (a line high at least); returns the
    inches both take."""
    ticks = max((height for _, _, height in _tick_labels(axis.xaxis, renderer)), default=0.0)
    ticks = max(ticks, _line_height(renderer, mpl.rcParams["xtick.labelsize"]))
    below = _tick_room("x") + ticks + mpl.rcParams["axes.labelpad"] / 72
    axis.xaxis.set_label_coords(0.5, 0.0, transform=_shifted(axis, 0.0, -below))
    return below + _text_height(axis.xaxis.label, renderer)


def _place_y_label(axis, renderer):
    """Places the y label left of the y tick labels the axes will draw at their
    current size; returns (the inches both take, whether the y axis shows an offset)."""
    yaxis = axis.yaxis
    widest = max((width for _, width, _ in _tick_labels(yaxis, renderer)), default=0.0)
    left = _tick_room("y") + widest + mpl.rcParams["axes.labelpad"] / 72
    yaxis.set_label_coords(0.0, 0.5, transform=_shifted(axis, -left, 0.0))
    label = yaxis.label.get_window_extent(renderer).width / renderer.dpi
    return left + label, bool(yaxis.get_major_formatter().get_offset())


def _place_grid(figure, *, left, right, top, bottom, row_gap=0.0, column_gap=0.0):
    """figure.subplots_adjust with the margins and the gaps between axes in inches."""
    width, height = figure.get_size_inches()
    rows, columns = figure.axes[0].get_subplotspec().get_gridspec().get_geometry()
    cell_height = (height - top - bottom - (rows - 1) * row_gap) / rows
    cell_width = (width - left - right - (columns - 1) * column_gap) / columns
    figure.subplots_adjust(left=left / width, right=1 - right / width, bottom=bottom / height,
                           top=1 - top / height, hspace=row_gap / cell_height,
                           wspace=column_gap / cell_width)
