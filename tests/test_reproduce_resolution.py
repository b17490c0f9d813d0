"""The beyond-paper sections at the reproduction's coarser default resolution: each
runs a stated part of a shipped sweep file, and the page gives the command that runs
the file in full."""

import dataclasses
import shlex
import types

import numpy as np

from wbimp_drake import cli
from wbimp_drake.scenario.loading import shipped_scenario
from wbimp_drake.studies.reproduce import robustness
from wbimp_drake.studies.reproduce.manifest import MANIFEST
from wbimp_drake.studies.sweep import load_sweep_config


def _seeds(config):
    return sorted({int(label.rsplit("_", 1)[1]) for label in config.variant_labels()})


def test_the_robustness_sweeps_run_their_first_draws_and_a_coarser_map():
    study = MANIFEST.robustness
    for key, draws in (("monte_carlo", study.monte_carlo_draws), ("grid_map", study.grid_map_draws)):
        full = load_sweep_config(shipped_scenario(getattr(study, key)))
        config, levels = robustness._levels_and_config(key, MANIFEST, study)
        assert 0 < draws < len(_seeds(full))  # coarser than the file, not empty
        assert _seeds(config) == list(range(draws))
        assert len(config.variants) == draws * len(levels) == len(config.labels)
        assert set(config.labels) <= set(full.variant_labels())
        assert levels == [0.0, 0.1, 0.2, 0.3, 0.4, 0.5]  # every level, fewer draws of each
    config, _ = robustness._levels_and_config("grid_map", MANIFEST, study)
    assert config.overrides[-2:] == [f"polemap.m_adm.n={study.grid_map_points}",
                                     f"polemap.d_adm.n={study.grid_map_points}"]


def test_zero_draws_run_the_sweep_file_whole():
    study = dataclasses.replace(MANIFEST.robustness, monte_carlo_draws=0, grid_map_points=0)
    manifest = dataclasses.replace(MANIFEST, robustness=study)
    config, _ = robustness._levels_and_config("monte_carlo", manifest, study)
    full = load_sweep_config(shipped_scenario(study.monte_carlo))
    assert config.variant_labels() == full.variant_labels() and config.overrides == full.overrides
    config, _ = robustness._levels_and_config("grid_map", manifest, study)
    assert config.overrides == load_sweep_config(shipped_scenario(study.grid_map)).overrides


def test_quick_keeps_its_two_draws_and_nine_points():
    quick = dataclasses.replace(MANIFEST, quick=True)
    config, _ = robustness._levels_and_config("grid_map", quick, quick.robustness)
    assert _seeds(config) == [0, 1] and config.overrides[-1] == "polemap.d_adm.n=9"


def test_the_page_says_what_ran_and_gives_the_full_commands():
    grid = types.SimpleNamespace(m_adm=np.zeros(9), d_adm=np.zeros(9))
    text = robustness._resolution(MANIFEST, grid)
    assert "ran 4 of the 16 draws per level" in text and "ran 2 of the 4 draws per level" in text
    assert "on 9 x 9 points of its 15 x 15" in text
    for key in robustness.SWEEPS:
        command = MANIFEST.robustness.full_command(key)
        assert command in text
        words = shlex.split(command)
        assert words[:2] == ["wbimp", "sweep"] and words[3] == "--out"
        assert load_sweep_config(shipped_scenario(words[2].removeprefix("diagrams/"))).variants


def test_full_runs_the_sweep_files_whole_and_quick_with_full_is_refused(tmp_path):
    full = dataclasses.replace(MANIFEST, full=True)
    for key in robustness.SWEEPS:
        config, _ = robustness._levels_and_config(key, full, full.robustness)
        whole = load_sweep_config(shipped_scenario(getattr(full.robustness, key)))
        assert config.variant_labels() == whole.variant_labels() and config.overrides == whole.overrides
    assert cli.main(["reproduce", "--quick", "--full", "--out", str(tmp_path / "out")]) == 2
    assert not (tmp_path / "out").exists()


def test_the_lag_and_observer_maps_share_a_coarser_grid_unless_full():
    from wbimp_drake.studies.reproduce.maps import grid_size
    from wbimp_drake.studies.reproduce.shipped import sweep_variants

    (_, lag), = sweep_variants(MANIFEST.lag_maps.sweep, ("lag_20",))
    (_, observed), = sweep_variants(MANIFEST.observers.sweep, ("lag_20",))
    assert grid_size(MANIFEST.sized(lag)) == "41 x 41"  # justin.yaml's own grid
    coarse = MANIFEST.beyond(lag, MANIFEST.lag_maps.grid_points)
    assert grid_size(coarse) == "21 x 21"
    assert (coarse.polemap.m_adm.lo, coarse.polemap.m_adm.hi) == (lag.polemap.m_adm.lo, lag.polemap.m_adm.hi)
    # The same scenario on the same grid: the map cache computes the shared maps once.
    assert coarse == MANIFEST.beyond(observed, MANIFEST.observers.grid_points)
    full = dataclasses.replace(MANIFEST, full=True)
    assert grid_size(full.beyond(lag, MANIFEST.lag_maps.grid_points)) == "41 x 41"
    quick = dataclasses.replace(MANIFEST, quick=True)
    assert grid_size(quick.beyond(lag, MANIFEST.lag_maps.grid_points)) == "9 x 9"


def test_a_coarser_section_names_its_grid_and_the_command_in_full():
    from wbimp_drake.studies.reproduce.page import resolution_note

    note = resolution_note("lag_maps", "21 x 21", "41 x 41")
    assert note == (" The reproduction's default: 21 x 21; in full (41 x 41): "
                    "wbimp reproduce --full --sections lag_maps.")
    assert resolution_note("lag_maps", "41 x 41", "41 x 41") == ""
