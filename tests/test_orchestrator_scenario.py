"""Scenario parsing and validation, and the command line's handling of bad input."""
from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest


from quadfmu.orchestrator import ScenarioError, read_scenario, parse_scenario

BASE = {
    "scenario": {"name": "x", "step_size": 0.01, "stop_time": 1.0},
    "fmus": {"a": {"fmu": "A"}, "b": {"fmu": "B"}},
}


def parse(**changes):
    data = json.loads(json.dumps(BASE))
    for key, value in changes.items():
        data[key] = value
    return parse_scenario(data, file="scenarios/x.toml")


def error_of(**changes) -> str:
    with pytest.raises(ScenarioError) as e:
        parse(**changes)
    msg = str(e.value)
    assert "\n" not in msg
    return msg


def test_a_minimal_scenario_parses_with_defaults():
    sc = parse()
    assert sc.name == "x" and sc.start_time == 0.0 and sc.algorithm == "gauss-seidel"
    assert sc.n_steps == 100 and list(sc.fmus) == ["a", "b"]


@pytest.mark.parametrize("changes, expected", [
    ({"scenario": {"step_size": 0.0, "stop_time": 1.0}},
     "scenarios/x.toml: scenario.step_size: must be > 0, got 0"),
    ({"scenario": {"step_size": -0.1, "stop_time": 1.0}},
     "scenarios/x.toml: scenario.step_size: must be > 0, got -0.1"),
    ({"scenario": {"step_size": "0.01", "stop_time": 1.0}},
     "scenarios/x.toml: scenario.step_size: expected a number, got a string"),
    ({"scenario": {"step_size": 0.01, "stop_time": 0.0}},
     "scenarios/x.toml: scenario.stop_time: must be > 0, got 0"),
    ({"scenario": {"step_size": 0.01, "stop_time": 1.0, "start_time": 2.0}},
     "scenarios/x.toml: scenario.stop_time: must be greater than start_time (2), got 1"),
    ({"scenario": {"step_size": 0.3, "stop_time": 1.0}},
     "scenarios/x.toml: scenario.stop_time: stop_time - start_time (1) is not a whole number of steps"),
    ({"scenario": {"step_size": 0.01, "stop_time": 1.0, "algoritm": "jacobi"}},
     "scenarios/x.toml: scenario.algoritm: unknown key (did you mean 'algorithm'?)"),
    ({"scenario": {"step_size": 0.01, "stop_time": 1.0, "algorithm": "euler"}},
     "scenarios/x.toml: scenario.algorithm: 'euler' is not one of 'gauss-seidel', 'jacobi'"),
    ({"conections": []}, "scenarios/x.toml: conections: unknown key (did you mean 'connections'?)"),
    ({"connections": [{"from": "a.y", "to": "c.u"}]},
     "scenarios/x.toml: connections[0].to: unknown FMU 'c' (known: a, b)"),
    ({"connections": [{"from": "a.y", "to": "b"}]},
     "scenarios/x.toml: connections[0].to: expected 'fmu.variable', got 'b'"),
    ({"connections": [{"from": "a.y"}]}, "scenarios/x.toml: connections[0].to: required key is missing"),
    ({"connections": [{"from": "a.y", "to": "b.u", "gain": 2}]},
     "scenarios/x.toml: connections[0].gain: unknown key"),
    ({"events": [{"time": 1.5, "set": {"a.k": 1}}]},
     "scenarios/x.toml: events[0].time: 1.5 s is outside the run [0, 1] s"),
    ({"events": [{"time": 0.5, "set": {"c.k": 1}}]},
     "scenarios/x.toml: events[0].set.c.k: unknown FMU 'c'"),
    ({"events": [{"time": 0.5, "set": {"a.k": [1, 2]}}]},
     "scenarios/x.toml: events[0].set.a.k: expected a number, boolean or string, got an array"),
    ({"metrics": {"m": {"kind": "median", "signals": ["a.y"]}}},
     "scenarios/x.toml: metrics.m.kind: 'median' is not one of 'rmse'"),
    ({"metrics": {"m": {"kind": "settle_time", "signals": ["a.y"]}}},
     "scenarios/x.toml: metrics.m.threshold: required key is missing"),
    ({"metrics": {"m": {"kind": "rmse", "signals": ["a.y"], "window": [0.5, 0.2]}}},
     "scenarios/x.toml: metrics.m.window: the window end (0.2) must be after its start (0.5)"),
    ({"metrics": {"m": {"kind": "rmse", "signals": ["a.y", "a.z"], "minus": ["b.y"]}}},
     "scenarios/x.toml: metrics.m.minus: has 1 entries for 2 signals"),
    ({"metrics": {"passed": {"kind": "rmse", "signals": ["a.y"]}}},
     "scenarios/x.toml: metrics.passed: 'passed' is a reserved key"),
    ({"criteria": [{"metric": "nope", "op": "<=", "limit": 1}]},
     "scenarios/x.toml: criteria[0].metric: unknown metric 'nope'"),
    ({"metrics": {"m": {"kind": "rmse", "signals": ["a.y"]}},
      "criteria": [{"metric": "m", "op": "=<", "limit": 1}]},
     "scenarios/x.toml: criteria[0].op: '=<' is not one of '<=', '<', '>=', '>'"),
    ({"metrics": {"m": {"kind": "rmse", "signals": ["a.y"]}},
      "criteria": [{"metric": "m", "op": "<=", "limit": "small"}]},
     "scenarios/x.toml: criteria[0].limit: expected a number, got a string"),
    ({"plots": [{"file": "p.svg", "signals": ["a.y"]}]},
     "scenarios/x.toml: plots[0].file: must end with .png"),
    ({"plots": [{"file": "p.png", "kind": "xy", "signals": ["a.y"]}]},
     "scenarios/x.toml: plots[0].signals: a 'xy' plot needs 2 signals, got 1"),
    ({"variants": {"v": {"fmus": {"c": {"fmu": "C"}}}}},
     "scenarios/x.toml: variants.v.fmus.c: unknown FMU 'c'"),
    ({"comparisons": [{"metric": "m", "variant": "v", "op": "<", "against": ["w"]}]},
     "scenarios/x.toml: comparisons[0]: comparisons need [variants]"),
    ({"metrics": {"m": {"kind": "rmse", "signals": ["a.y"]}},
      "criteria": [{"name": "c", "metric": "m", "op": "<=", "limit": 1},
                   {"name": "c", "metric": "m", "op": "<", "limit": 2}]},
     "scenarios/x.toml: criteria[1].name: criterion name 'c' is used twice"),
    ({"plots": [{"file": "p.png", "signals": ["a.y"]}, {"file": "p.png", "signals": ["b.y"]}]},
     "scenarios/x.toml: plots[1].file: plot file 'p.png' is used twice"),
    ({"record": {"signals": ["a"]}},
     "scenarios/x.toml: record.signals[0]: expected a signal 'fmu.variable', got 'a'"),
    ({"abort": {"signals": ["a.y"], "max_abs": -1}},
     "scenarios/x.toml: abort.max_abs: must be > 0, got -1"),
])
def test_schema_errors_name_file_and_key(changes, expected):
    assert error_of(**changes).startswith(expected)


def test_fmus_table_is_required_and_keys_are_checked():
    data = {"scenario": {"step_size": 0.01, "stop_time": 1.0}}
    with pytest.raises(ScenarioError, match="x.toml: fmus: required key is missing"):
        parse_scenario(data, file="x.toml")
    data["fmus"] = {"a": {"fmu": "A", "params": {}}}
    with pytest.raises(ScenarioError, match=r"fmus\.a\.params: unknown key \(did you mean 'parameters'\?\)"):
        parse_scenario(data, file="x.toml")


def test_dotted_keys_flatten_to_variable_names():
    sc = parse(fmus={"a": {"fmu": "A", "parameters": {"body": {"m": 1.5}, "ctrl.kp": 2}}},
               events=[{"time": 0.5, "set": {"a": {"mode": 1}, "a.on": True}}])
    assert sc.fmus["a"].parameters == {"body.m": 1.5, "ctrl.kp": 2}
    assert sc.events[0].sets == [("a", "mode", 1), ("a", "on", True)]


def test_variants_override_fmus_and_parameters():
    sc = parse(fmus={"a": {"fmu": "A", "parameters": {"k": 1, "j": 2}}, "b": {"fmu": "B"}},
               variants={"v": {"fmus": {"a": {"parameters": {"k": 5}}}},
                         "w": {"label": "W!", "fmus": {"b": {"fmu": "other.fmu"}}}})
    v = sc.fmus_for_variant("v")
    assert v["a"].parameters == {"k": 5, "j": 2} and v["a"].fmu == "A"
    w = sc.fmus_for_variant("w")
    assert w["b"].fmu == "other.fmu" and w["b"].is_path and sc.variants["w"].label == "W!"


def test_toml_syntax_error_reports_line_and_column(tmp_path):
    p = tmp_path / "bad.toml"
    p.write_text("[scenario]\nstep_size = 0.01\nstop_time = = 3\n")
    with pytest.raises(ScenarioError) as e:
        read_scenario(p)
    assert str(e.value).startswith(f"{p}: TOML syntax error: ")
    assert "line 3" in str(e.value) and "column" in str(e.value)


def test_missing_scenario_file(tmp_path):
    with pytest.raises(ScenarioError, match="nope.toml: file not found"):
        read_scenario(tmp_path / "nope.toml")


# --------------------------------------------------------------------------- CLI bad input


def run_cli(*args, cwd):
    env = dict(os.environ)
    return subprocess.run([sys.executable, "-m", "quadfmu", *args], cwd=cwd,
                          capture_output=True, text=True, env=env, timeout=120)


def write(tmp_path, body: str, name="s.toml") -> Path:
    p = tmp_path / name
    p.write_text(textwrap.dedent(body))
    return p


GOOD = """\
[scenario]
name = "chain"
step_size = 0.01
stop_time = 0.5

[fmus.src]
fmu = "{src}"

[fmus.g]
fmu = "{gain}"
parameters = {{ k = 2.0 }}

[[connections]]
from = "src.y"
to = "g.u"
"""


@pytest.mark.parametrize("edit, expected", [
    (lambda s: s.replace("stop_time = 0.5", "stop_time = = 0.5"), "s.toml: TOML syntax error: "),
    (lambda s: s.replace('to = "g.u"', 'to = "h.u"'), "s.toml: connections[0].to: unknown FMU 'h' (known: src, g)"),
    (lambda s: s.replace('to = "g.u"', 'to = "g.uu"'),
     "s.toml: connections[0].to: unknown variable 'g.uu' (did you mean 'u'?)"),
    (lambda s: s.replace("k = 2.0", 'k = "two"'),
     "s.toml: fmus.g.parameters.k: 'g.k' is Real: expected a number, got a string"),
    (lambda s: s.replace("step_size = 0.01", "step_size = 0"), "s.toml: scenario.step_size: must be > 0, got 0"),
    (lambda s: s.replace("step_size = 0.01", "step_size = -0.01"), "s.toml: scenario.step_size: must be > 0"),
    (lambda s: s.replace("{gain}", "missing.fmu"), "s.toml: fmus.g.fmu: FMU file not found: "),
    (lambda s: s.replace("{gain}", "OrchFxGain"), "s.toml: fmus.g.fmu: unknown FMU model 'OrchFxGain' (known models: "),
])
def test_cli_bad_input_gives_exit_code_2_and_one_line(tmp_path, fx_fmus, edit, expected):
    text = edit(GOOD)
    text = text.replace("{src}", str(fx_fmus["OrchFxSource"])).replace("{gain}", str(fx_fmus["OrchFxGain"]))
    text = text.replace("{{", "{").replace("}}", "}")
    write(tmp_path, text)
    (tmp_path / "fmudir").mkdir()
    r = run_cli("run", "s.toml", "--out", "o", "--fmu-dir", "fmudir", cwd=tmp_path)
    assert r.returncode == 2, r.stderr
    assert "Traceback" not in r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(expected), r.stderr


def test_cli_missing_scenario_file(tmp_path):
    r = run_cli("run", "nope.toml", cwd=tmp_path)
    assert r.returncode == 2 and r.stderr.strip() == "nope.toml: file not found"


def test_cli_algebraic_loop_is_bad_input(tmp_path, fx_fmus):
    g = fx_fmus["OrchFxGain"]
    write(tmp_path, f"""\
        [scenario]
        step_size = 0.01
        stop_time = 0.1
        [fmus.a]
        fmu = "{g}"
        [fmus.b]
        fmu = "{g}"
        [[connections]]
        from = "a.y"
        to = "b.u"
        [[connections]]
        from = "b.y"
        to = "a.u"
        """)
    r = run_cli("run", "s.toml", "--out", "o", cwd=tmp_path)
    assert r.returncode == 2
    assert r.stderr.strip().startswith("s.toml: connections: algebraic loop a -> b -> a cannot be ordered")
    r = run_cli("run", "s.toml", "--out", "o", "--algorithm", "jacobi", cwd=tmp_path)
    assert r.returncode == 0, r.stderr


def test_cli_fmu_refusing_its_parameter_is_bad_input(tmp_path, fx_fmus):
    write(tmp_path, f"""\
        [scenario]
        step_size = 0.01
        stop_time = 0.1
        [fmus.p]
        fmu = "{fx_fmus['OrchFxPicky']}"
        parameters = {{ limit = -2.0 }}
        """)
    r = run_cli("run", "s.toml", "--out", "o", cwd=tmp_path)
    assert r.returncode == 2 and "Traceback" not in r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1
    assert lines[0].startswith("s.toml: fmus.p: p: fmi2ExitInitializationMode returned fmi2Fatal: ")
    assert lines[0].endswith("invalid parameter 'limit': must be > 0, got -2.0")
    assert (tmp_path / "o" / "metrics.json").is_file()


def test_a_value_metric_holds_the_given_numbers_and_nothing_else():
    sc = parse(metrics={"table2": {"kind": "value", "values": [0.0373, 0.058, 0.0189]}})
    from quadfmu.orchestrator.metrics import compute_metric
    import numpy as np
    m = compute_metric(sc.metrics["table2"], np.array([0.0, 0.5, 1.0]), lambda n: None, 0.0, 1.0, 0.01)
    assert m.value == [0.0373, 0.058, 0.0189] and m.vector and sc.metrics["table2"].signals == []
    assert error_of(metrics={"t": {"kind": "value"}}) == \
        "scenarios/x.toml: metrics.t.values: required key is missing"
    assert error_of(metrics={"t": {"kind": "value", "values": [1.0, "a.x"]}}) == \
        "scenarios/x.toml: metrics.t.values[1]: expected a number, got a string"
    assert "metrics.t.signals: unknown key" in error_of(
        metrics={"t": {"kind": "value", "values": [1.0], "signals": ["a.x"]}})
