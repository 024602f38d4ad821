"""The Python API (``import quadfmu``) against the command line it shares its code path with:
the same flights bit for bit, the same rows, the same one-line messages for bad input; and
the package root stays import-free (it is bundled inside every FMU)."""
from __future__ import annotations

import csv
import json
import re
import subprocess
import sys
import types
from pathlib import Path

import numpy as np
import pytest

import quadfmu
from quadfmu import cli

ROOT = Path(__file__).resolve().parent.parent
SCENARIOS = ROOT / "scenarios"
PROBE = Path(__file__).parent / "sweep_scenarios" / "probe.toml"
TIMINGS = {"wall_s", "total_s"}


def _untimed(doc):
    if isinstance(doc, dict):
        return {k: _untimed(v) for k, v in doc.items() if k not in TIMINGS}
    if isinstance(doc, list):
        return [_untimed(v) for v in doc]
    return doc


def test_import_quadfmu_imports_nothing_until_a_name_of_the_api_is_used():
    code = ("import sys, quadfmu\n"
            "before = sorted(m for m in sys.modules if m.startswith('quadfmu.') or m == 'numpy')\n"
            "f = quadfmu.load_scenario\n"
            "after = 'quadfmu.api' in sys.modules\n"
            "print(before, after, f.__module__)\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd="/",
                         check=True).stdout.split()
    assert out == ["[]", "True", "quadfmu.api"]
    with pytest.raises(AttributeError):
        quadfmu.no_such_name
    assert set(quadfmu.__all__) >= {"load_scenario", "run", "sweep", "build", "InputError"}


def test_a_run_of_the_api_is_the_run_of_the_command_line_bit_for_bit(tmp_path, capsys):
    """The lemniscate in-process: the API's result and files against `quadfmu run`'s."""
    result = quadfmu.run(quadfmu.load_scenario("lemniscate"), in_process=True,
                         out=tmp_path / "api", plots=False)
    assert cli.main(["run", "lemniscate", "--in-process", "--out", str(tmp_path / "cli"),
                     "--no-plots"]) == 0
    printed = capsys.readouterr().out
    untimed = lambda text: re.sub(r"[0-9.]+ s stepping", "... s stepping", text)   # noqa: E731
    assert untimed(result.summary()) in untimed(printed)
    for name in ("timeseries.csv",):
        assert (tmp_path / "api" / name).read_bytes() == (tmp_path / "cli" / name).read_bytes()
    api_doc = json.loads((tmp_path / "api" / "metrics.json").read_text())
    cli_doc = json.loads((tmp_path / "cli" / "metrics.json").read_text())
    assert _untimed(api_doc) == _untimed(cli_doc)
    # what the result holds is what the files say
    assert result.passed is cli_doc["passed"] is True and result.status == cli_doc["status"]
    assert result.criteria == cli_doc["criteria"]
    for name, value in result.metrics.items():
        assert value == cli_doc[name]
    with open(tmp_path / "cli" / "timeseries.csv") as f:
        header = next(csv.reader(f))
    table = np.loadtxt(tmp_path / "cli" / "timeseries.csv", delimiter=",", skiprows=1)
    assert header[0] == "time" and list(result.signals) == header[1:]
    assert np.array_equal(result.time, table[:, 0])
    for i, name in enumerate(header[1:], start=1):
        assert np.array_equal(result.signals[name], table[:, i]), name
    # the scenario's plots, by name
    assert "position_error" in result.plots
    png = result.plot("position_error", tmp_path / "e.png")
    assert png == tmp_path / "e.png" and png.read_bytes()[:4] == b"\x89PNG"
    with pytest.raises(quadfmu.InputError, match="no plot 'nope' .*position_error"):
        result.plot("nope")


def test_set_is_the_scenario_file_saying_it(tmp_path, capsys):
    """sc.set("plant.m", 0.57) flies as a scenario file that extends the waypoints flight with
    that value does (bit for bit), and the change reaches scenario.json."""
    changed = tmp_path / "heavier.toml"
    changed.write_text(f'extends = "{SCENARIOS / "waypoints.toml"}"\n'
                       '[fmus.plant]\nparameters = {m = 0.57}\n')
    code = cli.main(["run", str(changed), "--in-process", "--out", str(tmp_path / "cli"), "--no-plots"])
    capsys.readouterr()
    # the exit code is the verdict of the file's criteria: 0 when all pass, else 1
    metrics = json.loads((tmp_path / "cli" / "metrics.json").read_text())
    assert metrics["status"] == "completed"
    assert code == (0 if all(c["passed"] for c in metrics["criteria"]) else 1)
    sc = quadfmu.load_scenario("waypoints")
    assert sc.set("plant.m", 0.57) is sc and sc.get("plant.m") == 0.57
    result = quadfmu.run(sc, in_process=True, out=tmp_path / "api", plots=False)
    assert (tmp_path / "api" / "timeseries.csv").read_bytes() == \
        (tmp_path / "cli" / "timeseries.csv").read_bytes()
    assert result.passed == (code == 0) == metrics["passed"]
    assert json.loads((tmp_path / "api" / "scenario.json").read_text())["fmus"]["plant"]["parameters"]["m"] == 0.57
    # the controller still assumes 0.55 kg: the run says so, as the file's run does
    assert any("plant.m = 0.57 and controller.m = 0.55 differ" in n for n in result.raw.notes)
    # the untouched scenario flies the paper's mass: a copy is independent
    other = quadfmu.load_scenario("waypoints")
    assert other.get("plant.m") == 0.55 and sc.copy().get("plant.m") == 0.57


def test_overrides_of_load_scenario_and_the_variants_a_run_runs():
    """A parameter set in the base system reaches every variant, also one that sets it itself
    (ours_filtered_step sets reference.t_step)."""
    sc = quadfmu.load_scenario(SCENARIOS / "bias-xz.toml", plant__b_x=0.5,
                               **{"reference.t_step": 0.5}, variants=["ours"])
    assert sc.selected == ["ours"] and "ours_filtered_step" in sc.variants
    for v in [None, *sc.variants]:
        assert sc.parameters(v)["plant.b_x"] == 0.5 and sc.parameters(v)["reference.t_step"] == 0.5
    assert quadfmu.load_scenario("bias-xz").parameters("ours_filtered_step")["reference.t_step"] == 0.01
    # a parameter that names a file takes a path from the current folder, made absolute
    table = quadfmu.load_scenario("table")
    table.set("reference.table_file", Path(SCENARIOS.name) / "table-figure8.csv")
    assert table.get("reference.table_file") == str((Path.cwd() / SCENARIOS.name / "table-figure8.csv").resolve())
    assert "table_file" in table.spec.fmus["reference"].files
    short = quadfmu.load_scenario("yaw-step", stop_time=25.0)
    assert short.stop_time == 25.0 and short.spec.n_steps == 2500


def _cli_error(capsys, argv) -> str:
    assert cli.main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Traceback" not in err
    return err.rstrip("\n")


@pytest.mark.parametrize("override, value", [("plant.mm", 0.6), ("plant.m", "heavy"),
                                              ("controller.e_p_x", 1.0)])
def test_bad_input_is_a_value_error_with_the_line_the_command_line_prints(tmp_path, capsys,
                                                                          override, value):
    """An unknown parameter, a value of the wrong type, an output: set() raises at once,
    with the line `quadfmu run` prints for the same value in the file."""
    fmu, var = override.split(".")
    path = tmp_path / "x.toml"
    shown = f'"{value}"' if isinstance(value, str) else value
    path.write_text(f'extends = "{SCENARIOS / "lemniscate.toml"}"\n[fmus.{fmu}]\n'
                    + f"parameters = {{{var} = {shown}}}\n")
    line = _cli_error(capsys, ["run", str(path), "--in-process", "--no-plots",
                               "--out", str(tmp_path / "o")])
    path.write_text(f'extends = "{SCENARIOS / "lemniscate.toml"}"\n')
    sc = quadfmu.load_scenario(path)
    with pytest.raises(ValueError) as e:
        sc.set(override, value)
    assert isinstance(e.value, quadfmu.InputError)
    assert str(e.value) == line
    assert sc.get("plant.m") == 0.55      # a refused change leaves the scenario as it was


def test_an_unknown_scenario_and_bad_scenario_values_are_the_command_lines_lines(tmp_path, capsys):
    line = _cli_error(capsys, ["run", "no-such-scenario", "--in-process"])
    with pytest.raises(quadfmu.InputError) as e:
        quadfmu.load_scenario("no-such-scenario")
    assert str(e.value) == line == "no-such-scenario: file not found"
    sc = quadfmu.load_scenario("lemniscate")
    for attr, value, needle in [("stop_time", -1.0, "scenario.stop_time: must be > 0"),
                                ("stop_time", 8.0, re.escape("is outside the run [0, 8] s")),
                                ("step_size", "fast", "scenario.step_size"),
                                ("algorithm", "euler", "scenario.algorithm")]:
        with pytest.raises(ValueError, match=needle):
            setattr(sc, attr, value)
    assert sc.stop_time == 54.67
    # set() names the scenario's own FMUs (a file may add one; a script adds none)
    with pytest.raises(quadfmu.InputError) as e:
        sc.set("plnt.m", 0.6)
    assert str(e.value) == f"{sc.file}: fmus.plnt: unknown FMU 'plnt' (did you mean 'plant'?)"
    with pytest.raises(quadfmu.InputError, match=r"variants: unknown variant 'x'"):
        quadfmu.load_scenario("bias-xz", variants=["x"])
    line = _cli_error(capsys, ["run", "lemniscate", "--in-process", "--fmu-dir", str(tmp_path)])
    with pytest.raises(quadfmu.InputError) as e:
        quadfmu.run("lemniscate", in_process=True, fmu_dir=tmp_path)
    assert str(e.value) == line == "quadfmu: --in-process and --fmu-dir exclude each other"


def test_a_variant_result_gives_each_variants_signals_not_its_own():
    sc = quadfmu.load_scenario("bias-xz")
    fake = types.SimpleNamespace(variants={"ours": types.SimpleNamespace(criteria=[], metrics={})},
                                 comparisons=[], passed=False, status="completed")
    with pytest.raises(quadfmu.InputError, match=r"has variants \(ours\): use result.variants\[NAME\]"):
        quadfmu.Result(sc, fake, None).signals


def test_a_sweep_of_the_api_gives_the_rows_of_the_command_line(sweep_fmu_dir, tmp_path, capsys):
    design = dict(grid={"probe.gain": [0.5, 1.0, 1.5]}, sample={"probe.offset": "uniform(-1, 1)"},
                  samples=2, seed=3)
    rows = quadfmu.sweep(PROBE, **design, workers=1, fmu_dir=sweep_fmu_dir, out=tmp_path / "api",
                         plots=False)
    assert cli.main(["sweep", str(PROBE), "--grid", "probe.gain=[0.5, 1.0, 1.5]", "--sample",
                     "probe.offset=uniform(-1, 1)", "--samples", "2", "--seed", "3", "--workers", "1",
                     "--fmu-dir", str(sweep_fmu_dir), "--out", str(tmp_path / "cli"), "--no-plots"]) == 0
    capsys.readouterr()
    with open(tmp_path / "cli" / "runs.csv") as f:
        cli_rows = list(csv.DictReader(f))
    assert len(rows) == len(cli_rows) == 6 and rows.out == tmp_path / "api"
    with open(tmp_path / "api" / "runs.csv") as f:
        api_rows = list(csv.DictReader(f))
    skip = {"wall_s", "total_s", "worker", "started", "finished"}
    strip = [{k: v for k, v in r.items() if k not in skip and "time" not in k} for r in (api_rows + cli_rows)]
    assert strip[:6] == strip[6:]
    assert sorted(r["probe.gain"] for r in rows) == [0.5, 0.5, 1.0, 1.0, 1.5, 1.5]
    with pytest.raises(quadfmu.InputError) as e:
        quadfmu.sweep(PROBE, grid={"probe.gian": "1:2:3"}, workers=1, fmu_dir=sweep_fmu_dir,
                      out=tmp_path / "bad")
    assert str(e.value) == ("quadfmu sweep: --grid probe.gian=1:2:3: unknown parameter "
                            "'probe.gian' (did you mean 'gain'?)")
    assert not (tmp_path / "bad").exists()


def test_there_is_one_public_scenario():
    """quadfmu.Scenario, from quadfmu.load_scenario, is the scenario a script changes and runs;
    the engine's description of a file has a name of its own (ScenarioSpec, read_scenario)."""
    import quadfmu.orchestrator as orchestrator
    import quadfmu.orchestrator.sweep as sweep
    sc = quadfmu.load_scenario("lemniscate")
    assert isinstance(sc, quadfmu.Scenario) and isinstance(sc.spec, orchestrator.ScenarioSpec)
    assert orchestrator.read_scenario(sc.path) == sc.spec
    for module in (orchestrator, sweep):
        assert not {"Scenario", "load_scenario"} & set(module.__all__) and not hasattr(module, "Scenario") \
            and not hasattr(module, "load_scenario"), module.__name__


def test_a_sweep_takes_python_values_as_they_are(sweep_fmu_dir, tmp_path):
    """A String value that holds both kinds of quote and a comma, given in a list, is one
    value of the axis and reaches its run as written (no text of it is parsed); numpy
    numbers are numbers."""
    labels = ['say "hi", it\'s', "plain"]
    rows = quadfmu.sweep(PROBE, grid={"probe.label": labels, "probe.gain": np.array([1.0, 2.0]),
                                      "probe.offset": 0.0},
                         samples=1, workers=1, fmu_dir=sweep_fmu_dir, out=tmp_path / "q", plots=False)
    assert sorted((r["probe.label"], r["probe.gain"]) for r in rows) == \
        sorted((lab, g) for lab in labels for g in (1.0, 2.0))
    assert all(r["status"] == "completed" for r in rows)
    with open(tmp_path / "q" / "runs.csv") as f:
        assert sorted({r["probe.label"] for r in csv.DictReader(f)}) == sorted(labels)
    with pytest.raises(quadfmu.InputError, match=r"^quadfmu sweep: --grid probe.gain=\[<object .*expected a number, true/false or a string$"):
        quadfmu.sweep(PROBE, grid={"probe.gain": [object()]}, workers=1, fmu_dir=sweep_fmu_dir,
                      out=tmp_path / "bad")


def test_a_shipped_scenario_is_found_by_its_name_whatever_the_working_folder(tmp_path, monkeypatch, capsys):
    """A folder with its own scenarios/lemniscate.toml and a file named lemniscate: the name
    gives the shipped scenario, and the shipped list (quadfmu.scenarios stays the function
    after the shipped folder was looked up); a path gives the file."""
    shipped = quadfmu.api.scenarios_dir() / "lemniscate.toml"
    local = tmp_path / "scenarios" / "lemniscate.toml"
    local.parent.mkdir()
    local.write_text(f'extends = "{shipped}"\n[scenario]\ndescription = "a local copy"\n')
    (tmp_path / "lemniscate").write_text(local.read_text())
    monkeypatch.chdir(tmp_path)
    sc = quadfmu.load_scenario("lemniscate")
    assert sc.path.resolve() == shipped.resolve() and sc.description != "a local copy"
    assert "waypoints" in quadfmu.scenarios() and "waypoints" in quadfmu.scenarios()
    assert quadfmu.load_scenario("scenarios/lemniscate.toml").description == "a local copy"
    assert quadfmu.load_scenario(Path("lemniscate")).description == "a local copy"
    assert cli.main(["list"]) == 0
    assert "waypoints" in capsys.readouterr().out


def test_build_passes_its_options_to_the_builder(tmp_path, monkeypatch):
    from quadfmu.fmus.loader.runtime import RuntimeUnavailable
    calls = []
    fake = types.ModuleType("quadfmu.fmus.build")
    fake.build_all = lambda out_dir, pure=False, standalone=False: calls.append((out_dir, pure, standalone)) or {"A": Path(out_dir) / "A.fmu"}
    monkeypatch.setitem(sys.modules, "quadfmu.fmus.build", fake)
    assert quadfmu.build(tmp_path, pure=True) == {"A": tmp_path / "A.fmu"} and calls == [(tmp_path, True, False)]
    quadfmu.build(tmp_path, standalone=True)
    assert calls[-1] == (tmp_path, False, True)

    def unavailable(out_dir, pure=False, standalone=False):
        raise RuntimeUnavailable("no shared libpython next to this Python")
    fake.build_all = unavailable
    with pytest.raises(quadfmu.InputError, match="^quadfmu: no shared libpython next to this Python$"):
        quadfmu.build(tmp_path, standalone=True)
