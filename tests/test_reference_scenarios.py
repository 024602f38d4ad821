"""The scenarios of the reference kinds and of the governor, flown in process through the
orchestrator: every criterion passes; a table scenario finds its CSV from any folder and a
bad CSV is refused with one line and exit code 2; the governor off is bit-identical
whatever its parameters; notes and warnings reach the run summary."""
import dataclasses
import shutil
from pathlib import Path

import numpy as np
import pytest

from quadfmu.fmus.build import slave_classes
from quadfmu import cli
from quadfmu.orchestrator import read_scenario, run_scenario
from quadfmu.orchestrator.outputs import format_summary

pytestmark = pytest.mark.slow

SCENARIOS = Path(__file__).resolve().parent.parent / "scenarios"
NAMES = ("circle", "helix", "yaw-step", "yaw-ramp", "waypoints", "table", "circle-infeasible")
KINDS = {"circle": "circle", "helix": "helix", "yaw-step": "yaw_step", "yaw-ramp": "yaw_ramp",
         "waypoints": "waypoints", "table": "table", "circle-infeasible": "circle"}

_CACHE = {}


def _result(name):
    if name not in _CACHE:
        _CACHE[name] = run_scenario(SCENARIOS / f"{name}.toml", resolver=slave_classes(),
                                    in_process=True, plots=False)
    return _CACHE[name]


def _runs(res):
    return res.runs


@pytest.mark.parametrize("name", NAMES)
def test_scenario_passes_every_criterion(name):
    sc = read_scenario(SCENARIOS / f"{name}.toml")
    assert sc.fmus["reference"].parameters["kind"] == KINDS[name]
    res = _result(name)
    for variant, run in _runs(res).items():
        assert run.status == "completed", run.message
        assert run.criteria, "a scenario without criteria checks nothing"
        failed = [(c.name, c.value, c.op, c.limit) for c in run.criteria if not c.passed]
        assert not failed, (variant, failed)
        assert run.notes == []          # every [[agree]] holds in the shipped scenario
    assert res.passed


def test_the_governor_keeps_the_altitude_of_the_infeasible_circle_and_flies_it_slower():
    """The same circle twice: the paper's law loses metres of altitude while k_min is 0; the
    governor keeps it within 0.5 m on a circle of the same radius flown at s_max omega."""
    runs = _result("circle-infeasible").variants
    paper, gov = runs["paper"].metrics, runs["governed"].metrics
    assert paper["altitude_loss_m"].value > 5.0 and paper["min_kmin"].value == 0.0
    assert gov["altitude_loss_m"].value < 0.5 and gov["min_kmin"].value >= 1.0
    from quadfmu.controllers.reference import ReferenceGenerator
    P = read_scenario(SCENARIOS / "circle-infeasible.toml").fmus["reference"].parameters
    s = ReferenceGenerator(kind="circle", radius=P["radius"], omega=P["omega"], turns=P["turns"],
                           p0=(P["p0_x"], P["p0_y"], P["p0_z"]), t_start=P["t_start"],
                           governor=True).time_scale
    assert gov["flown_rate_rad_s"].value == pytest.approx(s * P["omega"], rel=1e-3)
    assert paper["flown_rate_rad_s"].value > P["omega"] * 0.99


def test_governor_off_is_bit_identical_whatever_its_parameters():
    sc = read_scenario(SCENARIOS / "circle-infeasible.toml")
    a = run_scenario(sc, resolver=slave_classes(), in_process=True, variants=["paper"],
                     plots=False).variants["paper"]
    fmus = dict(sc.fmus)
    ref = fmus["reference"]
    fmus["reference"] = dataclasses.replace(ref, parameters={
        **ref.parameters, "m": 1.3, "T_max": 30.0, "g": 9.0, "k_margin": 0.1, "governor_ramp": 0.5})
    other = dataclasses.replace(sc, fmus=fmus, agree=[])
    b = run_scenario(other, resolver=slave_classes(), in_process=True, variants=["paper"],
                     plots=False).variants["paper"]
    assert a.names == b.names and np.array_equal(a.values, b.values)


def test_summary_shows_the_clipping_warning_once_for_the_variant_that_clips():
    res = _result("yaw-step")
    text = format_summary(read_scenario(SCENARIOS / "yaw-step.toml"), res)
    lines = [x for x in text.splitlines() if "warning:" in x]
    assert len(lines) == 1 and lines[0].strip().startswith("clipped: warning: plant: torque command")
    assert res.variants["clipped"].metrics["clipped_torque_steps"].value > 0
    assert res.variants["unclipped"].metrics["clipped_torque_steps"].value == 0


def test_summary_shows_the_governor_warning():
    res = _result("circle-infeasible")
    text = format_summary(read_scenario(SCENARIOS / "circle-infeasible.toml"), res)
    assert "governed: warning: reference: governor: the circle at its own speed" in text
    assert "paper: warning" not in text


# ------------------------------------------------------------------ the table's file
def test_table_path_is_relative_to_the_scenario_file(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    sc = read_scenario(SCENARIOS / "table.toml")
    spec = sc.fmus["reference"]
    assert spec.parameters["table_file"] == str((SCENARIOS / "table-figure8.csv").resolve())
    assert "table_file" in spec.files


def _copy_table(tmp_path, csv_text=None):
    d = tmp_path / "elsewhere"
    d.mkdir()
    shutil.copyfile(SCENARIOS / "table.toml", d / "table.toml")
    shutil.copytree(SCENARIOS / "base", d / "base")          # what it extends comes along
    if csv_text is not None:
        (d / "table-figure8.csv").write_text(csv_text)
    return d / "table.toml"


@pytest.mark.parametrize("csv_text, reason", [
    (None, "file not found"),
    ("t,x,y,w\n0,0,0,0\n", "line 1: unknown column 'w'"),
    ("t,x,y,z\n0,0,0,-1\n0,1,0,-1\n", "line 3: time 0 s does not increase (line 2 has 0 s)"),
])
def test_bad_table_is_refused_with_one_line_and_exit_code_2(tmp_path, capsys, csv_text, reason):
    path = _copy_table(tmp_path, csv_text)
    code = cli.main(["run", str(path), "--in-process", "--out", str(tmp_path / "out"), "--no-plots"])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1
    csv_path = (path.parent / "table-figure8.csv").resolve()
    assert err[0].startswith(f"{path}: fmus.reference: ")
    assert f"invalid parameter 'table_file': {csv_path}: {reason}" in err[0]


def test_missing_table_through_the_fmu(tmp_path, capsys):
    """The same refusal from the built FMU (fmi2Error logged at exitInitializationMode)."""
    path = _copy_table(tmp_path)
    code = cli.main(["run", str(path), "--out", str(tmp_path / "out"), "--no-plots"])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1
    assert "invalid parameter 'table_file'" in err[0] and "table-figure8.csv: file not found" in err[0]
