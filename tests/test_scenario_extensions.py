"""Generic scenario features: metric kinds change, ratio and slope and reduce = "angle"
(closed-form answers on synthetic signals), [[agree]] notes, files = {...} paths, and FMU
warnings in the run summary."""
from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest

from quadfmu.fmus.build import slave_classes
from quadfmu import cli
from quadfmu.orchestrator import ScenarioError, read_scenario, parse_scenario, prepare_system, run_scenario
from quadfmu.orchestrator.metrics import compute_metric
from quadfmu.orchestrator.outputs import format_summary
from quadfmu.orchestrator.schema import MetricSpec

SCENARIOS = Path(__file__).resolve().parent.parent / "scenarios"
H = 0.001
T = np.arange(0, 10001) * H          # 0 .. 10 s


def compute(kind, sigs, signals, **kw):
    spec = MetricSpec(name="m", kind=kind, signals=list(signals), **kw)
    return compute_metric(spec, T, lambda n: sigs[n], 0.0, 10.0, H)


# ---------------------------------------------------------------- metric kinds
def test_change_and_ratio_compare_the_window_ends():
    y = np.exp(-T / 4.0) + 0.2
    v = compute("change", {"y": y}, ["y"], window=(2.0, 6.0)).value
    assert v == pytest.approx(math.exp(-1.5) - math.exp(-0.5), rel=1e-12)
    r = compute("ratio", {"y": y}, ["y"], window=(2.0, None)).value
    assert r == pytest.approx((math.exp(-2.5) + 0.2) / (math.exp(-0.5) + 0.2), rel=1e-12)
    z = compute("ratio", {"y": y - y[0]}, ["y"])
    assert math.isnan(z.value) and "is zero" in z.notes[0]


@pytest.mark.parametrize("rate", [-1.7, 0.3, 12.0])
def test_slope_of_an_unwrapped_angle_is_the_angular_rate(rate):
    """A point on a circle turning at ``rate``: the angle atan2(y, x), unwrapped along the
    window, grows linearly, and its least-squares slope is the rate (the angle wraps many
    times at 12 rad/s)."""
    th = 0.4 + rate * T
    sigs = {"x": 2.0 * np.cos(th) + 1.0, "y": 2.0 * np.sin(th) - 3.0}
    m = compute("slope", sigs, ["x", "y"], minus=[1.0, -3.0], reduce="angle", window=(1.0, 9.0))
    assert m.value == pytest.approx(rate, rel=1e-9)
    c = compute("change", sigs, ["x", "y"], minus=[1.0, -3.0], reduce="angle")
    assert c.value == pytest.approx(rate * 10.0, rel=1e-9)
    # slope of a line with noise of zero mean is its slope
    assert compute("slope", {"y": 3.0 - 0.25 * T}, ["y"]).value == pytest.approx(-0.25, rel=1e-12)


def test_new_kinds_and_reduce_are_validated():
    base = {"scenario": {"step_size": 0.1, "stop_time": 1.0}, "fmus": {"a": {"fmu": "A"}}}
    for m, msg in (({"kind": "slope", "signals": ["a.x", "a.y", "a.z"], "reduce": "angle"},
                    "\"angle\" needs two signals"),
                   ({"kind": "slopes", "signals": ["a.x"]}, "is not one of")):
        with pytest.raises(ScenarioError, match=msg):
            parse_scenario({**base, "metrics": {"m": m}})
    sc = parse_scenario({**base, "metrics": {"m": {"kind": "ratio", "signals": ["a.x"],
                                                   "window": [0.5, "end"]}}})
    assert sc.metrics["m"].kind == "ratio"


# ---------------------------------------------------------------------- [[agree]]
def _lemniscate_with(plant=None, controller=None, agree=None):
    sc = read_scenario(SCENARIOS / "lemniscate.toml")
    fmus = dict(sc.fmus)
    for name, extra in (("plant", plant), ("controller", controller)):
        if extra:
            fmus[name] = dataclasses.replace(fmus[name], parameters={**fmus[name].parameters, **extra})
    return dataclasses.replace(sc, fmus=fmus, agree=sc.agree if agree is None else agree)


def test_agree_notes_name_the_values_that_differ():
    sc = _lemniscate_with(plant={"m": 0.6})
    _, system, _ = prepare_system(sc, slave_classes(), True)
    assert system.notes == ["plant.m = 0.6 and controller.m = 0.55 differ (agree[0]): the "
                            "controller assumes another mass than the plant has"]
    _, system, _ = prepare_system(_lemniscate_with(), slave_classes(), True)
    assert system.notes == []


def test_agree_takes_the_start_value_of_a_parameter_the_scenario_does_not_set():
    sc = _lemniscate_with(controller={"g": 9.80665})
    sc.fmus["controller"] = dataclasses.replace(
        sc.fmus["controller"], parameters={k: v for k, v in sc.fmus["controller"].parameters.items()
                                           if k != "J_zz"})
    sc.fmus["plant"] = dataclasses.replace(sc.fmus["plant"], parameters={**sc.fmus["plant"].parameters,
                                                                         "J_zz": 6e-3})
    _, system, _ = prepare_system(sc, slave_classes(), True)
    assert system.notes[0].startswith("plant.g = 9.81 and controller.g = 9.80665 differ")
    # controller.J_zz is not in the scenario: its start value 5.3e-3 from the model description
    assert system.notes[1].startswith("plant.J_zz = 0.006 and controller.J_zz = 0.0053 differ (agree[4])")


def test_agree_tolerance():
    from quadfmu.orchestrator.schema import AgreeSpec
    sc = _lemniscate_with(plant={"m": 0.55 * (1 + 1e-7)},
                          agree=[AgreeSpec(0, ["plant.m", "controller.m"], "", 1e-6)])
    assert prepare_system(sc, slave_classes(), True)[1].notes == []


@pytest.mark.parametrize("agree, msg", [
    ({"variables": ["a.m"]}, r"agree\[0\]\.variables: needs two or more"),
    ({"variables": ["a.m", "b.m"]}, r"agree\[0\]\.variables\[1\]: unknown FMU 'b'"),
    ({"variables": ["a.m", "a.n"], "rtol": -1}, r"agree\[0\]\.rtol: must be >= 0"),
    ({"variables": ["a.m", "a.n"], "why": "x"}, r"agree\[0\]\.why: unknown key"),
])
def test_agree_entries_are_validated(agree, msg):
    with pytest.raises(ScenarioError, match=msg):
        parse_scenario({"scenario": {"step_size": 0.1, "stop_time": 1.0},
                        "fmus": {"a": {"fmu": "A"}}, "agree": [agree]})


def test_a_mass_mismatch_prints_one_note_and_does_not_change_the_exit_code(tmp_path, capsys):
    path = tmp_path / "mismatch.toml"
    path.write_text(f"extends = {str(SCENARIOS / 'armed-yaw-200.toml')!r}\n"
                    "[fmus.controller]\nparameters = { m = 0.5502 }\n")
    code = cli.main(["run", str(path), "--in-process", "--out", str(tmp_path / "o"), "--no-plots"])
    out = capsys.readouterr().out
    assert code == 0                           # 0.2 g of model error: every criterion passes
    notes = [x for x in out.splitlines() if "note:" in x]
    assert notes == ["  note: plant.m = 0.55 and controller.m = 0.5502 differ (agree[0]): the "
                     "controller assumes another mass than the plant has"]
    import json
    doc = json.loads((tmp_path / "o" / "metrics.json").read_text())
    assert doc["scenario_notes"] == [notes[0].strip()[len("note: "):]]


# ------------------------------------------------------------------------ files
def test_files_are_relative_to_the_scenario_file_and_passed_as_absolute_paths(tmp_path):
    base = {"scenario": {"step_size": 0.1, "stop_time": 1.0},
            "fmus": {"a": {"fmu": "A", "files": {"table": "data/t.csv", "abs": "/x/y.csv"}}},
            "variants": {"v": {"fmus": {"a": {"files": {"table": "other.csv"}}}}}}
    sc = parse_scenario(base, file="s.toml", base_dir=tmp_path)
    assert sc.fmus["a"].parameters == {"table": str(tmp_path / "data" / "t.csv"), "abs": "/x/y.csv"}
    assert sc.fmus["a"].files == {"table", "abs"}
    v = sc.fmus_for_variant("v")["a"]
    assert v.parameters["table"] == str(tmp_path / "other.csv") and "table" in v.files
    for bad, msg in (({"table": 3}, "expected a file path"), ({"table": ""}, "expected a file path .a string., got an empty string")):
        with pytest.raises(ScenarioError, match=r"fmus\.a\.files\.table: " + msg):
            parse_scenario({**base, "fmus": {"a": {"fmu": "A", "files": bad}}}, base_dir=tmp_path)
    with pytest.raises(ScenarioError, match="also given under parameters"):
        parse_scenario({**base, "fmus": {"a": {"fmu": "A", "files": {"t": "x"}, "parameters": {"t": "y"}}}})


def test_a_file_value_given_to_a_non_string_variable_names_the_files_key(tmp_path):
    sc = read_scenario(SCENARIOS / "table.toml")
    ref = sc.fmus["reference"]
    sc.fmus["reference"] = dataclasses.replace(ref, files=frozenset({"table_file", "radius"}),
                                               parameters={**ref.parameters, "radius": "r.csv"})
    with pytest.raises(ScenarioError, match=r"fmus\.reference\.files\.radius: 'reference\.radius' is Real"):
        prepare_system(sc, slave_classes(), True)


# ----------------------------------------------------------------- FMU warnings
def test_the_summary_lists_each_fmu_warning_once():
    from quadfmu.orchestrator.results import LogEntry

    class R:
        status, steps, sim_s, algorithm, wall_s, message, criteria, metrics, passed = (
            "completed", 10, 0.1, "gauss-seidel", 0.0, "", [], {}, True)
        notes = ["x and y differ"]
        logs = {"plant": [LogEntry(1, "w", "plant: clipped at t = 1"), LogEntry(0, "", "info"),
                          LogEntry(1, "w", "plant: clipped at t = 1")] +
                         [LogEntry(1, "w", f"plant: other {i}") for i in range(7)]}
    sc = read_scenario(SCENARIOS / "armed-yaw-200.toml")
    lines = format_summary(sc, R()).splitlines()
    assert lines[1] == "  note: x and y differ"
    warnings = [x for x in lines if "warning:" in x]
    assert warnings[0] == "  warning: plant: clipped at t = 1"
    assert len(warnings) == 6 and warnings[-1] == "  warning: plant: (3 more in metrics.json)"
