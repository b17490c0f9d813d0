import linear3dof_analytic as analytic
import numpy as np
import pytest

from wbimp_drake.analysis.admittance_sweep import AdmittanceSweep
from wbimp_drake.analysis.polemap import (
    compute_polemap,
    max_real_exact,
    max_real_fast,
    save_polemap,
)
from wbimp_drake.scenario.schema import GridConfig, Scenario
from wbimp_drake.analysis.stability import analyze


def scenario_with_grid(m_grid, d_grid, stiffness=1.0):
    scenario = Scenario()
    scenario.impedance.stiffness = [stiffness]
    scenario.polemap.m_adm, scenario.polemap.d_adm = m_grid, d_grid
    return scenario


@pytest.mark.parametrize("stiffness", [0.5, 1.0, 4.0])
def test_fast_map_matches_the_analytic_model(stiffness):
    grid = GridConfig(lo=0.05, hi=5.0, n=17)
    polemap = compute_polemap(scenario_with_grid(grid, grid, stiffness), show_progress=False)
    for compensation, values in [(False, polemap.max_real_uncompensated), (True, polemap.max_real_compensated)]:
        expected = np.array(
            [[analytic.max_real(m, d, stiffness, compensation) for d in polemap.d_adm] for m in polemap.m_adm]
        )
        np.testing.assert_allclose(values, expected, atol=1e-6)
    assert np.all(polemap.max_real_compensated < 0)
    assert np.any(polemap.max_real_uncompensated > 0)


@pytest.mark.parametrize("model, m_range, d_range, shape", [
    ("linear3dof", (0.02, 8.0), (0.02, 8.0), (6, 5)),
    # Justin: row models from one Linearize per m, the d_adm slope scaled from the first.
    ("justin", (0.5, 30.0), (1.0, 100.0), (4, 3)),
])
def test_exact_and_fast_paths_agree_on_a_random_subgrid(model, m_range, d_range, shape):
    from wbimp_drake.scenario.loading import preset

    rng = np.random.default_rng(7)
    m_values = np.sort(rng.uniform(*m_range, shape[0]))
    d_values = np.sort(rng.uniform(*d_range, shape[1]))
    sweep = AdmittanceSweep(preset(model))
    for compensation in (False, True):
        fast, _ = max_real_fast(sweep, m_values, d_values, compensation)
        exact, _ = max_real_exact(sweep, m_values, d_values, compensation)
        np.testing.assert_allclose(fast, exact, atol=1e-9)
        assert np.array_equal(fast > 1e-8, exact > 1e-8)


def test_saved_files(tmp_path):
    grid = GridConfig(lo=0.1, hi=2.0, n=4)
    polemap = compute_polemap(scenario_with_grid(grid, GridConfig(lo=0.1, hi=2.0, n=3)), show_progress=False)
    npz, png = save_polemap(polemap, tmp_path / "map")
    with np.load(npz) as data:
        assert data["m_adm"].shape == (4,)
        assert data["d_adm"].shape == (3,)
        assert data["max_real_uncompensated"].shape == (4, 3)
        assert data["max_real_compensated"].shape == (4, 3)
        assert data["stiffness"].shape == ()
        assert float(data["stiffness"]) == 1.0
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert sorted(p.name for p in (tmp_path / "map").iterdir()) == ["polemap.npz", "polemap.png"]


def test_single_point_grid():
    grid = GridConfig(lo=0.1, hi=0.1, n=1)
    polemap = compute_polemap(scenario_with_grid(grid, grid), show_progress=False)
    assert polemap.max_real_uncompensated.shape == (1, 1)
    assert polemap.max_real_uncompensated[0, 0] == pytest.approx(0.357, abs=1e-3)


@pytest.mark.parametrize("model", ["linear3dof", "justin"])
def test_fast_path_poles_equal_linearize_per_point(model):
    """The fast path equals Linearize: sorted poles to 1e-9 and identical verdicts."""
    from wbimp_drake.scenario.loading import preset
    from wbimp_drake.analysis.stability import classify

    scenario = preset(model)
    sweep = AdmittanceSweep(scenario)
    rng = np.random.default_rng(11)
    grid_m, grid_d = scenario.polemap.m_adm, scenario.polemap.d_adm
    for _ in range(4):
        m_adm = float(np.exp(rng.uniform(np.log(grid_m.lo), np.log(grid_m.hi))))
        d_adm = float(np.exp(rng.uniform(np.log(grid_d.lo), np.log(grid_d.hi))))
        compensation = bool(rng.integers(2))
        exact = analyze(sweep.linearize_at(m_adm, d_adm, compensation), sweep.pole_filter)
        # The d_adm slope comes from the grid's first m, as in the map.
        rows = sweep.row_models([grid_m.lo, m_adm], compensation, d_range=(grid_d.lo, grid_d.hi))
        B0, B1 = rows[-1]
        fast = np.linalg.eigvals(B0 + d_adm * B1)
        np.testing.assert_allclose(np.sort_complex(fast), np.sort_complex(exact.remaining), atol=1e-9)
        tolerance = scenario.polemap.marginal_tolerance
        assert classify(fast.real.max(), tolerance) == exact.verdict


def test_map_figure_titles_name_the_modes_also_with_markers(tmp_path, monkeypatch):
    """Each panel says which mode it shows, whatever the marked points are called."""
    import matplotlib.figure

    grid = GridConfig(lo=0.05, hi=5.0, n=4)
    polemap = compute_polemap(scenario_with_grid(grid, grid), show_progress=False)
    saved = []
    savefig = matplotlib.figure.Figure.savefig
    monkeypatch.setattr(
        matplotlib.figure.Figure, "savefig",
        lambda figure, *args, **kwargs: (saved.append(figure), savefig(figure, *args, **kwargs)),
    )
    save_polemap(polemap, tmp_path, markers={"E3": (0.3, 0.3), "Table 3": (1.0, 2.0)})
    titles = [axis.get_title() for axis in saved[0].axes[:2]]
    assert titles[0].startswith("without compensation\nunstable: ")
    assert titles[1].startswith("with compensation (17)\nunstable: ")


@pytest.mark.parametrize("model", ["linear3dof", "justin"])
def test_the_sweeps_linearizer_gives_linearizes_A(model):
    """The AutoDiffXd Diagram converted once (admittance_sweep.Linearizer) gives Drake's
    Linearize's A at every point, and refuses a state off the equilibrium as it does."""
    from wbimp_drake.analysis.stability import linearize
    from wbimp_drake.common.errors import ConfigError
    from wbimp_drake.scenario.loading import preset

    sweep = AdmittanceSweep(preset(model))
    for m_adm, d_adm, compensation in [(0.7, 3.0, True), (12.0, 40.0, False), (0.7, 3.0, False)]:
        A = sweep.linearize_at(m_adm, d_adm, compensation)
        reference = linearize(sweep.loop, sweep.context)
        np.testing.assert_allclose(A, reference, rtol=0, atol=1e-12 * np.abs(reference).max())
    plant_context = sweep.loop.plant.GetMyMutableContextFromRoot(sweep.context)
    velocities = sweep.loop.plant.GetVelocities(plant_context)
    velocities[-1] = 0.1  # moving: not at rest
    sweep.loop.plant.SetVelocities(plant_context, velocities)
    with pytest.raises(ConfigError, match="not at an equilibrium"):
        sweep.linearize()
    with pytest.raises(ConfigError, match="not at an equilibrium"):
        linearize(sweep.loop, sweep.context)
    # At the moved state the controller's held plant terms are read afresh.
    sweep.tolerance = np.inf
    reference = linearize(sweep.loop, sweep.context, np.inf)
    np.testing.assert_allclose(sweep.linearize(), reference, rtol=0,
                               atol=1e-12 * np.abs(reference).max())
