"""wbimp_drake.studies.reproduce.run: the driver, with every study stood in for."""

import dataclasses
import json
import types
from pathlib import Path

import pytest

from wbimp_drake.common.errors import ConfigError
from wbimp_drake.studies.reproduce import run
from wbimp_drake.studies.reproduce.claims import Claim
from wbimp_drake.studies.reproduce.manifest import MANIFEST, SECTION_GROUPS, parse_sections

SECTIONS = ("fig4_entries", "justin_entries", "duration_entries", "touch_entries", "mutation_entries",
            "passivity_entries",
            "lag_entries",
            "hardware_region_entries", "observer_entries", "robustness_entries",
            "sampled_margins_entries", "another_robot_entries", "damping_design_entries",
            "contact_entries", "wiping_entries", "stack_entries")
# Every experiment on every platform it runs on, as the stand-ins name them.
EXPERIMENTS = [f"experiment {e.scenario} {p}" for p in MANIFEST.experiments.platforms
               for e in MANIFEST.experiments.experiments if e.runs_on(p)]


def _entry(section, holds=True, claims=True):
    return types.SimpleNamespace(
        section=section, caption=f"{section} caption", table=[],
        claims=[Claim(name=f"{section}_claim", text="t", holds=holds, quote="Sect. 5")] if claims else [])


@pytest.fixture
def stand_ins(monkeypatch):
    seen = {}

    def section(name):
        def entries(manifest, *args):
            seen[name] = (manifest, args)
            return [_entry(name, holds=name != "lag_entries", claims=name != "observer_entries")]
        return entries

    for name in SECTIONS:
        monkeypatch.setattr(run, name, section(name))
    def experiment(manifest, out_dir, index, platform):
        scenario = manifest.experiments.experiments[index].scenario
        seen.setdefault("experiments", []).append((scenario, platform))
        return [_entry(f"experiment {scenario} {platform}")], [index, len(platform)]

    monkeypatch.setattr(run, "experiment_study", experiment)
    monkeypatch.setattr(run, "observer_map_shares", lambda manifest, maps: "observer shares")
    monkeypatch.setattr(run, "observer_runs", lambda manifest: "observer runs")
    def sweep(manifest, directory, key, workers):
        seen[f"robustness {key}"] = (directory.name, workers)
        return f"{key} results"

    monkeypatch.setattr(run, "robustness_sweep", sweep)
    monkeypatch.setattr(run, "deviations", lambda entries: [("title", f"{len(entries)} entries")])
    monkeypatch.setattr(run, "write_index", lambda out_dir, entries, elapsed, found, seconds: seen.update(
        index=(out_dir, len(entries), found), seconds=seconds))
    return seen


def test_reproduce_writes_the_claims_of_every_section_in_order(tmp_path, stand_ins, capsys):
    claims = run.reproduce(tmp_path / "out", quick=True, workers=1)
    written = json.loads((tmp_path / "out" / "claims.json").read_text())
    assert written == claims
    experiments = EXPERIMENTS
    assert [group["section"] for group in claims] == [
        "fig4_entries", "justin_entries", "justin_entries", "duration_entries", "touch_entries",
        *experiments, "mutation_entries", "passivity_entries", "lag_entries",
        "hardware_region_entries", "robustness_entries", "sampled_margins_entries",
        "another_robot_entries", "damping_design_entries", "contact_entries",
        "wiping_entries", "stack_entries"]
    assert claims[0]["result"] == "fig4_entries caption"
    assert stand_ins["fig4_entries"][0].quick
    # Every experiment on every platform ran once; the robustness sweeps in their tasks.
    assert sorted(stand_ins["experiments"]) == sorted(
        (e.scenario, p) for p in MANIFEST.experiments.platforms for e in MANIFEST.experiments.experiments
        if e.runs_on(p))
    assert ("justin_base_turn.yaml", "type12") not in stand_ins["experiments"]
    assert stand_ins["robustness monte_carlo"] == ("robustness", 1)
    # The section's entry is made from the sweeps' results, not by running them again.
    joined = stand_ins["robustness_entries"][1][1]
    assert (joined.monte_carlo, joined.grid_map) == ("monte_carlo results", "grid_map results")
    # The observer section joins the maps task's shares and its own runs.
    assert stand_ins["observer_entries"][1][1:] == ("observer shares", "observer runs")
    # The page lists every study's CPU time.
    assert set(stand_ins["seconds"]) == {task.name for task in run.reproduction_tasks(MANIFEST)}
    # Justin's maps get the last posture of the run each run posture names, by name.
    posture = MANIFEST.justin_maps.run_postures[0]
    index = [e.scenario for e in MANIFEST.experiments.experiments].index(posture.scenario)
    assert stand_ins["justin_entries"][1][2] == {posture.name: [index, len(posture.platform)]}
    groups = 5 + len(experiments) + 11
    assert stand_ins["index"][1:] == (groups + 1, [("title", f"{groups + 1} entries")])
    last_line = capsys.readouterr().out.strip().splitlines()[-1]
    assert f"claims held in {groups - 1} of {groups} result groups" in last_line
    # The last line names the claim that failed and says where the page is.
    assert "; failed: lag_entries_claim; open " in last_line
    assert last_line.endswith(str(tmp_path / "out" / "index.html"))


def test_the_last_line_names_a_claim_failing_in_several_groups_once():
    groups = [{"claims": [{"name": "e1_tcp_error", "holds": False}, {"name": "ok", "holds": True}]},
              {"claims": [{"name": "e1_tcp_error", "holds": False}, {"name": "e3", "holds": False}]}]
    line = run.outcome_line(groups, Path("out"), 12.0)
    assert line == ("wrote out: claims held in 0 of 2 result groups (12 s); "
                    "failed: e1_tcp_error (x2), e3; open out/index.html")
    held = [{"claims": [{"name": "ok", "holds": True}]}]
    assert run.outcome_line(held, Path("out"), 1.0).endswith("every claim held; open out/index.html")


def test_an_invalid_manifest_writes_nothing(tmp_path, stand_ins):
    posture = MANIFEST.justin_maps.run_postures[0]
    bad_maps = type(MANIFEST.justin_maps)(run_postures=(type(posture)("x", "nope.yaml", "ideal"),))
    manifest = type(MANIFEST)(justin_maps=bad_maps)
    with pytest.raises(ConfigError, match=r"^justin_maps.run_postures: 'x' is the last posture of nope.yaml"):
        run.reproduce(tmp_path / "out", manifest=manifest)
    assert not (tmp_path / "out").exists()


def test_sections_run_alone_and_keep_the_page_order(tmp_path, stand_ins):
    claims = run.reproduce(tmp_path / "out", quick=True, workers=1, sections=("experiments", "robustness"))
    assert [group["section"] for group in claims] == [
        "duration_entries", "touch_entries", *EXPERIMENTS, "mutation_entries", "robustness_entries"]
    assert "fig4_entries" not in stand_ins and "observer_entries" not in stand_ins
    names = {task.name for task in run.reproduction_tasks(dataclasses.replace(MANIFEST, sections=("observers",)))}
    assert names == {"maps", "observer margins and base pushes", "observers"}
    # Without the experiments Justin's maps are drawn at the scenario's posture only.
    paper_maps = dataclasses.replace(MANIFEST, sections=("justin_maps",))
    assert paper_maps.run_postures() == ()


def test_an_unknown_section_is_refused_in_one_line(tmp_path, stand_ins):
    with pytest.raises(ConfigError, match=r"^--sections: 'maps' is not a section; choose from paper, "):
        parse_sections("paper,maps")
    assert parse_sections("beyond, fig4") == ("fig4",) + SECTION_GROUPS["beyond"]
    with pytest.raises(ConfigError, match=r"^sections: \['x'\]"):
        run.reproduce(tmp_path / "out", sections=("x",))
    assert not (tmp_path / "out").exists()

