"""The claims ``wbimp reproduce`` checks, as functions of the results they read.

Each function takes one study's result and returns a :class:`Claim`: the text the
page and claims.json show, whether it held, and, where they apply, the paper's number,
ours and the tolerance the check allows. The manifest names which claims each study
checks.

A claim on simulated runs never holds if a run it reads is "undetermined" (too short
to judge, see wbimp_drake.analysis.run_summary): --quick cuts the runs short, and a
claim there says "did not hold" rather than guess.

Claims marked ``regression=True`` are not the paper's: they record what this
reproduction found beyond it (the lag platforms), so that a change which alters the
finding is noticed. claims.json and the page label them "regression check".
"""

import dataclasses

import numpy as np

from wbimp_drake.analysis.stability import STABLE, UNSTABLE

@dataclasses.dataclass(frozen=True)
class Claim:
    """One checked statement about a result."""

    name: str  # the claim function's name
    text: str  # as claims.json and the page show it
    holds: bool
    paper: float | None = None  # the paper's number, where it gives one
    ours: float | None = None  # the number the verdict rests on
    tolerance: float | None = None  # how far ours may be from the bound the text states
    regression: bool = False  # a check of our own finding, not a claim of the paper
    unit: str = ""  # of paper, ours and tolerance

    def record(self):
        """The claim as claims.json holds it."""
        return {
            "name": self.name, "text": self.text, "holds": bool(self.holds),
            "kind": "regression check" if self.regression else "paper",
            "paper": self.paper, "ours": _finite(self.ours),
            "tolerance": self.tolerance, "unit": self.unit,
        }


@dataclasses.dataclass
class JustinMap:
    """Justin's map at one posture and the exact verdicts of the named admittances."""

    polemap: object  # PoleMap
    verdicts: dict  # (admittance label, compensation) -> PoleReport


@dataclasses.dataclass
class LagMap:
    """Justin's map on one lag platform, against the ideal platform's map."""

    polemap: object  # PoleMap
    reference: object  # PoleMap of the ideal platform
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

    scenario: object  # the experiment's Scenario on this platform
    runs: dict  # compensation -> Run; "limited": with compensation and a velocity limit


def _finite(value):
    """A number for claims.json: None for none, or for one that is not finite (JSON has no inf)."""
    return None if value is None or not np.isfinite(value) else float(value)


def claim_groups(entries):
    """claims.json: the section, result and claims (Claim.record) of every entry that checks any."""
    return [
        {"section": e.section, "result": e.caption, "claims": [c.record() for c in e.claims]}
        for e in entries
        if e.claims
    ]


def _determined(*runs):
    return all(run.summary.get("verdict") != "undetermined" for run in runs)


def _grid_stable(polemap):
    return bool(np.all(polemap.max_real_compensated < -polemap.tolerance))


# Fig. 4 (Sect. 3.5), on the 3-DOF robot's PoleMap.

def fig4_compensated_grid_stable(polemap):
    return Claim(
        name="fig4_compensated_grid_stable",
        text="with compensation every m_adm, d_adm > 0 of the grid is stable",
        holds=_grid_stable(polemap),
        ours=float(np.max(polemap.max_real_compensated)),
        tolerance=polemap.tolerance,
    )


def fig4_small_admittance_unstable(polemap):
    return Claim(
        name="fig4_small_admittance_unstable",
        text="without compensation an unstable region exists at small m_adm, d_adm",
        holds=bool(polemap.max_real_uncompensated[0, 0] > polemap.tolerance),
        ours=float(polemap.max_real_uncompensated[0, 0]),
        tolerance=polemap.tolerance,
    )


# Justin's maps on the ideal platform (Sect. 5), on a JustinMap.

def justin_compensated_grid_stable(result):
    return Claim(
        name="justin_compensated_grid_stable",
        text="with compensation the whole grid is stable",
        holds=_grid_stable(result.polemap),
        ours=float(np.max(result.polemap.max_real_compensated)),
        tolerance=result.polemap.tolerance,
    )


def justin_unstable_region_exists(result):
    return Claim(
        name="justin_unstable_region_exists",
        text="without compensation an unstable region exists",
        holds=bool(np.any(result.polemap.max_real_uncompensated > result.polemap.tolerance)),
        ours=float(np.max(result.polemap.max_real_uncompensated)),
        tolerance=result.polemap.tolerance,
    )


def _verdict_claim(result, name, text, key, verdict):
    report = result.verdicts[key]
    return Claim(name=name, text=text, holds=report.verdict == verdict, ours=float(report.max_real))


def table3_stable_without_compensation(result):
    return _verdict_claim(
        result, "table3_stable_without_compensation",
        "Table 3's admittance is stable even without compensation (E1)", ("Table 3", False), STABLE,
    )


def e3_admittance_stable_with_compensation(result):
    return _verdict_claim(
        result, "e3_admittance_stable_with_compensation",
        "E3's critical admittance: stable with compensation", ("E3", True), STABLE,
    )


def e3_admittance_unstable_without_compensation(result):
    return _verdict_claim(
        result, "e3_admittance_unstable_without_compensation",
        "E3's critical admittance: unstable without compensation", ("E3", False), UNSTABLE,
    )


# Beyond the paper: Justin on lag platforms, on a LagMap.

def lag_unstable_region_grows(result):
    """Regression check: the unstable share of the grid grows on a lag platform."""
    share = result.polemap.unstable_share(compensated=False)
    return Claim(
        name="lag_unstable_region_grows",
        text="regression check: without compensation the unstable region is larger than on "
        "the ideal platform",
        holds=share > result.reference.unstable_share(compensated=False),
        ours=share, unit="share of the grid", regression=True,
    )


def lag_compensation_verdict(result):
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
        ours=result.polemap.unstable_share(compensated=True),
        regression=True, unit="share of the grid",
    )
