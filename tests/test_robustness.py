"""Model-error sweeps on the sweep machinery: Monte Carlo summaries and tolerable-eps maps."""

import numpy as np
import pytest

from wbimp_drake.analysis.polemap import compute_polemap
from wbimp_drake.studies.robustness import ModelErrorResults, error_overrides, model_error_sweep
from wbimp_drake.scenario.overrides import apply_overrides
from wbimp_drake.scenario.loading import preset
from wbimp_drake.studies.sweep import run_sweep


def synthetic(compensated):
    """Levels 0, 0.1, 0.2; two draws; a 1 x 3 grid."""
    return ModelErrorResults(
        levels=np.array([0.0, 0.1, 0.2]), m_adm=np.array([1.0]), d_adm=np.array([1.0, 2.0, 3.0]),
        max_real_compensated=np.asarray(compensated, float),
        max_real_uncompensated=np.ones((3, 2, 1, 3)), tolerance=1e-8)


def test_tolerable_eps_is_the_last_level_up_to_which_every_draw_is_stable():
    values = -np.ones((3, 2, 1, 3))
    values[1, 1, 0, 1] = 0.5  # point 1: one draw unstable at 0.1
    values[2, 0, 0, 2] = 0.5  # point 2: unstable at 0.2 only
    values[0, :, 0, 0] = 0.5  # point 0: unstable with the exact model
    values[1:, :, 0, 0] = -1.0  # ... and stable after: still no tolerable level
    result = synthetic(values)
    tolerable = result.tolerable_eps(True)
    assert np.isnan(tolerable[0, 0])
    np.testing.assert_allclose(tolerable[0, 1:], [0.0, 0.1], atol=0)
    assert np.all(np.isnan(result.tolerable_eps(False)))
    summary = result.monte_carlo(1, (0, 1))
    assert summary["compensated"] == {"stable_share": 0.5, "worst_max_real": 0.5, "worst_seed": 1}
    assert summary["uncompensated"]["stable_share"] == 0.0 and summary["draws"] == 2


def test_a_model_error_sweep_on_the_3dof_robot_through_run_sweep(tmp_path):
    levels = (0.0, 0.6)
    config = model_error_sweep(model="linear3dof", levels=levels, draws=2, overrides=[
        "polemap.m_adm={lo: 0.02, hi: 2.0, n: 3, log: true}",
        "polemap.d_adm={lo: 0.02, hi: 2.0, n: 2, log: true}"])
    assert config.labels[3] == "eps_0.600_seed_1"
    path = tmp_path / "errors.h5"
    run_sweep(config, path, workers=1, show_progress=False)
    result = ModelErrorResults.from_sweep(path, levels)
    assert result.max_real_compensated.shape == (2, 2, 3, 2)
    # Each stored map is that draw's own map, computed here directly.
    base = preset("linear3dof")
    scenario = apply_overrides(base, list(config.overrides) + error_overrides(0.6, 1))
    direct = compute_polemap(scenario, show_progress=False)
    np.testing.assert_allclose(result.max_real_compensated[1, 1], direct.max_real_compensated, atol=1e-12)
    np.testing.assert_allclose(result.max_real_uncompensated[1, 1], direct.max_real_uncompensated,
                               atol=1e-12)
    # The exact model is stable everywhere with compensation (Fig. 4).
    assert np.all(result.tolerable_eps(True) >= 0.0)
    expected = np.where(np.all(result.max_real_compensated <= 1e-8, axis=(0, 1)), 0.6, 0.0)
    np.testing.assert_allclose(result.tolerable_eps(True), expected, atol=0)


def test_an_unfinished_sweep_is_refused(tmp_path):
    config = model_error_sweep(model="linear3dof", levels=(0.0,), draws=1)
    with pytest.raises(FileNotFoundError):
        ModelErrorResults.from_sweep(tmp_path / "missing.h5", (0.0,))
    assert config.variants == [error_overrides(0.0, 0)]
