"""studies/reproduce/damping_design.py: the whole-body damping design against the paper's
on Justin, its claims, and the claims failing where the option is not applied."""

import dataclasses

import numpy as np
import pytest

from wbimp_drake.studies.reproduce import damping_design as section
from wbimp_drake.studies.reproduce.manifest import MANIFEST, parse_sections

QUICK = dataclasses.replace(MANIFEST, quick=True)


@pytest.fixture(scope="module")
def entry(tmp_path_factory):
    out = tmp_path_factory.mktemp("reproduce")
    (found,) = section.damping_design_entries(QUICK, out)
    return found, out


def test_the_section_is_registered_beyond_the_paper():
    assert "damping_design" in parse_sections("beyond")
    assert "damping_design" not in parse_sections("paper")
    assert section.SECTION.startswith("Beyond the paper")


def test_every_claim_holds_and_the_page_says_the_numbers(entry):
    found, out = entry
    claims = {claim.name: claim for claim in found.claims}
    assert [claim.name for claim in found.claims if not claim.holds] == []
    assert (out / found.figures[0]).stat().st_size > 10_000
    at_design = claims["whole_body_damping_tcp_modes_at_design"]
    below = claims["paper_damping_tcp_modes_below_design"]
    # The option lifts the least damped TCP mode from about 0.25 to about xi.
    assert below.ours < 0.4 < 0.6 < at_design.ours
    assert f"zeta {below.ours:.2f} to {at_design.ours:.2f}" in found.caption
    assert claims["whole_body_damping_map_stable_with_compensation"].ours < 0
    assert "beyond the paper" in at_design.text


@pytest.fixture(scope="module")
def unapplied():
    """The study with the paper's design in both places: the option not applied."""
    return section.damping_design_study(QUICK, maps=False, designs=("paper", "paper"))


def test_the_claims_fail_where_the_option_is_not_applied(unapplied):
    assert not section.whole_body_tcp_modes_at_design(unapplied).holds
    assert not section.whole_body_e1_oscillation(unapplied).holds
    assert section.paper_tcp_modes_below_design(unapplied).holds


def test_the_map_claim_fails_on_an_unstable_point():
    """The map claim on a map with one unstable point (the uncompensated map's values
    in place of the compensated ones, of the 3-DOF robot at an unstable admittance)."""
    from wbimp_drake.analysis.polemap import PoleMap

    values = np.array([[-0.5, 0.357]])
    polemap = PoleMap(m_adm=np.array([1.0]), d_adm=np.array([0.1, 1.0]),
                      max_real_uncompensated=values, max_real_compensated=values,
                      stiffness=np.array(1.0), tolerance=1e-8)
    design = section.DesignResult(modes=[], polemap=polemap, e1_time=np.zeros(0),
                                  e1_error=np.zeros(0), e1_metrics={})
    result = section.DampingDesignResult(designs={"paper": design, "whole_body": design},
                                         xi=0.7, table3=(1.0, 1.0), tolerance=0.15)
    claim = section.whole_body_map_stable_with_compensation(result)
    assert not claim.holds and claim.ours == pytest.approx(0.357)
