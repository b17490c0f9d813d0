"""What every record of claims.json must carry: the checks the end-to-end tests apply
to a reproduction's claims (tests/test_claim_records.py shows each one failing)."""

import html
import re

from wbimp_drake.studies.reproduce.claims import KINDS, PAPER, SENSES

FIELDS = {"name", "text", "holds", "kind", "quote", "paper", "ours", "tolerance", "bound",
          "sense", "unit"}


def record_problems(record):
    """What is wrong with one claims.json record, one line each ([] when nothing)."""
    name = record.get("name")
    if set(record) != FIELDS:
        return [f"{name}: fields {sorted(set(record) ^ FIELDS)} missing or extra"]
    problems = []
    if record["kind"] not in KINDS:
        problems.append(f"{name}: kind {record['kind']!r} is not one of {KINDS}")
    quote = record["quote"]
    if record["kind"] == PAPER and not (isinstance(quote, str) and quote.startswith("Sect. ")):
        problems.append(f"{name}: a paper claim needs the paper's place (\"Sect. 5, Fig. 9\"), got {quote!r}")
    paper, ours, tolerance = record["paper"], record["ours"], record["tolerance"]
    if tolerance is not None and (paper is None or not 0 <= tolerance < abs(paper)):
        problems.append(f"{name}: tolerance {tolerance} is not narrower than the paper's {paper}")
    bound, sense = record["bound"], record["sense"]
    if (bound is None) != (sense is None) or sense not in (None, *SENSES):
        problems.append(f"{name}: bound {bound!r} and sense {sense!r} do not go together")
    if not isinstance(record["unit"], str):
        problems.append(f"{name}: unit {record['unit']!r} is not a string")
    elif ours is not None and not record["unit"]:
        problems.append(f"{name}: ours {ours} has no unit")
    if record["holds"] and ours is not None:
        if tolerance is not None and paper is not None and abs(ours - paper) > tolerance:
            problems.append(f"{name}: holds with {ours}, outside {paper} +/- {tolerance}")
        if sense in SENSES and bound is not None and not SENSES[sense](ours, bound):
            problems.append(f"{name}: holds with {ours}, not {sense} {bound}")
    return problems


def claims_json_problems(groups):
    """Every problem of every record of claims.json's groups."""
    return [problem for group in groups for record in group["claims"]
            for problem in record_problems(record)]


# The page's texts that cite claims' numbers: title -> the claims their "(ideal platform:
# 0.33; ...)" lists cite, in the order the lists appear (studies/reproduce/deviations.py).
CITING_TEXTS = {
    "E1's trajectory duration": ("e1_tcp_oscillation", "e1_kinetic_energy_oscillation"),
    "E2's base offset": ("e2_base_offset",),
    "E3's touch and time scale": ("e3_unstable_without_compensation", "e3_touch_limit_time",
                                  "e3_touch_below_limit_at_table3"),
}
_LIST = re.compile(r"\(((?:[\w ]+ platform: [^;()]+)(?:; [\w ]+ platform: [^;()]+)*)\)")
_ITEM = re.compile(r"([\w ]+) platform: ([+-]?[0-9]+(?:\.([0-9]+))?)")


def page_deviations(page):
    """{title: text} of the page's deviations, unescaped."""
    return {html.unescape(title): html.unescape(text)
            for title, text in re.findall(r"<dt><b>(.*?)</b></dt><dd>(.*?)</dd>", page, re.S)}


def cited_number_problems(texts, groups):
    """What in the texts of CITING_TEXTS disagrees with claims.json's groups: each number
    a list cites must be its claim's ``ours`` in that platform's section (to the digits
    printed), and every platform whose claim has a number must be cited."""
    ours = {}
    for group in groups:
        platform = group["section"].removeprefix("Experiments on the ").removesuffix(" platform")
        for record in group["claims"]:
            if record["ours"] is not None:
                ours[record["name"], platform.lower()] = record["ours"]
    problems = []
    for title, names in CITING_TEXTS.items():
        lists = _LIST.findall(texts.get(title, ""))
        cited_names = [name for name in names if any(key[0] == name for key in ours)]
        if len(lists) < len(cited_names):
            problems.append(f"{title}: {len(lists)} number lists for the claims {cited_names}")
            continue
        for name, found in zip(cited_names, lists):
            items = {platform.strip(): (float(number), len(digits)) for platform, number, digits in _ITEM.findall(found)}
            expected = {platform for key, platform in ours if key == name}
            if set(items) != expected:
                problems.append(f"{title}: {name} cites {sorted(items)}, claims.json has {sorted(expected)}")
            for platform, (number, digits) in items.items():
                value = ours.get((name, platform))
                if value is None or abs(number - value) > 0.5 * 10.0 ** -digits + 1e-12:
                    problems.append(f"{title}: {name} on {platform} cited as {number}, claims.json says {value}")
    return problems
