"""The reproduction's section on the storage balance (25) and the TCP modes' damping
(studies/reproduce/passivity.py): the section as it runs, and its balance claim
failing on a controller whose compensation is broken."""

import dataclasses
import json

import numpy as np
import pytest

from claim_records import claims_json_problems
from wbimp_drake.control import impedance_numerics
from wbimp_drake.studies.reproduce import MANIFEST
from wbimp_drake.studies.reproduce import passivity as section
from wbimp_drake.studies.reproduce.claims import claim_groups


def test_the_balance_holds_with_and_without_the_observer_and_breaks_without_compensation(tmp_path):
    """Measured: 0.25 % of the largest V without the observer, 0.39 % with it, 102 %
    without compensation; Table 3's slowest TCP pair -4.30 +/- 16.87j, zeta 0.25."""
    (entry,) = section.passivity_entries(MANIFEST, tmp_path)
    assert entry.section == section.SECTION
    assert entry.figures == ["passivity/passivity.png"]
    assert (tmp_path / entry.figures[0]).stat().st_size > 10_000
    claims = {claim.name: claim for claim in entry.claims}
    assert list(claims) == ["storage_balance_without_observer", "storage_balance_with_observer",
                            "storage_balance_breaks_without_compensation", "tcp_modes_damped_below_design"]
    assert all(claim.holds for claim in claims.values()), claims
    assert [claims[name].kind for name in claims] == ["paper", "implementation", "paper", "regression"]
    # Away from their bounds: the balance to under half its tolerance, the broken one by 10x.
    for name in ("storage_balance_without_observer", "storage_balance_with_observer"):
        assert claims[name].ours < 0.5 * claims[name].bound
    assert claims["storage_balance_breaks_without_compensation"].ours > 10 * MANIFEST.passivity.broken_share * 100
    assert claims["tcp_modes_damped_below_design"].ours == pytest.approx(0.247, abs=0.002)
    assert "the slowest, -4.30 +/- 16.87j, has zeta 0.25 against the design's xi = 0.7" in entry.caption.lower()
    assert "-0.99 +/- 1.74j (zeta 0.50), is the torso's null-space posture mode" in entry.caption
    (group,) = claim_groups([entry])
    assert json.loads(json.dumps(group))["section"] == section.SECTION
    assert claims_json_problems([group]) == []


class HalfCompensation:
    """impedance_numerics.UPPER_BODY_TORQUE with the compensation M_qr rdd + C_qr rd at
    half strength (the Python path the Drake loop runs), as tests/test_mutations.py."""

    def __init__(self, original):
        self.original = original

    def __call__(self, compiled):
        def upper_body_torque(terms, rdd, weight, setup):
            return self.original.python(terms, rdd, 0.5 * weight, setup)

        return upper_body_torque


def test_the_balance_claim_fails_on_a_controller_with_half_its_compensation(monkeypatch):
    study = dataclasses.replace(MANIFEST.passivity, duration=0.6)
    scenario = section.balance_scenario(study, 0.0, True)
    monkeypatch.setattr(impedance_numerics, "UPPER_BODY_TORQUE",
                        HalfCompensation(impedance_numerics.UPPER_BODY_TORQUE))
    broken = section.balance_run(scenario)
    result = section.PassivityResult(balances={"without observer": broken}, modes={}, xi=0.7)
    claim = section.balance_holds(result, "without observer", study, "paper")
    assert not claim.holds and claim.ours > 5 * claim.bound, claim


def test_the_balance_share_by_hand():
    time = np.linspace(0.0, 1.0, 5)
    storage = np.array([0.0, 1.0, 1.5, 1.2, 1.0])
    for residual, holds in ((np.array([0.0, 0.01, -0.03, 0.02, 0.0]), False),
                            (np.array([0.0, 0.001, -0.006, 0.002, 0.0]), True)):
        balance = section.Balance(time=time, residual=residual, storage=storage)
        assert balance.share == pytest.approx(np.abs(residual).max() / 1.5)
        result = section.PassivityResult(balances={"with observer": balance}, modes={}, xi=0.7)
        claim = section.balance_holds(result, "with observer", MANIFEST.passivity, "implementation")
        assert claim.holds == holds and claim.name == "storage_balance_with_observer"
        assert (claim.ours, claim.bound, claim.sense, claim.unit) == (
            pytest.approx(100 * balance.share), pytest.approx(1.0), "below", "%")
