"""Entries written for one model or one algorithm: start values (``models``, ``algorithms``),
[[agree]] and metrics with ``models``, which apply where the FMU is that model and leave another
model in its place alone; a misspelt name is still an error where they apply. Checked with the
fixture FMUs in-process (the resolution does not depend on the host)."""
from __future__ import annotations

import math

import pytest

from quadfmu.orchestrator import ScenarioError, parse_scenario, prepare_system, run_scenario

H = 0.01


def scenario(integrator: str = "OrchFxIntegrator", algorithm: str = "gauss-seidel", **extra):
    """A source feeding an FMU ``int`` (the integrator, or another model in its place), with
    start values for the integrator's model and for Jacobi runs, and what ``extra`` adds."""
    data = {
        "scenario": {"name": "t", "step_size": H, "stop_time": 0.5, "algorithm": algorithm},
        "fmus": {"src": {"fmu": "OrchFxSource", "parameters": {"amp": 2.0}},
                 "int": {"fmu": integrator, "slot": "integrator",
                         "models": {"OrchFxIntegrator": {"parameters": {"x0": 1.5}},
                                    "OrchFxLag": {"parameters": {"x0": -1.0}}},
                         "algorithms": {"jacobi": {"parameters": {"u": 0.25}}}}},
        "connections": [{"from": "src.t", "to": "int.u"}] if algorithm != "jacobi" else [],
        "record": {"signals": ["src.*", "int.*"]},
    }
    for k, v in extra.items():
        data[k] = v
    return parse_scenario(data, file="t.toml")


def values(system, fmu):
    return {v.name: x for v, x in system.parameters[fmu]}


def test_start_values_for_a_model_apply_where_the_fmu_is_that_model_only(fx_classes):
    """x0 = 1.5 for OrchFxIntegrator, -1 for OrchFxLag; in its place a gain (neither model, and
    without x0) is given neither, and the run is not refused."""
    for model, want in (("OrchFxIntegrator", {"x0": 1.5}), ("OrchFxLag", {"x0": -1.0}), ("OrchFxGain", {})):
        _, system, _ = prepare_system(scenario(model), fx_classes, in_process=True)
        assert values(system, "int") == want, model
    r = run_scenario(scenario("OrchFxIntegrator"), resolver=fx_classes, in_process=True)
    assert r.signal("int.x")[0] == 1.5


def test_start_values_for_an_algorithm_apply_to_its_runs_only(fx_classes):
    """u = 0.25 (an input's start value) under Jacobi only, over the model's; quadfmu run
    --algorithm jacobi (the algorithm given to the run) chooses them too."""
    _, gs, _ = prepare_system(scenario(), fx_classes, in_process=True)
    assert values(gs, "int") == {"x0": 1.5}
    _, ja, _ = prepare_system(scenario(), fx_classes, in_process=True, algorithm="jacobi")
    assert values(ja, "int") == {"x0": 1.5, "u": 0.25}
    r = run_scenario(scenario(algorithm="jacobi"), resolver=fx_classes, in_process=True)
    x = r.signal("int.x")                   # no connection into u: x grows by h u per step
    assert x[0] == 1.5 and math.isclose(x[-1], 1.5 + 0.5 * 0.25, rel_tol=1e-12)


def test_a_misspelt_start_value_for_the_model_is_an_error_where_it_applies(fx_classes):
    sc = scenario()
    sc.fmus["int"].models["OrchFxIntegrator"] = {"x00": 1.0}
    with pytest.raises(ScenarioError) as e:
        prepare_system(sc, fx_classes, in_process=True)
    assert str(e.value).startswith("t.toml: fmus.int.models.OrchFxIntegrator.parameters.x00: unknown "
                                   "variable 'int.x00'")
    sc = scenario(algorithm="jacobi")
    sc.fmus["int"].algorithms["jacobi"] = {"uu": 1.0}
    with pytest.raises(ScenarioError, match=r"fmus.int.algorithms.jacobi.parameters.uu: unknown variable"):
        prepare_system(sc, fx_classes, in_process=True)


def test_a_model_name_the_resolver_does_not_know_is_an_error(fx_classes):
    sc = scenario()
    sc.fmus["int"].models["OrchFxIntegratr"] = {"x0": 1.0}
    with pytest.raises(ScenarioError) as e:
        prepare_system(sc, fx_classes, in_process=True)
    assert str(e.value).startswith("t.toml: fmus.int.models.OrchFxIntegratr: unknown model 'OrchFxIntegratr' "
                                   "(did you mean 'OrchFxIntegrator'")


def test_an_algorithm_that_does_not_exist_is_refused():
    with pytest.raises(ScenarioError, match=r"fmus.int.algorithms.sequential: 'sequential' is not one of"):
        parse_scenario({"scenario": {"step_size": H, "stop_time": 1.0},
                        "fmus": {"int": {"fmu": "X", "algorithms": {"sequential": {"parameters": {"a": 1}}}}}},
                       file="t.toml")


def test_an_agree_entry_for_a_model_applies_where_its_fmus_are_those_models(fx_classes):
    agree = [{"variables": ["src.amp", "int.x0"], "models": {"int": "OrchFxIntegrator"}}]
    _, system, _ = prepare_system(scenario(agree=agree), fx_classes, in_process=True)
    assert system.notes == ["src.amp = 2 and int.x0 = 1.5 differ (agree[0])"]
    _, system, _ = prepare_system(scenario("OrchFxGain", agree=agree), fx_classes, in_process=True)
    assert system.notes == []            # the gain has no x0: not asked
    with pytest.raises(ScenarioError, match=r"agree\[0\].variables\[1\]: unknown variable 'int.x0'"):
        prepare_system(scenario("OrchFxGain", agree=[{"variables": ["src.amp", "int.x0"]}]), fx_classes,
                       in_process=True)


def _metric_scenario(model, signal="int.x"):
    metrics = {"final_x": {"kind": "final", "signals": [signal], "models": {"int": "OrchFxIntegrator"}},
               "final_t": {"kind": "final", "signals": ["src.t"]}}
    criteria = [{"name": "x stays below 10", "metric": "final_x", "op": "<", "limit": 10.0},
                {"name": "t reaches the end", "metric": "final_t", "op": ">=", "limit": 0.5 - 1e-9}]
    claims = [{"name": "x as published", "metric": "final_x", "paper": 1.0, "rtol": 10.0}]
    return scenario(model, metrics=metrics, criteria=criteria, claims=claims)


def test_a_metric_for_a_model_another_model_lacks_the_signals_of_is_n_a_with_a_note(fx_classes):
    """In the gain's place the metric on int.x is n/a (NaN, with a note naming the signal and the
    model it was written for); its criterion and claim are n/a, and the run passes on the others.
    A model that has the signal (OrchFxLag) is evaluated."""
    r = run_scenario(_metric_scenario("OrchFxGain"), resolver=fx_classes, in_process=True)
    assert r.status == "completed" and r.passed
    m = r.metrics["final_x"]
    note = "n/a: int.x not in the system (written for int = OrchFxIntegrator; int is OrchFxGain)"
    assert m.na == note and math.isnan(m.components[0])
    x_crit, t_crit = r.criteria
    assert x_crit.na == note and x_crit.passed and t_crit.na == "" and t_crit.passed
    assert r.claims[0].verdict == "n/a" and r.claims[0].na == note
    from quadfmu.orchestrator.outputs import format_summary, run_dict
    summary = format_summary(_metric_scenario("OrchFxGain"), r)
    assert f"x stays below 10            n/a  < 10           {note}" in summary
    d = run_dict(_metric_scenario("OrchFxGain"), r)
    assert d["final_x"] is None and d["notes"]["final_x"] == [note] and d["criteria"][0]["na"] == note
    lag = run_scenario(_metric_scenario("OrchFxLag"), resolver=fx_classes, in_process=True)
    assert lag.metrics["final_x"].na == "" and math.isfinite(lag.metrics["final_x"].value)


def test_a_metric_for_a_model_is_checked_where_the_fmu_is_that_model(fx_classes):
    """A misspelt signal of the model the metric was written for is an error, not n/a."""
    with pytest.raises(ScenarioError, match=r"metrics.final_x: unknown variable 'int.xx'"):
        prepare_system(_metric_scenario("OrchFxIntegrator", "int.xx"), fx_classes, in_process=True)


def test_models_must_name_fmus_of_the_scenario():
    with pytest.raises(ScenarioError, match=r"metrics.m.models.plant: unknown FMU 'plant'"):
        parse_scenario({"scenario": {"step_size": H, "stop_time": 1.0}, "fmus": {"int": {"fmu": "X"}},
                        "metrics": {"m": {"kind": "max", "signals": ["int.x"], "models": {"plant": "P"}}}},
                       file="t.toml")


def test_a_slot_is_carried_for_the_application(fx_classes):
    sc = scenario()
    assert sc.fmus["int"].slot == "integrator" and sc.fmus["src"].slot is None
    with pytest.raises(ScenarioError, match=r"fmus.int.slot: expected a string"):
        parse_scenario({"scenario": {"step_size": H, "stop_time": 1.0}, "fmus": {"int": {"fmu": "X", "slot": 3}}},
                       file="t.toml")


def test_a_value_of_the_fmus_parameters_wins_over_its_models_and_the_algorithms_over_both(fx_classes):
    """What a scenario that extends another, a sweep or Scenario.set gives the FMU (its parameters)
    overrides the values for its model; the algorithm's override both."""
    sc = scenario(algorithm="jacobi")
    sc.fmus["int"].parameters.update({"x0": 7.0, "u": 0.5})
    _, gs, _ = prepare_system(sc, fx_classes, in_process=True, algorithm="gauss-seidel")
    assert values(gs, "int") == {"x0": 7.0, "u": 0.5}
    _, ja, _ = prepare_system(sc, fx_classes, in_process=True, algorithm="jacobi")
    assert values(ja, "int") == {"x0": 7.0, "u": 0.25}
