"""The checks of tests/claim_records.py on hand-made claims.json records: a complete
record passes, and each way a record can be incomplete or too lenient is named."""

import pytest

from claim_records import claims_json_problems, record_problems
from wbimp_drake.studies.reproduce.claims import Claim

GOOD = Claim(name="e3_limit", text="t", holds=True, quote="Sect. 5, E3, Fig. 11", paper=1.5,
             ours=1.9, tolerance=0.75, unit="s").record()


def test_a_complete_record_has_no_problem():
    assert record_problems(GOOD) == []
    bounded = Claim(name="ratio", text="t", holds=True, quote="Sect. 5, E1, Fig. 8", ours=0.3,
                    bound=0.5, sense="at most", unit="ratio").record()
    assert claims_json_problems([{"claims": [GOOD, bounded]}]) == []


@pytest.mark.parametrize("change, problem", [
    ({"kind": "regression check"}, "kind 'regression check' is not one of"),
    ({"quote": None}, "a paper claim needs the paper's place"),
    ({"quote": "seed/paper.txt"}, "a paper claim needs the paper's place"),
    ({"tolerance": 1.5}, "tolerance 1.5 is not narrower than the paper's 1.5"),
    ({"paper": None}, "tolerance 0.75 is not narrower than the paper's None"),
    ({"ours": 2.51}, "holds with 2.51, outside 1.5 +/- 0.75"),
    ({"bound": 3.0}, "bound 3.0 and sense None do not go together"),
    ({"sense": "about", "bound": 1.0}, "bound 1.0 and sense 'about' do not go together"),
    ({"unit": None}, "unit None is not a string"),
    ({"unit": ""}, "ours 1.9 has no unit"),
])
def test_each_gap_or_lenient_check_is_named(change, problem):
    problems = record_problems({**GOOD, **change})
    assert len(problems) == 1 and problem in problems[0], problems


def test_a_missing_field_is_named():
    record = {key: value for key, value in GOOD.items() if key != "quote"}
    assert record_problems(record) == ["e3_limit: fields ['quote'] missing or extra"]


def test_a_held_bound_the_number_breaks_is_named():
    record = Claim(name="ratio", text="t", holds=True, quote="Sect. 5", ours=0.3, bound=0.5,
                   sense="at most", unit="ratio").record()
    assert record_problems({**record, "ours": 0.6}) == ["ratio: holds with 0.6, not at most 0.5"]


@pytest.mark.parametrize("fields, message", [
    ({"kind": "paper check"}, "kind must be one of"),
    ({"quote": None}, "a paper claim needs the place it is quoted from"),
    ({"paper": 1.5, "tolerance": 1.5}, "needs a paper number wider than it"),
    ({"bound": 1.0}, "bound and sense"),
])
def test_a_claim_cannot_be_made_without_them(fields, message):
    with pytest.raises(ValueError, match=message):
        Claim(name="c", text="t", holds=True, **{"quote": "Sect. 5", **fields})
