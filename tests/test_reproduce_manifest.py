"""The reproduction's manifest: every number it runs comes from a file of diagrams/."""

import dataclasses

import numpy as np
import pytest

from wbimp_drake.common.errors import ConfigError
from wbimp_drake.scenario.loading import shipped_scenario
from wbimp_drake.studies.reproduce.manifest import MANIFEST
from wbimp_drake.studies.reproduce.shipped import scenario_file, sweep_variants
from wbimp_drake.studies.reproduce.maps import MapCache, RunPosture, _lag_variants
from wbimp_drake.studies.sweep import load_sweep_config


def test_the_admittances_are_table_3s_and_e3s_from_their_scenario_files():
    admittances = dict(MANIFEST.admittance_configs())
    assert list(admittances) == ["Table 3", "E3"]
    # Dietrich et al. (2016), Table 3 and Sect. 5 (E3).
    np.testing.assert_allclose(admittances["Table 3"].mass, [7.5, 7.5, 2.5], rtol=0, atol=0)
    np.testing.assert_allclose(admittances["Table 3"].damping, [24.0, 24.0, 8.0], rtol=0, atol=0)
    np.testing.assert_allclose(admittances["E3"].mass, [3.0, 3.0, 1.0], rtol=0, atol=0)
    np.testing.assert_allclose(admittances["E3"].damping, [21.0, 21.0, 7.0], rtol=0, atol=0)
    edited = dataclasses.replace(MANIFEST, admittances=(("E3 only", "justin_e3.yaml"),))
    np.testing.assert_allclose(dict(edited.admittance_configs())["E3 only"].mass, [3.0, 3.0, 1.0],
                               rtol=0, atol=0)


def test_the_lag_platforms_are_the_sweep_files_variants_on_the_scenarios_grid():
    config = load_sweep_config(shipped_scenario(MANIFEST.lag_maps.sweep))
    variants = sweep_variants(MANIFEST.lag_maps.sweep)
    assert [label for label, _ in variants] == config.variant_labels()
    justin = scenario_file("justin.yaml")
    # The sweep file coarsens its grid; the reproduction keeps the scenario's.
    assert "polemap.m_adm.n=21" in config.overrides
    for (label, scenario), assignments in zip(variants, config.variants):
        assert scenario.polemap.m_adm.n == justin.polemap.m_adm.n, label
        assert scenario.polemap.d_adm.n == justin.polemap.d_adm.n, label
        expected = dict(a.split("=") for a in assignments)
        assert scenario.platform.kind == expected.get("platform.kind", "ideal"), label
        if scenario.platform.kind == "lag":
            np.testing.assert_allclose(
                [scenario.platform.lag.bandwidth, scenario.platform.lag.delay],
                [float(expected["platform.lag.bandwidth"]), float(expected.get("platform.lag.delay", 0))],
                rtol=0, atol=0,
            )


def test_every_lag_variant_but_the_reference_has_a_finding_to_check():
    reference, variants = _lag_variants(MANIFEST.lag_maps)
    assert reference.platform.kind == "ideal"
    labels = [label for label, _, _ in variants]
    every = [label for label, _ in sweep_variants(MANIFEST.lag_maps.sweep)]
    assert labels == [label for label in every if label != MANIFEST.lag_maps.reference]
    assert {label: suffices for label, _, suffices in variants}["lag_20_delay_0.2"] is False


def test_a_lag_variant_without_a_finding_is_refused():
    study = dataclasses.replace(MANIFEST.lag_maps, compensation_suffices=(("lag_20", True),))
    with pytest.raises(ConfigError, match=r"'lag_5' needs .* compensation_suffices"):
        _lag_variants(study)


def test_an_unknown_variant_label_is_refused():
    with pytest.raises(ConfigError, match=r"no variant labelled 'K_3'"):
        sweep_variants(MANIFEST.fig4.sweep, ("K_1", "K_3"))
    assert [label for label, _ in sweep_variants(MANIFEST.fig4.sweep, ("K_2",))] == ["K_2"]


def test_fig4_maps_each_stiffness_of_the_sweep_file_on_fig4s_grid():
    stiffnesses = [s.impedance.stiffness for _, s in sweep_variants(MANIFEST.fig4.sweep)]
    assert stiffnesses == [[0.5], [1.0], [2.0], [5.0]]
    _, first = sweep_variants(MANIFEST.fig4.sweep)[0]
    assert (first.polemap.m_adm.n, first.polemap.d_adm.n) == (81, 81)


def test_quick_coarsens_the_grids_and_cuts_the_runs():
    scenario = scenario_file("justin_e1.yaml")
    full = MANIFEST.sized(scenario)
    assert full is not scenario and full == scenario
    quick = dataclasses.replace(MANIFEST, quick=True).sized(scenario)
    assert (quick.polemap.m_adm.n, quick.polemap.d_adm.n) == (9, 9)
    assert quick.polemap.m_adm.lo == scenario.polemap.m_adm.lo
    assert quick.simulation.duration == 1.5
    assert scenario.simulation.duration == 6.0 and scenario.polemap.m_adm.n == 41


def test_a_posture_from_a_run_the_manifest_does_not_simulate_is_refused():
    MANIFEST.validate()
    postures = (RunPosture("after_E2", "justin_e2.yaml", "lag"),)
    manifest = dataclasses.replace(
        MANIFEST, justin_maps=dataclasses.replace(MANIFEST.justin_maps, run_postures=postures)
    )
    with pytest.raises(ConfigError, match=r"'after_E2' .* justin_e2.yaml on the lag platform"):
        manifest.validate()


def test_a_map_two_studies_need_is_computed_once():
    maps = MapCache()
    _, scenario = sweep_variants(MANIFEST.fig4.sweep, ("K_1",))[0]
    quick = dataclasses.replace(MANIFEST, quick=True, quick_grid_points=3)
    first = maps(quick.sized(scenario))
    assert maps(quick.sized(scenario)) is first
    other = quick.sized(scenario)
    other.impedance.stiffness = [2.0]
    assert maps(other) is not first
    np.testing.assert_allclose(maps(other).stiffness, [2.0], rtol=0, atol=0)


def test_the_lag_studys_reference_is_justins_nominal_map():
    # In full, so the map is computed once (MapCache): the same resolved scenario; by
    # default the reference is that scenario on the lag maps' coarser grid.
    from pydrake.common.yaml import yaml_dump_typed

    reference, _ = _lag_variants(MANIFEST.lag_maps)
    nominal = MANIFEST.sized(scenario_file(MANIFEST.justin_maps.scenario))
    nominal.robot.posture = [float(value) for value in nominal.robot.posture]
    full = dataclasses.replace(MANIFEST, full=True)
    assert yaml_dump_typed(full.beyond(reference, MANIFEST.lag_maps.grid_points)) == yaml_dump_typed(nominal)
    coarse = MANIFEST.beyond(reference, MANIFEST.lag_maps.grid_points)
    assert coarse.polemap.m_adm.n == MANIFEST.lag_maps.grid_points < nominal.polemap.m_adm.n
    coarse.polemap = nominal.polemap
    assert yaml_dump_typed(coarse) == yaml_dump_typed(nominal)


def test_an_unknown_platform_kind_and_a_lag_study_off_lag_platforms_are_refused():
    manifest = dataclasses.replace(
        MANIFEST, experiments=dataclasses.replace(MANIFEST.experiments, platforms=("ideal", "hover"))
    )
    with pytest.raises(ConfigError, match=r"experiments.platforms must be one of .*, got 'hover'"):
        manifest.validate()
    study = dataclasses.replace(MANIFEST.lag_maps, reference="lag_20", labels=("ideal",),
                                compensation_suffices=(("ideal", True),))
    with pytest.raises(ConfigError, match=r"variant 'ideal' .* on the ideal platform, not a lag"):
        _lag_variants(study)


def test_reproduce_help_lists_every_section_in_its_group():
    """cli.py writes the list out (importing the manifest would load pydrake for --help)."""
    import re
    import subprocess
    import sys

    from wbimp_drake.studies.reproduce.manifest import SECTION_GROUPS

    done = subprocess.run([sys.executable, "-m", "wbimp_drake.cli", "reproduce", "--help"],
                          capture_output=True, text=True, check=True)
    text = " ".join(done.stdout.split())
    for group in ("paper", "beyond"):
        listed = re.search(rf"{group} \(([^)]*)\)", text).group(1)
        assert [name.strip() for name in listed.split(",")] == list(SECTION_GROUPS[group]), group
