"""The claims ``wbimp reproduce`` checks, as functions of the results they read.

Each function takes one study's result and returns a :class:`Claim`: the text the
page and claims.json show, whether it held, and, where they apply, the paper's number,
ours and the tolerance the check allows. The manifest names which claims each study
checks.

A claim on simulated runs never holds if a run it reads is "undetermined" (too short
to judge, see wbimp_drake.analysis.run_summary): --quick cuts the runs short, and a
claim there says "did not hold" rather than guess.

Every claim has a kind (KINDS): "paper" states the paper's observation, with the place
it comes from (``quote``: "Sect. 5, Fig. 9"); "regression" records what this
reproduction found beyond the paper (the lag platforms), so that a change which alters
the finding is noticed; "implementation" checks a feature of ours the paper does not
have; "calibration" checks a model against the study that chose it.

A number is checked in one of two ways: two-sided, ``ours`` within ``paper`` +/-
``tolerance`` (narrower than the paper's number itself), or one-sided, ``ours``
``sense`` ``bound`` ("at most 0.5"). A claim without either is a verdict (stable,
unstable) whose ``ours`` is the number it rests on.
"""

import dataclasses
import operator

import numpy as np

from wbimp_drake.analysis.polemap import PoleMap
from wbimp_drake.analysis.stability import STABLE, UNSTABLE
from wbimp_drake.scenario.schema import Scenario

PAPER, REGRESSION, IMPLEMENTATION, CALIBRATION = "paper", "regression", "implementation", "calibration"
KINDS = (PAPER, REGRESSION, IMPLEMENTATION, CALIBRATION)
# How ``ours`` compares with a one-sided ``bound``.
SENSES = {"at most": operator.le, "at least": operator.ge, "below": operator.lt, "above": operator.gt}


@dataclasses.dataclass(frozen=True)
class Claim:
    """One checked statement about a result."""

    name: str  # the claim function's name
    text: str  # as claims.json and the page show it
    holds: bool
    kind: str = PAPER  # one of KINDS
    quote: str | None = None  # where in the paper the claim comes from: "Sect. 5, Fig. 9"
    paper: float | None = None  # the paper's number, where it gives one
    ours: float | None = None  # the number the verdict rests on
    tolerance: float | None = None  # two-sided: ours within paper +/- tolerance
    bound: float | None = None  # one-sided: ours ``sense`` bound
    sense: str | None = None  # one of SENSES, with bound
    unit: str = ""  # of paper, ours, tolerance and bound

    def __post_init__(self):
        if self.kind not in KINDS:
            raise ValueError(f"claim {self.name}: kind must be one of {', '.join(KINDS)}, got {self.kind!r}")
        if self.kind == PAPER and not self.quote:
            raise ValueError(f"claim {self.name}: a paper claim needs the place it is quoted from")
        if self.tolerance is not None and (self.paper is None or not 0 <= self.tolerance < abs(self.paper)):
            raise ValueError(f"claim {self.name}: tolerance {self.tolerance} needs a paper number "
                             f"wider than it, got {self.paper}")
        if (self.bound is None) != (self.sense is None) or self.sense not in (None, *SENSES):
            raise ValueError(f"claim {self.name}: bound and sense ({', '.join(SENSES)}) go together, "
                             f"got {self.bound!r} and {self.sense!r}")

    def record(self) -> dict:
        """The claim as claims.json holds it."""
        return {
            "name": self.name, "text": self.text, "holds": bool(self.holds),
            "kind": self.kind, "quote": self.quote,
            "paper": self.paper, "ours": _finite(self.ours), "tolerance": self.tolerance,
            "bound": self.bound, "sense": self.sense, "unit": self.unit,
        }


@dataclasses.dataclass
class JustinMap:
    """Justin's map at one posture and the exact verdicts of the named admittances."""

    polemap: PoleMap
    verdicts: dict  # (admittance label, compensation) -> PoleReport


@dataclasses.dataclass
class LagMap:
    """Justin's map on one lag platform, against the ideal platform's map."""

    polemap: PoleMap
    reference: PoleMap  # of the ideal platform
    compensation_suffices: bool  # what we found: compensation keeps the whole map stable


@dataclasses.dataclass
class Run:
    """What the claims read of one simulated run."""

    summary: dict  # the run's summary.json
    base_reversals: int  # sign changes of the base's forward velocity after the release
    metrics: dict = dataclasses.field(default_factory=dict)  # see experiments.run_metrics


@dataclasses.dataclass
class ExperimentRuns:
    """One experiment with (True) and without (False) compensation."""

    scenario: Scenario  # the experiment's, on this platform
    runs: dict  # compensation -> Run; "limited": with compensation and a velocity limit


def _finite(value):
    """A number for claims.json: None for none, or for one that is not finite (JSON has no inf)."""
    return None if value is None or not np.isfinite(value) else float(value)


def failure_margin(claim: Claim) -> float | None:
    """How far ``ours`` lies past the claim's check, as a share of its tolerance (positive
    where it fails the check): two-sided, (|ours - paper| - tolerance) / tolerance;
    one-sided, the distance past ``bound`` over |bound| (a ratio's or share's tolerance,
    counted from zero). None without a number or a check, or with a bound of 0."""
    if claim.ours is None or not np.isfinite(claim.ours):
        return None
    if claim.tolerance is not None:
        return (abs(claim.ours - claim.paper) - claim.tolerance) / claim.tolerance if claim.tolerance else None
    if claim.bound is None or claim.bound == 0:
        return None
    past = claim.ours - claim.bound if claim.sense in ("at most", "below") else claim.bound - claim.ours
    return float(past / abs(claim.bound))


def claim_groups(entries: list) -> list:
    """claims.json: the section, result and claims (Claim.record) of every entry that
    checks any, and the entry's table (Entry.table) where it has one."""
    return [
        {"section": e.section, "result": e.caption, "claims": [c.record() for c in e.claims],
         **({"table": e.table} if e.table else {})}
        for e in entries
        if e.claims
    ]


def _determined(*runs):
    return all(run.summary.get("verdict") != "undetermined" for run in runs)


def _grid_stable(polemap):
    return bool(np.all(polemap.max_real_compensated < -polemap.tolerance))


# Fig. 4 (Sect. 3.5), on the 3-DOF robot's PoleMap.

def fig4_compensated_grid_stable(polemap: PoleMap) -> Claim:
    return Claim(
        name="fig4_compensated_grid_stable",
        text="with compensation every m_adm, d_adm > 0 of the grid is stable",
        holds=_grid_stable(polemap),
        quote="Sect. 3.5, Fig. 4", ours=float(np.max(polemap.max_real_compensated)),
        bound=-polemap.tolerance, sense="below", unit="1/s",
    )


def fig4_small_admittance_unstable(polemap: PoleMap) -> Claim:
    return Claim(
        name="fig4_small_admittance_unstable",
        text="without compensation an unstable region exists at small m_adm, d_adm",
        holds=bool(polemap.max_real_uncompensated[0, 0] > polemap.tolerance),
        quote="Sect. 3.5, Fig. 4", ours=float(polemap.max_real_uncompensated[0, 0]),
        bound=polemap.tolerance, sense="above", unit="1/s",
    )


# Justin's maps on the ideal platform (Sect. 5), on a JustinMap.

def justin_compensated_grid_stable(result: JustinMap) -> Claim:
    return Claim(
        name="justin_compensated_grid_stable",
        text="with compensation the whole grid is stable",
        holds=_grid_stable(result.polemap),
        quote="Sect. 4.2 (asymptotic stability for every admittance)",
        ours=float(np.max(result.polemap.max_real_compensated)),
        bound=-result.polemap.tolerance, sense="below", unit="1/s",
    )


def justin_unstable_region_exists(result: JustinMap) -> Claim:
    return Claim(
        name="justin_unstable_region_exists",
        text="without compensation an unstable region exists",
        holds=bool(np.any(result.polemap.max_real_uncompensated > result.polemap.tolerance)),
        quote="Sect. 5, E3, Fig. 11", ours=float(np.max(result.polemap.max_real_uncompensated)),
        bound=result.polemap.tolerance, sense="above", unit="1/s",
    )


def _verdict_claim(result, name, text, key, verdict, quote):
    report = result.verdicts[key]
    return Claim(name=name, text=text, holds=report.verdict == verdict, quote=quote,
                 ours=float(report.max_real), unit="1/s")


def table3_stable_without_compensation(result: JustinMap) -> Claim:
    return _verdict_claim(
        result, "table3_stable_without_compensation",
        "Table 3's admittance is stable even without compensation (E1)", ("Table 3", False), STABLE,
        "Sect. 5, E1, Figs. 6-8",
    )


def e3_admittance_stable_with_compensation(result: JustinMap) -> Claim:
    return _verdict_claim(
        result, "e3_admittance_stable_with_compensation",
        "E3's critical admittance: stable with compensation", ("E3", True), STABLE,
        "Sect. 5, E3, Fig. 10",
    )


def e3_admittance_unstable_without_compensation(result: JustinMap) -> Claim:
    return _verdict_claim(
        result, "e3_admittance_unstable_without_compensation",
        "E3's critical admittance: unstable without compensation", ("E3", False), UNSTABLE,
        "Sect. 5, E3, Fig. 11",
    )


# Beyond the paper: Justin on lag platforms, on a LagMap.

def lag_unstable_region_grows(result: LagMap) -> Claim:
    """Regression check: the unstable share of the grid grows on a lag platform."""
    share = result.polemap.unstable_share(compensated=False)
    return Claim(
        name="lag_unstable_region_grows",
        text="regression check: without compensation the unstable region is larger than on "
        "the ideal platform",
        holds=share > result.reference.unstable_share(compensated=False), kind=REGRESSION,
        ours=share, bound=result.reference.unstable_share(compensated=False), sense="above",
        unit="share of the grid",
    )


def lag_compensation_verdict(result: LagMap) -> Claim:
    """Regression check: compensation keeps the map stable where we found it did."""
    stable = _grid_stable(result.polemap)
    if result.compensation_suffices:
        text, holds = "regression check: with compensation the whole grid is stable", stable
    else:
        text, holds = "regression check: compensation no longer keeps the whole grid stable", not stable
    return Claim(
        name="lag_compensation_verdict",
        text=text,
        holds=holds,
        kind=REGRESSION, ours=result.polemap.unstable_share(compensated=True),
        unit="share of the grid",
    )
