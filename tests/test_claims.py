"""[[claims]]: published results about the hardware set against the simulation.

A claim reads "agrees" or "differs" with the ratio simulation / paper; it is reported in the
summary and in metrics.json and never changes whether a run passed (the criteria do)."""
from __future__ import annotations

import json

import numpy as np
import pytest

from quadfmu.orchestrator import ScenarioError, parse_scenario
from quadfmu.orchestrator.metrics import evaluate_run
from quadfmu.orchestrator.outputs import format_summary, metrics_document
from quadfmu.orchestrator.results import RunResult

H = 0.01
T = np.arange(0, 101) * H


def scenario(claims, criteria=()):
    data = {
        "scenario": {"name": "x", "step_size": H, "stop_time": 1.0},
        "fmus": {"a": {"fmu": "A"}},
        "metrics": {"peak": {"kind": "max", "signals": ["a.y"]},
                    "rms": {"kind": "rmse", "signals": ["a.y", "a.z"]}},
        "criteria": list(criteria),
        "claims": list(claims),
    }
    return parse_scenario(json.loads(json.dumps(data)), file="scenarios/x.toml")


def run(sc, y, z):
    r = RunResult(scenario=sc.name, variant=None, algorithm="gauss-seidel", in_process=True,
                  step_size=H, start_time=0.0, stop_time=1.0, names=["a.y", "a.z"], time=T,
                  values=np.column_stack([y, z]), steps=100)
    evaluate_run(sc, r)
    return r


def test_a_value_claim_agrees_within_rtol_and_differs_outside_with_the_ratio():
    y = 0.1 * np.ones_like(T)                      # max = rms = 0.1
    for paper, verdict in ((0.1 / 1.2, "agrees"), (0.1 / 1.3, "differs"), (0.1 / 0.8, "agrees"),
                           (0.1 / 0.7, "differs")):
        sc = scenario([{"name": "peak", "metric": "peak", "paper": paper, "rtol": 0.25}])
        c = run(sc, y, y).claims[0]
        assert c.verdict == verdict
        assert c.ratio == pytest.approx(0.1 / paper, rel=1e-12)


def test_a_bound_claim_compares_with_op_and_a_differing_claim_does_not_fail_the_run():
    y = np.linspace(0.0, 0.14, len(T))             # peak 0.14 against "fewer than 10 cm"
    sc = scenario([{"name": "steady state < 10 cm", "metric": "peak", "paper": 0.1, "op": "<",
                    "source": "Section 6"}],
                  criteria=[{"name": "sound", "metric": "peak", "op": "<", "limit": 1.0}])
    r = run(sc, y, y)
    c = r.claims[0]
    assert c.verdict == "differs" and c.ratio == pytest.approx(1.4, rel=1e-12)
    assert r.passed                                # the criteria decide, the claim does not
    doc = metrics_document(sc, r)
    assert doc["passed"] is True
    assert doc["claims"][0]["verdict"] == "differs" and doc["claims"][0]["paper"] == 0.1
    assert doc["claims"][0]["ratio"] == pytest.approx(1.4, rel=1e-12)
    text = format_summary(sc, r)
    assert "differs" in text and "PASSED" in text.splitlines()[-1]


def test_a_vector_claim_and_one_component():
    y, z = 0.02 * np.ones_like(T), 0.05 * np.ones_like(T)
    sc = scenario([{"name": "all", "metric": "rms", "paper": [0.02, 0.02]},
                   {"name": "z", "metric": "rms", "paper": 0.05, "component": 1, "role": "calibration"}])
    a, b = run(sc, y, z).claims
    assert a.verdict == "differs" and a.ratio == pytest.approx([1.0, 2.5], rel=1e-12)
    assert b.verdict == "agrees" and b.value == pytest.approx(0.05) and b.role == "calibration"


def test_a_scenario_without_claims_writes_no_claims_key():
    sc = scenario([])
    assert "claims" not in metrics_document(sc, run(sc, T, T))


@pytest.mark.parametrize("claim, message", [
    ({"metric": "nope", "paper": 1.0}, "claims[0].metric: unknown metric 'nope'"),
    ({"metric": "peak", "paper": "a"}, "claims[0].paper: expected a finite number"),
    ({"metric": "peak", "paper": 0.0}, "claims[0].paper: a value claim needs a nonzero"),
    ({"metric": "peak", "paper": 1.0, "op": "<", "rtol": 0.1}, "claims[0].rtol: a claim is a bound"),
    ({"metric": "peak", "paper": 1.0, "role": "fit"}, "claims[0].role: 'fit' is not one of"),
    ({"metric": "peak", "paper": 1.0, "tolerance": 1}, "claims[0].tolerance: unknown key"),
])
def test_bad_claims_are_refused_in_one_line_naming_the_key(claim, message):
    with pytest.raises(ScenarioError) as e:
        scenario([claim])
    assert message in str(e.value) and "\n" not in str(e.value)
