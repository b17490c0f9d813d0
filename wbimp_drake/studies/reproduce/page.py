"""index.html of ``wbimp reproduce``: every figure and recording with its caption and
claims, from the template templates/index.html (jinja2, every value HTML-escaped)."""

import dataclasses
import itertools
from pathlib import Path

import jinja2

from wbimp_drake.output.files import write_atomically


@dataclasses.dataclass
class Entry:
    """One result on the index page."""

    section: str
    caption: str
    figures: list  # paths relative to the output directory
    claims: list  # of Claim; empty for a result that checks none
    recording: str = ""  # a Meshcat recording, relative to the output directory


def _number(value):
    if value is None:
        return ""
    return f"{value:.3g}" if isinstance(value, float) else str(value)


def claim_rows(entries):
    """One row per claim for the table at the top: section, claim, paper, ours, tolerance."""
    return [
        {"section": entry.section, "claim": claim, "paper": _number(claim.paper),
         "ours": _number(claim.ours), "tolerance": _number(claim.tolerance)}
        for entry in entries for claim in entry.claims
    ]


def render(entries, elapsed, deviations=(), study_seconds=None):
    """The page's HTML; ``elapsed`` is the reproduction's wall time (s); ``deviations``
    [(title, text)] of the modelling deviations (deviations.py); ``study_seconds``
    {study: CPU seconds} of the studies run (schedule.py), listed costliest first."""
    environment = jinja2.Environment(
        loader=jinja2.PackageLoader("wbimp_drake.studies.reproduce", "templates"),
        autoescape=True,
        undefined=jinja2.StrictUndefined,
        trim_blocks=True,
        lstrip_blocks=True,
        keep_trailing_newline=True,
    )
    checked = [entry for entry in entries if entry.claims]
    return environment.get_template("index.html").render(
        elapsed=elapsed,
        held=sum(all(claim.holds for claim in entry.claims) for entry in checked),
        checked=len(checked),
        rows=claim_rows(entries),
        deviations=list(deviations),
        study_seconds=sorted((study_seconds or {}).items(), key=lambda item: -item[1]),
        # Consecutive entries of one section share its heading.
        sections=[
            (section, list(group))
            for section, group in itertools.groupby(entries, key=lambda entry: entry.section)
        ],
    )


def write_index(out_dir, entries, elapsed, deviations=(), study_seconds=None):
    """Writes out_dir/index.html, all or nothing."""
    page = render(entries, elapsed, deviations, study_seconds)
    write_atomically(Path(out_dir) / "index.html", lambda tmp: Path(tmp).write_text(page))
