"""wbimp_drake.studies.reproduce.run: the driver, with every study stood in for."""

import json
import types

import pytest

from wbimp_drake.common.errors import ConfigError
from wbimp_drake.studies.reproduce import run
from wbimp_drake.studies.reproduce.claims import Claim
from wbimp_drake.studies.reproduce.manifest import MANIFEST

SECTIONS = ("fig4_entries", "justin_entries", "lag_entries", "hardware_region_entries",
            "observer_entries", "robustness_entries", "sampled_margins_entries",
            "another_robot_entries")


def _entry(section, holds=True, claims=True):
    return types.SimpleNamespace(
        section=section, caption=f"{section} caption",
        claims=[Claim(name=f"{section}_claim", text="t", holds=holds)] if claims else [])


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
    posture = MANIFEST.justin_maps.run_postures[0]
    experiments = types.SimpleNamespace(
        last_postures={(posture.scenario, posture.platform): [0.1, 0.2]},
        entries={"ideal": [_entry("experiments ideal")]})
    monkeypatch.setattr(run, "experiment_entries", lambda manifest, out_dir: experiments)
    monkeypatch.setattr(run, "deviations", lambda entries: [("title", f"{len(entries)} entries")])
    monkeypatch.setattr(run, "write_index", lambda out_dir, entries, elapsed, found: seen.update(
        index=(out_dir, len(entries), found)))
    return seen


def test_reproduce_writes_the_claims_of_every_section_in_order(tmp_path, stand_ins, capsys):
    claims = run.reproduce(tmp_path / "out", quick=True)
    written = json.loads((tmp_path / "out" / "claims.json").read_text())
    assert written == claims
    assert [group["section"] for group in claims] == [
        "fig4_entries", "justin_entries", "experiments ideal", "lag_entries",
        "hardware_region_entries", "robustness_entries", "sampled_margins_entries",
        "another_robot_entries"]
    assert claims[0]["result"] == "fig4_entries caption"
    assert stand_ins["fig4_entries"][0].quick
    # Justin's maps get the experiments' last postures by name.
    assert stand_ins["justin_entries"][1][2] == {MANIFEST.justin_maps.run_postures[0].name: [0.1, 0.2]}
    assert stand_ins["index"][1:] == (9, [("title", "9 entries")])
    assert "claims held in 7 of 8 result groups" in capsys.readouterr().out


def test_an_invalid_manifest_writes_nothing(tmp_path, stand_ins):
    posture = MANIFEST.justin_maps.run_postures[0]
    bad_maps = type(MANIFEST.justin_maps)(run_postures=(type(posture)("x", "nope.yaml", "ideal"),))
    manifest = type(MANIFEST)(justin_maps=bad_maps)
    with pytest.raises(ConfigError, match=r"^justin_maps.run_postures: 'x' is the last posture of nope.yaml"):
        run.reproduce(tmp_path / "out", manifest=manifest)
    assert not (tmp_path / "out").exists()
