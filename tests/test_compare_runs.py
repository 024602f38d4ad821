"""The behaviour-unchanged check (tests/compare_runs.py) tells one ulp apart and nothing else."""
import math

from tests.compare_runs import differences

DOC = {"scenario": "x", "wall_s": 1.0, "total_s": 2.0, "rmse_m": 1e-3,
       "criteria": [{"name": "a", "value": 0.5, "passed": True}]}


def test_a_document_does_not_differ_from_itself_nor_in_its_timings():
    assert list(differences(DOC, dict(DOC, wall_s=9.0, total_s=0.1))) == []


def test_one_ulp_a_missing_key_and_a_type_change_are_reported():
    ulp = dict(DOC, rmse_m=math.nextafter(1e-3, 1.0))
    assert list(differences(DOC, ulp)) == [f".rmse_m: 0.001 -> {math.nextafter(1e-3, 1.0)!r}"]
    assert list(differences(DOC, {k: v for k, v in DOC.items() if k != "rmse_m"})) == [".rmse_m: only in before"]
    assert list(differences({"n": 1}, {"n": 1.0})) == [".n: 1 -> 1.0"]
    changed = dict(DOC, criteria=[{"name": "a", "value": 0.5, "passed": False}])
    assert list(differences(DOC, changed)) == [".criteria[0].passed: True -> False"]
