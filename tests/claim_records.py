"""What every record of claims.json must carry: the checks the end-to-end tests apply
to a reproduction's claims (tests/test_claim_records.py shows each one failing)."""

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
