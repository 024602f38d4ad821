"""Outputs (CSV, metrics.json, plots), variant comparisons and the CLI commands."""
from __future__ import annotations

import csv
import json
import re
import subprocess
import sys
import textwrap
import types
from pathlib import Path

import numpy as np
import pytest


from quadfmu import cli
from quadfmu.orchestrator import load_scenario, run_scenario

PNG = b"\x89PNG\r\n\x1a\n"


SCENARIO = """\
[scenario]
name = "chain"
description = "source, gain and integrator"
step_size = 0.01
stop_time = 2.0

[fmus.src]
fmu = "OrchFxSource"
parameters = {{ amp = 1.0, omega = 3.0, offset = 1.0 }}

[fmus.g]
fmu = "OrchFxGain"
parameters = {{ k = 1.0 }}

[fmus.int]
fmu = "OrchFxIntegrator"

[[connections]]
from = "src.y"
to = "g.u"

[[connections]]
from = "g.y"
to = "int.u"

[record]
signals = ["int.x", "src.t"]

[metrics.final_x]
kind = "final"
signals = ["int.x"]

[metrics.err]
kind = "rmse"
signals = ["src.y", "g.y"]
minus = [1.0, "src.y"]

[metrics.y_settle]
kind = "settle_time"
signals = ["src.y"]
threshold = 0.01

[[criteria]]
name = "x_small"
metric = "final_x"
op = "<="
limit = {limit}

[[plots]]
file = "signals.png"
title = "Signals"
signals = ["src.y", "g.y"]
overlay = ["src.t", "src.t"]
hline = [2.0, "src.t"]
ylabel = "value"

[[plots]]
file = "plane/xy.png"
kind = "xy"
signals = ["src.y", "int.x"]

[[plots]]
file = "path3d.png"
kind = "xyz"
signals = ["src.t", "src.y", "int.x"]
{extra}
"""

VARIANTS = """
[variants.strong]
label = "k = 2"
fmus.g.parameters = { k = 2.0 }

[variants.weak]
fmus.g.parameters = { k = 0.5 }

[[comparisons]]
name = "strong integrates more"
metric = "final_x"
variant = "strong"
op = ">"
against = ["weak"]

[summary]
metrics = ["final_x"]
"""


def write(tmp_path, limit=100.0, extra="", name="chain.toml"):
    p = tmp_path / name
    p.write_text(SCENARIO.format(limit=limit, extra=extra).replace("{{", "{").replace("}}", "}"))
    return p


def test_single_run_outputs(tmp_path, fx_fmus):
    path = write(tmp_path)
    out = tmp_path / "out"
    r = run_scenario(path, resolver=fx_fmus, out_dir=out)
    assert r.status == "completed" and r.passed
    with open(out / "timeseries.csv") as f:
        rows = list(csv.reader(f))
    assert rows[0][0] == "time" and set(rows[0][1:]) == set(r.names)
    assert {"src.y", "g.y", "int.x", "src.t"} <= set(r.names)
    assert len(rows) == 1 + 201
    data = np.array(rows[1:], dtype=float)
    assert np.array_equal(data[:, 0], r.time) and np.array_equal(data[:, 1:], r.values)  # full precision
    doc = json.loads((out / "metrics.json").read_text())
    for key in ("scenario", "passed", "status", "message", "criteria", "wall_s", "sim_s",
                "algorithm", "steps"):
        assert key in doc
    assert doc["scenario"] == "chain" and doc["passed"] is True and doc["steps"] == 200
    assert doc["final_x"] == r.signal("int.x")[-1]
    assert doc["err"] == pytest.approx([r.metrics["err"].value[0], r.metrics["err"].value[1]])
    assert doc["criteria"] == [{"name": "x_small", "metric": "final_x", "value": doc["final_x"],
                                "op": "<=", "limit": 100.0, "passed": True}]
    # never settles: null plus a flag and a note
    assert doc["y_settle"] is None and doc["nonfinite"]["y_settle"] == "+inf"
    assert doc["notes"]["y_settle"]
    for f in ("signals.png", "plane/xy.png", "path3d.png"):
        assert (out / f).read_bytes()[:8] == PNG


def test_failed_criterion_and_summary(tmp_path, fx_fmus, capsys):
    path = write(tmp_path, limit=0.5)
    r = run_scenario(path, resolver=fx_fmus)
    assert r.status == "completed" and not r.passed
    from quadfmu.orchestrator.outputs import format_summary
    text = format_summary(load_scenario(path), r)
    line = next(l for l in text.splitlines() if "x_small" in l)
    assert "<=" in line and line.rstrip().endswith("FAIL")
    assert text.splitlines()[-1] == "FAILED"


def test_variants_are_compared(tmp_path, fx_fmus):
    path = write(tmp_path, extra=VARIANTS)
    out = tmp_path / "out"
    res = run_scenario(path, resolver=fx_fmus, out_dir=out)
    assert set(res.variants) == {"strong", "weak"}
    s, w = res.variants["strong"], res.variants["weak"]
    assert s.metrics["final_x"].value == pytest.approx(4.0 * w.metrics["final_x"].value, rel=1e-12)
    assert res.comparisons[0].passed and res.passed
    doc = json.loads((out / "metrics.json").read_text())
    assert set(doc["variants"]) == {"strong", "weak"} and doc["passed"] is True
    assert doc["variants"]["weak"]["final_x"] == w.metrics["final_x"].value
    assert doc["comparisons"][0]["name"] == "strong integrates more"
    for v in ("strong", "weak"):
        assert (out / v / "timeseries.csv").is_file()
    assert (out / "signals.png").read_bytes()[:8] == PNG
    from quadfmu.orchestrator.outputs import format_summary
    text = format_summary(load_scenario(path), res)
    assert "final_x" in text and "strong integrates more" in text


def test_variant_criteria_subset(tmp_path, fx_fmus):
    extra = VARIANTS + '\n[[criteria]]\nname = "weak only"\nmetric = "final_x"\nop = "<"\nlimit = 1.0\nvariants = ["weak"]\n'
    res = run_scenario(write(tmp_path, extra=extra), resolver=fx_fmus)
    assert [c.name for c in res.variants["strong"].criteria] == ["x_small"]
    assert [c.name for c in res.variants["weak"].criteria] == ["x_small", "weak only"]


# --------------------------------------------------------------------------- CLI


def run_cli(*args, cwd):
    return subprocess.run([sys.executable, "-m", "quadfmu", *args], cwd=cwd,
                          capture_output=True, text=True, timeout=120)


def test_cli_run_exit_codes_and_outputs(tmp_path, fx_fmus):
    fmudir = tmp_path / "fmus"
    fmudir.mkdir()
    for name, p in fx_fmus.items():
        (fmudir / f"{name}.fmu").write_bytes(p.read_bytes())
    write(tmp_path, limit=100.0)
    r = run_cli("run", "chain.toml", "--fmu-dir", "fmus", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert "x_small" in r.stdout and "PASS" in r.stdout
    assert (tmp_path / "out" / "chain" / "metrics.json").is_file()     # default --out
    write(tmp_path, limit=0.1)
    r = run_cli("run", "chain.toml", "--fmu-dir", "fmus", "--out", "o2", "--no-plots", cwd=tmp_path)
    assert r.returncode == 1 and "FAIL" in r.stdout and r.stderr == ""
    assert not (tmp_path / "o2" / "signals.png").exists()


def test_cli_discard_keeps_results_and_exits_1(tmp_path, fx_fmus):
    (tmp_path / "s.toml").write_text(textwrap.dedent(f"""\
        [scenario]
        name = "stops"
        step_size = 0.01
        stop_time = 1.0
        [fmus.src]
        fmu = "{fx_fmus['OrchFxSource']}"
        [fmus.st]
        fmu = "{fx_fmus['OrchFxStopper']}"
        parameters = {{ t_fail = 0.5 }}
        [[connections]]
        from = "src.y"
        to = "st.u"
        """))
    r = run_cli("run", "s.toml", "--out", "o", cwd=tmp_path)
    assert r.returncode == 1
    assert "st: doStep at t=0.5s returned fmi2Discard: cannot step past t=0.5" in r.stdout
    rows = (tmp_path / "o" / "timeseries.csv").read_text().splitlines()
    assert len(rows) == 1 + 51
    doc = json.loads((tmp_path / "o" / "metrics.json").read_text())
    assert doc["status"] == "failed" and doc["sim_s"] == pytest.approx(0.5)
    assert doc["failure"]["fmu"] == "st" and doc["failure"]["status"] == "fmi2Discard"


def test_cli_list(tmp_path, capsys):
    """The engine's list of a folder: one line per scenario with its description, an
    unreadable file said so. `quadfmu list` lists the shipped scenarios, also in a folder that
    has a scenarios/ of its own."""
    from quadfmu import api
    from quadfmu.orchestrator.command import list_command

    d = tmp_path / "scenarios"
    d.mkdir()
    (d / "alpha.toml").write_text('[scenario]\ndescription = "first one"\nstep_size = 0.1\nstop_time = 1\n')
    (d / "beta.toml").write_text("[scenario\n")
    assert list_command(None, d) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[0].split() == ["alpha", "first", "one"]
    assert lines[1].startswith("beta") and "unreadable" in lines[1]
    r = run_cli("list", cwd=tmp_path)
    assert r.returncode == 0
    assert [line.split()[0] for line in r.stdout.splitlines()] == api.scenarios()


def fake_build_module(fx_fmus, fx_classes, calls):
    mod = types.ModuleType("quadfmu.fmus.build")

    def ensure_built(cache_dir=None):
        calls.append("ensure_built")
        return dict(fx_fmus)

    def build_all(out_dir, pure=False):
        calls.append(("build_all", Path(out_dir), pure))
        return dict(fx_fmus)

    def slave_classes():
        calls.append("slave_classes")
        return dict(fx_classes)

    def use_compiled_models():
        calls.append("use_compiled_models")
        return "pure"

    mod.ensure_built, mod.build_all, mod.slave_classes = ensure_built, build_all, slave_classes
    mod.use_compiled_models = use_compiled_models
    return mod


def test_cli_resolves_model_names_through_the_builder(tmp_path, fx_fmus, fx_classes, monkeypatch, capsys):
    calls = []
    monkeypatch.setitem(sys.modules, "quadfmu.fmus.build", fake_build_module(fx_fmus, fx_classes, calls))
    write(tmp_path)
    assert cli.main(["run", str(tmp_path / "chain.toml"), "--out", str(tmp_path / "a"), "--no-plots"]) == 0
    # the FMUs run the models they carry (their build's package): this process asks for no
    # models of its own, so a first run compiles only what the FMUs carry
    assert calls == ["ensure_built"]
    assert cli.main(["run", str(tmp_path / "chain.toml"), "--out", str(tmp_path / "b"), "--no-plots",
                     "--in-process"]) == 0
    assert calls[-2:] == ["use_compiled_models", "slave_classes"]
    a = (tmp_path / "a" / "timeseries.csv").read_text()
    b = (tmp_path / "b" / "timeseries.csv").read_text()
    assert a == b
    assert cli.main(["build", "--out", str(tmp_path / "built")]) == 0
    assert calls[-1] == ("build_all", tmp_path / "built", False)
    assert "OrchFxGain" in capsys.readouterr().out
    assert cli.main(["build", "--out", str(tmp_path / "pure"), "--pure"]) == 0
    assert calls[-1] == ("build_all", tmp_path / "pure", True)


def test_the_command_line_lists_every_command_the_readme_documents():
    """The commands are listed explicitly in quadfmu.cli (a broken command module is an
    import error, never a missing command), and they are the ones the command tables of
    README.md and the docs/ pages name (a row starting "| `quadfmu NAME"); each parses its
    options."""
    root = Path(__file__).resolve().parents[1]
    text = "\n".join(p.read_text() for p in [root / "README.md", *sorted((root / "docs").glob("*.md"))])
    documented = set(re.findall(r"^\| `quadfmu ([a-z-]+)", text, flags=re.M))
    assert documented == set(cli.COMMANDS)
    for name in cli.COMMANDS:
        with pytest.raises(SystemExit) as e:
            cli.main([name, "--help"])
        assert e.value.code == 0
