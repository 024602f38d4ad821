"""Scenario composition: a file that ``extends`` another reads as the base with the file's
keys merged over it, and every way of getting it wrong is one line naming file and key."""
from __future__ import annotations

import textwrap
from pathlib import Path

import pytest

from quadfmu.orchestrator import ScenarioError, read_scenario
from quadfmu.orchestrator.reader import read_scenario_data

SCENARIOS = Path(__file__).resolve().parents[1] / "scenarios"

BASE = """
[scenario]
name = "base"
description = "the base"
step_size = 0.01
stop_time = 1.0

[fmus.a]
fmu = "sub/A.fmu"
parameters = { x = 1.0, y = 2.0 }

[fmus.b]
fmu = "B"
files = { table = "data.csv" }

[[connections]]
from = "a.y"
to = "b.u"

[metrics.m1]
kind = "max"
signals = ["a.y"]

[metrics.m2]
kind = "min"
signals = ["a.y"]

[[criteria]]
name = "first"
metric = "m1"
op = "<="
limit = 1.0

[[criteria]]
name = "second"
metric = "m2"
op = ">="
limit = 0.0

[[plots]]
file = "p.png"
title = "P"
kind = "time"
signals = ["a.y"]
"""


def write(folder: Path, name: str, text: str) -> Path:
    p = folder / name
    p.parent.mkdir(parents=True, exist_ok=True)
    p.write_text(textwrap.dedent(text))
    return p


@pytest.fixture
def base(tmp_path):
    write(tmp_path, "base/common.toml", BASE)
    return tmp_path


def child(folder: Path, text: str) -> Path:
    return write(folder, "child.toml", 'extends = "base/common.toml"\n' + textwrap.dedent(text))


def test_a_child_that_only_names_itself_is_its_base(base):
    data = read_scenario_data(child(base, '[scenario]\nname = "c"\n'))
    assert data["scenario"] == {"name": "c", "description": "the base", "step_size": 0.01, "stop_time": 1.0}
    assert [c["name"] for c in data["criteria"]] == ["first", "second"]
    assert data["connections"] == [{"from": "a.y", "to": "b.u"}]


def test_the_base_name_is_not_inherited(base):
    sc = read_scenario(child(base, "[scenario]\nstop_time = 2.0\n"))
    assert sc.name == "child" and sc.stop_time == 2.0


def test_tables_merge_key_by_key_and_remove_deletes(base):
    data = read_scenario_data(child(base, """
        [fmus.a]
        parameters = { y = 5.0, z = 3.0 }
        [metrics]
        m2 = { remove = true }
    """))
    assert data["fmus"]["a"]["parameters"] == {"x": 1.0, "y": 5.0, "z": 3.0}
    assert set(data["metrics"]) == {"m1"}


def test_keyed_arrays_change_replace_remove_and_append(base):
    data = read_scenario_data(child(base, """
        [[criteria]]
        name = "first"
        limit = 2.0
        [[criteria]]
        replace = "second"
        name = "second, stricter"
        metric = "m1"
        op = "<="
        limit = 0.5
        [[criteria]]
        name = "third"
        metric = "m1"
        op = ">="
        limit = -1.0
        [[plots]]
        file = "p.png"
        remove = true
    """))
    assert data["criteria"] == [
        {"name": "first", "metric": "m1", "op": "<=", "limit": 2.0},
        {"name": "second, stricter", "metric": "m1", "op": "<=", "limit": 0.5},
        {"name": "third", "metric": "m1", "op": ">=", "limit": -1.0},
    ]
    assert data["plots"] == []


def test_other_arrays_replace_the_base_whole(base):
    data = read_scenario_data(child(base, '[[connections]]\nfrom = "b.y"\nto = "a.u"\n'))
    assert data["connections"] == [{"from": "b.y", "to": "a.u"}]


def test_relative_paths_stay_relative_to_the_base(base, tmp_path):
    data = read_scenario_data(child(base, ""))
    assert data["fmus"]["a"]["fmu"] == str((tmp_path / "base/sub/A.fmu").resolve())
    assert data["fmus"]["b"]["files"]["table"] == str((tmp_path / "base/data.csv").resolve())
    assert data["fmus"]["b"]["fmu"] == "B"          # a model name is not a path


def test_a_chain_of_bases_merges_in_order(base):
    write(base, "mid.toml", 'extends = "base/common.toml"\n[fmus.a]\nparameters = { x = 10.0 }\n')
    last = write(base, "last.toml", 'extends = "mid.toml"\n[fmus.a]\nparameters = { y = 20.0 }\n')
    assert read_scenario_data(last)["fmus"]["a"]["parameters"] == {"x": 10.0, "y": 20.0}


@pytest.mark.parametrize("text, expected", [
    ('[metrics]\nm9 = { remove = true }\n', "child.toml: metrics.m9: remove: the scenario it extends has no such key"),
    ('[[criteria]]\nname = "nope"\nremove = true\n',
     "child.toml: criteria[0]: remove: the scenario it extends has no criteria entry with name 'nope'"),
    ('[[plots]]\nreplace = "q.png"\nfile = "r.png"\n',
     "child.toml: plots[0].replace: the scenario it extends has no plots entry with file 'q.png'"),
])
def test_remove_or_replace_of_what_the_base_lacks_is_an_error(base, text, expected):
    with pytest.raises(ScenarioError) as e:
        read_scenario_data(child(base, text))
    assert str(e.value).endswith(expected) and "\n" not in str(e.value)


def test_missing_base_and_cycles_name_the_extends_key(tmp_path):
    p = write(tmp_path, "a.toml", 'extends = "missing.toml"\n')
    with pytest.raises(ScenarioError, match=r"a\.toml: extends: 'missing.toml': file not found"):
        read_scenario_data(p)
    write(tmp_path, "x.toml", 'extends = "y.toml"\n')
    y = write(tmp_path, "y.toml", 'extends = "x.toml"\n')
    with pytest.raises(ScenarioError, match=r"extends: .* \(a cycle\)"):
        read_scenario_data(y)
    z = write(tmp_path, "z.toml", "extends = 3\n")
    with pytest.raises(ScenarioError, match=r"z\.toml: extends: expected the file name of a scenario"):
        read_scenario_data(z)


@pytest.mark.parametrize("path", sorted(SCENARIOS.glob("*.toml")), ids=lambda p: p.stem)
def test_every_shipped_scenario_reads_whole(path):
    """Each shipped scenario, with its bases merged in, is a complete scenario on its own."""
    sc = read_scenario(path)
    assert sc.name == path.stem and sc.fmus and sc.connections and sc.criteria


# ------------------------------------------------------------------- tables replaced whole
def test_a_table_with_replace_takes_the_bases_place_whole(tmp_path):
    write(tmp_path, "base.toml", BASE)
    child = write(tmp_path, "child.toml", 'extends = "base.toml"\n[fmus.a]\nreplace = true\nfmu = "C"\n'
                                          'parameters = { z = 3.0 }\n')
    sc = read_scenario(child)
    assert sc.fmus["a"].fmu == "C" and sc.fmus["a"].parameters == {"z": 3.0}
    bad = write(tmp_path, "bad.toml", 'extends = "base.toml"\n[fmus.q]\nreplace = true\nfmu = "C"\n')
    with pytest.raises(ScenarioError, match=r"bad.toml: fmus.q.replace: the scenario it extends has no such key"):
        read_scenario(bad)


# ------------------------------------------------------------------- a variant's own system
SYSTEM = """
[fmus.a]
fmu = "A2"
parameters = { x = 9.0, w = 4.0 }

[fmus.c]
fmu = "C"

[[connections]]
from = "a.y"
to = "c.u"

[[agree]]
variables = ["a.x", "c.x"]
"""


def test_a_variant_flies_the_fmus_connections_and_agreements_of_its_system_file(tmp_path):
    """The FMUs of the variant's system are its own; where the scenario has an FMU of the same
    key, its parameters apply too, over the system's (all of them for the same model; for
    another model they are optional: left out where that model lacks them)."""
    (tmp_path / "base").mkdir()
    write(tmp_path / "base", "other.toml", SYSTEM)
    sc_file = write(tmp_path, "s.toml", BASE + '\n[variants.v]\nsystem = "base/other.toml"\n'
                                               'fmus.c.parameters = { k = 2.0 }\n\n[variants.u]\n')
    sc = read_scenario(sc_file)
    fm = sc.fmus_for_variant("v")
    assert list(fm) == ["a", "c"]
    assert fm["a"].fmu == "A2" and fm["a"].parameters == {"x": 1.0, "w": 4.0, "y": 2.0}
    assert fm["a"].optional == {"y"}                      # the scenario's, for another model
    assert fm["c"].parameters == {"k": 2.0}
    assert [(c.from_fmu, c.from_var, c.to_fmu, c.to_var) for c in sc.connections_for_variant("v")] == \
        [("a", "y", "c", "u")]
    assert [a.variables for a in sc.agree_for_variant("v")] == [["a.x", "c.x"]]
    assert sc.fmus_for_variant("u") == sc.fmus and sc.connections_for_variant("u") == sc.connections


@pytest.mark.parametrize("variant, msg", [
    ('system = "nope.toml"', r"variants.v.system: 'nope.toml': file not found"),
    ('system = "base/other.toml"\nfmus.b.fmu = "X"', r"variants.v.fmus.b: unknown FMU 'b' .*its system base/other.toml"),
    ('system = 3', r"variants.v.system: expected a string"),
])
def test_a_variants_system_is_checked(tmp_path, variant, msg):
    (tmp_path / "base").mkdir()
    write(tmp_path / "base", "other.toml", SYSTEM)
    sc_file = write(tmp_path, "s.toml", BASE + f"\n[variants.v]\n{variant}\n")
    with pytest.raises(ScenarioError, match=msg):
        read_scenario(sc_file)


def test_the_shipped_baselines_fly_the_split_system_with_the_scenarios_settings():
    """step-2-2-2's baselines: the position law under the key the metrics read, our attitude
    controller after it, the scenario's reference and plant, and the law settings that the
    baseline has (use_integral = false, as for ours)."""
    sc = read_scenario(SCENARIOS / "step-2-2-2.toml")
    ours, nested = sc.fmus_for_variant("ours"), sc.fmus_for_variant("nested")
    assert ours["controller"].fmu == "QuadController" and "attitude" not in ours
    assert nested["controller"].fmu == "QuadPositionNested" and nested["attitude"].fmu == "QuadAttitudeController"
    assert nested["reference"].parameters["p1_x"] == -2.0
    assert nested["controller"].parameters["use_integral"] is False
    # QuadController's own values stay with that model: the baseline is not given them
    assert "J_xx" not in nested["controller"].parameters and nested["controller"].models["QuadController"]["J_xx"] == 2.2e-3
    assert nested["controller"].parameters_for("QuadPositionNested", None).get("J_xx") is None
    assert nested["plant"].parameters_for("QuadPlant", None)["ground"][0] is False
