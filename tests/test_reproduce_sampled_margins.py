"""The reproduction's section on sampled verdicts, delay margins and the recommended
admittance (issue 13): on a tiny grid, and its claims on synthetic results."""

import dataclasses
import json
import types

import numpy as np
import pytest

from wbimp_drake.studies.reproduce import MANIFEST
from wbimp_drake.studies.reproduce import sampled_margins as section
from wbimp_drake.studies.reproduce.claims import claim_groups
from wbimp_drake.studies.reproduce.page import render
from wbimp_drake.studies.tune import Recommendation

TINY = dataclasses.replace(
    MANIFEST, quick=True,
    sampled_margins=dataclasses.replace(MANIFEST.sampled_margins, quick_grid_points=3))


def test_the_section_draws_both_maps_and_its_claims_hold_on_a_tiny_grid(tmp_path):
    entries = section.sampled_margins_entries(TINY, tmp_path)
    assert [entry.section for entry in entries] == [section.SECTION]
    (entry,) = entries
    assert entry.figures == ["sampled_margins/polemap_sampled.png",
                             "sampled_margins/delay_margins.png"]
    for figure in entry.figures:
        assert (tmp_path / figure).stat().st_size > 10_000
    claims = {claim.name: claim for claim in entry.claims}
    assert list(claims) == [claim.__name__ for claim in section.CLAIMS]
    assert all(claim.holds and claim.kind == "regression" for claim in claims.values()), claims
    # docs/margins.md: Justin at 20 rad/s and Table 3, compensated, 0.20949 s.
    np.testing.assert_allclose(claims["table3_delay_margin_between_lag_verdicts"].ours, 0.20949,
                               atol=1e-4)
    assert "3 x 3" in entry.caption and "0.209 s with compensation" in entry.caption
    assert "0 (unstable without delay) without" in entry.caption
    assert "stable behind 0.1 s and unstable behind 0.4 s" in entry.caption
    (group,) = claim_groups(entries)
    assert json.loads(json.dumps(group))["section"] == section.SECTION
    assert "delay_margins.png" in render(entries, 1.0)


def _result(differ=0, table3=0.2, margin=0.3, rate=-1.0, found=True, verdicts=("stable", "unstable")):
    disagreement = np.zeros((3, 3), dtype=bool)
    disagreement.flat[:differ] = True
    polemap = types.SimpleNamespace(control_period=0.001, disagreement=lambda c: disagreement)
    recommendation = Recommendation("lag", 0.1)
    if found:
        recommendation.m_adm, recommendation.d_adm, recommendation.delay_margin = 1.0, 10.0, margin
    return section.SampledMarginsResult(
        polemap=polemap, maps=None, table3=(7.5, 24.0), table3_margins={True: table3, False: 0.0},
        recommendation=recommendation, recommended_margin=margin if found else float("nan"),
        recommended_rate=rate if found else float("nan"), target=0.25, bounds=(0.1, 0.4),
        bound_verdicts=dict(zip((0.1, 0.4), verdicts)),
        platform="lag platform (20 rad/s)")


@pytest.mark.parametrize("differ, holds", [(0, True), (1, False), (4, False)])
def test_the_sampled_claim_counts_the_points_that_change_verdict(differ, holds):
    claim = section.sampled_agrees_on_compensated_map(_result(differ=differ))
    assert (claim.holds, claim.ours) == (holds, differ)


@pytest.mark.parametrize("margin, holds", [
    (0.2095, True), (0.1, False), (0.09, False), (0.4, False), (np.inf, False), (0.0, False)])
def test_the_table3_margin_must_lie_strictly_between_the_lag_verdicts(margin, holds):
    claim = section.table3_delay_margin_between_lag_verdicts(_result(table3=margin))
    assert claim.holds is holds
    assert claim.unit == "s" and "stable behind a 0.1 s delay, unstable behind 0.4 s" in claim.text


@pytest.mark.parametrize("verdicts", [("stable", "stable"), ("unstable", "unstable"),
                                      ("unstable", "stable")])
def test_the_table3_margin_claim_needs_both_lag_verdicts(verdicts):
    assert not section.table3_delay_margin_between_lag_verdicts(_result(verdicts=verdicts)).holds


@pytest.mark.parametrize("kwargs, holds", [
    ({}, True), ({"margin": np.inf}, True), ({"margin": 0.249}, False),
    ({"rate": 0.5}, False), ({"found": False}, False)])
def test_the_recommendation_must_keep_the_margin_and_be_stable_sampled(kwargs, holds):
    assert section.recommendation_keeps_the_margin(_result(**kwargs)).holds is holds
