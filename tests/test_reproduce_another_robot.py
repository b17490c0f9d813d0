"""The reproduction's section "another robot" (issue 12): TIAGo's map and runs on a
tiny manifest, its claims on synthetic runs, and the section without the package."""

import types

import numpy as np
import pytest

from small_manifest import manifest_with
from wbimp_drake.robot import parsing
from wbimp_drake.studies.reproduce import MANIFEST
from wbimp_drake.studies.reproduce import another_robot as section
from wbimp_drake.studies.reproduce.claims import claim_groups
from wbimp_drake.studies.reproduce.page import render

TINY = manifest_with(quick=True, quick_duration=0.3,
                     another_robot={"quick_grid_points": 3, "quick_runs": ("e2_light",)})


def test_the_section_maps_tiago_and_runs_with_and_without_compensation(tmp_path):
    entries = section.another_robot_entries(TINY, tmp_path)
    assert [entry.section for entry in entries] == [section.SECTION] * 2
    maps, light = entries
    assert maps.figures == ["tiago/polemap.png"] and light.figures == ["tiago/e2_light_comparison.png"]
    for entry in entries:
        assert (tmp_path / entry.figures[0]).stat().st_size > 10_000
    for name in ("e2_light_with", "e2_light_without"):
        assert (tmp_path / "tiago" / name / "summary.json").exists()
    assert not (tmp_path / "tiago" / "e1_with").exists()  # not in quick_runs
    assert [claim.name for claim in maps.claims] == [
        "tiago_compensated_map_stable", "tiago_uncompensated_map_unstable_region"]
    assert all(claim.holds for claim in maps.claims), maps.claims
    assert "3 x 3" in maps.caption and "0 % with" in maps.caption
    assert "Table 3 (7.5 kg, 24 kg/s), e2_light (2 kg, 5 kg/s)" in maps.caption
    # Cut to 0.3 s, the runs are undetermined: the claim on them does not hold.
    (claim,) = light.claims
    assert claim.name == "tiago_e2_light_verdicts" and not claim.holds
    assert "undetermined" in light.caption and "admittance.mass=[2.0, 2.0, 0.7]" in light.caption


def test_without_the_package_the_section_says_how_to_install_it_and_runs_nothing(
        tmp_path, monkeypatch):
    monkeypatch.setattr(parsing, "installed_packages", lambda: {})

    def refuse(*args, **kwargs):
        raise AssertionError("nothing is loaded without the package")

    monkeypatch.setattr(section, "another_robot_study", refuse)
    entries = section.another_robot_entries(MANIFEST, tmp_path)
    (entry,) = entries
    assert entry.claims == [] and entry.figures == []
    assert "pip install -e '.[robots]'" in entry.caption
    assert "example-robot-data" in entry.caption
    for name in ("tiago_compensated_map_stable", "tiago_e2_light_needs_compensation"):
        assert name in entry.caption
    # Not in claims.json, so neither held nor failed; the page shows the line.
    assert claim_groups(entries) == []
    page = render(entries, 1.0)
    assert "Claims held in 0 of 0 result groups" in page
    assert "pip install -e &#39;.[robots]&#39;" in page
    assert not (tmp_path / "tiago").exists()


def test_the_package_is_found_when_installed():
    assert not section.package_missing(MANIFEST.another_robot)


def _run(verdict, error=0.01):
    return types.SimpleNamespace(summary={"verdict": verdict, "tcp_error_max": error})


def _runs(with_compensation, without):
    return {True: _run(with_compensation, 0.02), False: _run(without, 0.05)}


@pytest.mark.parametrize("claim, verdicts, holds", [
    (section.tiago_e2_light_needs_compensation, ("stable", "unstable"), True),
    (section.tiago_e2_light_needs_compensation, ("stable", "stable"), False),
    (section.tiago_e2_light_needs_compensation, ("unstable", "unstable"), False),
    (section.tiago_e2_light_needs_compensation, ("stable", "undetermined"), False),
    (section.tiago_e2_stable_either_way, ("stable", "stable"), True),
    (section.tiago_e2_stable_either_way, ("stable", "unstable"), False),
    (section.tiago_e1_stable_either_way, ("undetermined", "stable"), False),
])
def test_the_run_claims_read_both_verdicts(claim, verdicts, holds):
    name = claim.__name__.split("_")[1] if "light" not in claim.__name__ else "e2_light"
    result = section.TiagoResult(polemap=None, runs={name: _runs(*verdicts)}, plot_joint="j")
    checked = claim(result)
    assert checked.holds is holds
    np.testing.assert_allclose(checked.ours, 5.0, rtol=1e-12)  # cm, the larger of the two


@pytest.mark.parametrize("compensated, uncompensated, holds", [
    (-0.1, 0.5, (True, True)), (-0.1, -0.2, (True, False)), (1e-3, 0.5, (False, True))])
def test_the_map_claims(compensated, uncompensated, holds):
    polemap = types.SimpleNamespace(
        max_real_compensated=np.array([[-1.0, compensated]]), tolerance=1e-8,
        unstable_share=lambda c: float(uncompensated > 0) / 2 if not c else 0.0)
    result = section.TiagoResult(polemap=polemap, runs={}, plot_joint="j")
    assert (section.tiago_compensated_map_stable(result).holds,
            section.tiago_uncompensated_map_unstable_region(result).holds) == holds
