"""wbimp_drake.output.margin_plots: margin maps, Bode and Nyquist figures."""

import types

import numpy as np
from numpy.testing import assert_allclose

from conftest import is_png
from wbimp_drake.output import margin_plots

GRID = np.array([0.1, 1.0, 10.0])


def _classic():
    w = np.geomspace(0.1, 100.0, 50)
    loci = (2.0 / (1j * w * (1j * w + 1.0)))[:, None]  # L(s) = 2 / (s (s + 1))
    return types.SimpleNamespace(frequencies=w, loci=loci, crossover=1.25, method="SISO",
                                 gain_margin=np.inf, phase_margin=38.7, delay_margin=0.54)


def test_margin_maps_with_both_rows(tmp_path, closed_figures):
    delay = np.array([[0.0, 0.1, 0.5], [0.2, np.inf, 1.0], [0.3, 0.4, 2.0]])
    maps = types.SimpleNamespace(m_adm=GRID, d_adm=GRID, delay={False: delay, True: delay * 2},
                                 bandwidth={False: delay + 1.0, True: delay + 2.0})
    margin_plots.plot_margin_maps(maps, tmp_path / "maps.png", markers={"E3": (1.0, 1.0)}, target=0.5)
    assert is_png(tmp_path / "maps.png")
    figure = closed_figures[0]
    titles = [axis.get_title() for axis in figure.axes if axis.get_title()]
    assert titles == ["delay margin, without compensation", "delay margin, with compensation",
                      "lowest stable lag bandwidth, without compensation",
                      "lowest stable lag bandwidth, with compensation"]
    assert figure.axes[0].get_ylabel() == r"$m_\mathrm{adm}$ [kg]"
    assert figure.axes[2].get_xlabel() == r"$d_\mathrm{adm}$ [kg/s]"
    assert figure._suptitle.get_text() == "Margins over the admittance"


def test_bode_and_nyquist(tmp_path, closed_figures):
    classic = _classic()
    margin_plots.plot_bode(classic, tmp_path / "bode.png", title="loop")
    margin_plots.plot_nyquist(classic, tmp_path / "nyquist.png")
    assert is_png(tmp_path / "bode.png") and is_png(tmp_path / "nyquist.png")
    bode, nyquist = closed_figures
    magnitude, phase = bode.axes
    assert (magnitude.get_ylabel(), phase.get_ylabel()) == ("|L| [dB]", "arg L [deg]")
    assert_allclose(magnitude.get_lines()[0].get_ydata(),
                    20 * np.log10(np.abs(classic.loci[:, 0])), rtol=0, atol=1e-12)
    assert "SISO: gain margin inf, phase margin 38.7 deg at 1.25 rad/s, delay margin 0.54 s" in (
        bode._suptitle.get_text().replace("\n", " "))
    axis = nyquist.axes[0]
    assert (axis.get_xlabel(), axis.get_ylabel()) == ("Re L", "Im L")
    low, high = axis.get_xlim()
    assert low == -high and 1.5 <= high <= 5.0
