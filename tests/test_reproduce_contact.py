"""studies/reproduce/contact.py: the 3-DOF robot's contact maps and the three kicked
runs that check them; each claim fails on results where it should."""

import dataclasses

import numpy as np
import pytest

from wbimp_drake.studies.reproduce import contact as section
from wbimp_drake.studies.reproduce.manifest import MANIFEST, parse_sections


@pytest.fixture(scope="module")
def result():
    return section.contact_study(MANIFEST.contact)


def test_the_section_is_registered_beyond_the_paper():
    assert "contact" in parse_sections("beyond")
    assert "contact" not in parse_sections("paper")
    assert section.SECTION.startswith("Beyond the paper")


def test_every_claim_holds_and_says_the_numbers(result):
    claims = {claim.name: claim for claim in (claim(result) for claim in section.CLAIMS)}
    assert all(claim.holds for claim in claims.values()), claims
    # Sampled at 1 kHz with compensation part of the maps is unstable, without none.
    assert result.unstable_share(True, True) > 0.1
    assert result.unstable_share(False, True) == 0.0
    assert "15.0 %" in claims["contact_compensation_effect_sampled"].text
    # The first check is where the sampled and the continuous verdicts differ.
    first = result.checks[0]
    assert first.run.predicted > 100 and first.continuous < 0
    assert first.run.decay.growth_rate == pytest.approx(first.run.predicted, rel=0.15)


def test_the_claims_fail_where_they_should(result):
    # Each run read against another check's map: the verdicts disagree.
    runs = [found.run for found in result.checks]
    swapped = [dataclasses.replace(found, run=dataclasses.replace(run, predicted=other.predicted))
               for found, run, other in zip(result.checks, runs, runs[1:] + runs[:1])]
    assert not section.maps_confirmed_by_runs(dataclasses.replace(result, checks=swapped)).holds
    # No differing point: the first check continuous-stable but also sampled-stable.
    stable_first = [dataclasses.replace(result.checks[0], continuous=1.0)] + result.checks[1:]
    assert not section.maps_confirmed_by_runs(dataclasses.replace(result, checks=stable_first)).holds
    # A compensation that changes nothing: the same maps with and without.
    maps = dict(result.maps.maps)
    for axis in ("m_adm", "d_adm"):
        maps[(axis, True, True)] = np.array(maps[(axis, False, True)])
    same = dataclasses.replace(result, maps=dataclasses.replace(result.maps, maps=maps))
    assert not section.compensation_destabilizes_sampled_contact(same).holds


def test_the_entry_has_the_figure(tmp_path, monkeypatch, result):
    monkeypatch.setattr(section, "contact_study", lambda study: result)  # computed once, above
    (entry,) = section.contact_entries(MANIFEST, tmp_path)
    assert (tmp_path / entry.figures[0]).is_file()
    assert entry.section == section.SECTION and len(entry.claims) == len(section.CLAIMS)
    assert "Kicked runs" in entry.caption


def test_the_wiping_claims_fail_below_their_share():
    good = {"force_in_band_share": 0.97, "pane_wiped_share": 0.96}
    assert section.force_in_band(good, 0.95).holds and section.pane_wiped(good, 0.95).holds
    bad = {"force_in_band_share": 0.94, "pane_wiped_share": 0.9}
    assert not section.force_in_band(bad, 0.95).holds and not section.pane_wiped(bad, 0.95).holds
    assert not section.pane_wiped({}, 0.95).holds  # a run that never touched the pane


def test_the_wiping_variant_holds_its_claims(tmp_path):
    (entry,) = section.wiping_entries(MANIFEST, tmp_path)
    assert all(claim.holds for claim in entry.claims), entry.claims
    assert all((tmp_path / figure).is_file() for figure in entry.figures)
