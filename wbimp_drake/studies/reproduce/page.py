"""index.html of ``wbimp reproduce``, from the template templates/index.html (jinja2,
every value HTML-escaped).

The page shows before it tells: a summary first (per section its claims held of
total, the paper's figures they come from, a thumbnail linking to the section, and
every failed claim with its reason in one line), then each section's figures and
recordings, then that section's claims (folded when long), then the modelling
deviations and where the time went.
"""

import dataclasses
import itertools
import re
from collections.abc import Iterable
from pathlib import Path

import jinja2

from wbimp_drake.output.files import write_atomically
from wbimp_drake.studies.reproduce.claims import SENSES, Claim

# A section's claims fold into <details> beyond this many rows.
UNFOLDED_CLAIMS = 6
_FIGURE_REFERENCE = re.compile(r"Figs?\. [0-9][0-9a-d\-]*")


@dataclasses.dataclass
class Entry:
    """One result on the index page."""

    section: str
    caption: str
    figures: list  # paths relative to the output directory
    claims: list  # of Claim; empty for a result that checks none
    recording: str = ""  # a Meshcat recording, relative to the output directory
    # Rows of a table the page shows under the caption and claims.json holds beside the
    # claims ({column: number or text}, the same columns in each row).
    table: list = dataclasses.field(default_factory=list)


def resolution_note(section: str, ran: str, full: str) -> str:
    """A caption's last sentence where a beyond-paper section ran at the reproduction's
    coarser default: what it ran (``ran``, e.g. "21 x 21"), against ``full``, and the
    command that runs it in full; "" where they are the same."""
    if ran == full:
        return ""
    return (f" The reproduction's default: {ran}; in full ({full}): "
            f"wbimp reproduce --full --sections {section}.")


def _number(value):
    if value is None:
        return ""
    return f"{value:.3g}" if isinstance(value, float) else str(value)


def check(claim: Claim) -> str:
    """How ours is checked, as a short phrase: "1.5 +/- 0.75", "at most 0.5", or ""."""
    if claim.tolerance is not None:
        return f"{_number(claim.paper)} +/- {_number(claim.tolerance)}"
    if claim.bound is not None:
        return f"{claim.sense} {_number(claim.bound)}"
    return ""


def _meets(claim):
    if claim.tolerance is not None:
        return abs(claim.ours - claim.paper) <= claim.tolerance
    return claim.bound is not None and SENSES[claim.sense](claim.ours, claim.bound)


def reason(claim: Claim) -> str:
    """Why a claim did not hold, in one line: ours against its check."""
    if claim.ours is None:
        return "no number: the run was undetermined or the event did not happen"
    unit = f" {claim.unit}" if claim.unit else ""
    ours = f"ours {_number(claim.ours)}{unit}"
    if not check(claim):
        return ours
    if _meets(claim):
        return f"{ours} meets {check(claim)}{unit}, another condition of the claim did not hold"
    return f"{ours}, needs {check(claim)}{unit}"


def table_view(rows: list) -> dict:
    """An Entry's table as the page shows it: its header and its cells as text."""
    header = list(rows[0]) if rows else []
    return {"header": header, "rows": [[_cell(row[key]) for key in header] for row in rows]}


def _cell(value):
    return "" if value is None else _number(value)


def claim_row(claim: Claim) -> dict:
    """One row of a section's claims table."""
    return {"claim": claim, "paper": _number(claim.paper), "ours": _number(claim.ours),
            "check": check(claim)}


def paper_figures(claims: list) -> str:
    """The paper's figures the paper claims quote, by number: "Figs. 6-8, Fig. 10"."""
    found = (_FIGURE_REFERENCE.findall(c.quote) for c in claims if c.kind == "paper" and c.quote)
    unique = dict.fromkeys(itertools.chain.from_iterable(found))
    return ", ".join(sorted(unique, key=lambda figure: int(re.search(r"[0-9]+", figure).group())))


def section_views(entries: list) -> list:
    """Consecutive entries of one section as one section of the page: its anchor,
    entries, claims (rows), thumbnail and the counts the summary shows."""
    sections = []
    for number, (title, group) in enumerate(itertools.groupby(entries, key=lambda e: e.section)):
        group = list(group)
        claims = [claim for entry in group for claim in entry.claims]
        figures = [figure for entry in group for figure in entry.figures]
        sections.append({
            "anchor": f"section-{number + 1}", "title": title,
            "entries": [(entry, table_view(entry.table)) for entry in group],
            "rows": [claim_row(claim) for claim in claims], "fold": len(claims) > UNFOLDED_CLAIMS,
            "held": sum(claim.holds for claim in claims), "total": len(claims),
            "figures": paper_figures(claims), "thumbnail": figures[0] if figures else "",
            "failed": [(claim, reason(claim)) for claim in claims if not claim.holds],
        })
    return sections


def render(entries: list[Entry], elapsed: float, deviations: Iterable[tuple[str, str]] = (),
           study_seconds: dict[str, float] | None = None) -> str:
    """The page's HTML; ``elapsed`` is the reproduction's wall time (s); ``deviations``
    [(title, text)] of the modelling deviations (deviations.py); ``study_seconds``
    {study: CPU seconds} of the studies run (schedule.py), listed costliest first."""
    environment = jinja2.Environment(
        loader=jinja2.PackageLoader(__package__, "templates"),
        autoescape=True,
        undefined=jinja2.StrictUndefined,
        trim_blocks=True,
        lstrip_blocks=True,
        keep_trailing_newline=True,
    )
    checked = [entry for entry in entries if entry.claims]
    claims = [claim for entry in entries for claim in entry.claims]
    return environment.get_template("index.html").render(
        elapsed=elapsed,
        held=sum(all(claim.holds for claim in entry.claims) for entry in checked),
        checked=len(checked),
        claims_held=sum(claim.holds for claim in claims),
        claims_total=len(claims),
        sections=section_views(entries),
        deviations=list(deviations),
        study_seconds=sorted((study_seconds or {}).items(), key=lambda item: -item[1]),
    )


def write_index(out_dir: str | Path, entries: list[Entry], elapsed: float,
                deviations: Iterable[tuple[str, str]] = (),
                study_seconds: dict[str, float] | None = None) -> None:
    """Writes out_dir/index.html, all or nothing."""
    page = render(entries, elapsed, deviations, study_seconds)
    write_atomically(Path(out_dir) / "index.html", lambda tmp: Path(tmp).write_text(page))
