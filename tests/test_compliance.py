"""FMI 2.0 compliance of every FMU the project builds, and of the checks themselves.

Every check of ``quadfmu check`` runs on every built FMU (the baselines included),
fed with the inputs of the lemniscate scenario, or, for the FMUs that scenario does not
have, of the AR.Drone experiment (rotors, sensors, wind) or of the lemniscate through the
conventions adapters (QuadConventions). Each check is also run on small
FMUs built here with one defect each, and must fail on exactly that defect; a
well-made FMU of the same size passes them all.
"""
from __future__ import annotations

import json
import os
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

from quadfmu.fmus import build
from quadfmu import cli
from quadfmu.interop import compliance as check

pytestmark = pytest.mark.slow

ROOT = Path(__file__).resolve().parents[1]
LEMNISCATE = ROOT / "scenarios" / "lemniscate.toml"
LEMNISCATE_SPLIT = ROOT / "scenarios" / "lemniscate-split.toml"   # the two controller FMUs
ARDRONE = ROOT / "scenarios" / "ardrone-experiment.toml"
CONVENTIONS = ROOT / "scenarios" / "lemniscate-conventions.toml"
#: the FMUs that only the AR.Drone experiment has, and the one only the adapters' lemniscate has
ONLY_ARDRONE = ("QuadRotors", "QuadSensors", "QuadWind")
ONLY_CONVENTIONS = ("QuadConventions",)
STEPS = 1500          # 15 s: take-off, position control and the start of the lemniscate
CONVENTIONS_STEPS = 600


# --------------------------------------------------------------------------- built FMUs


@pytest.fixture(scope="session")
def built(quad_fmus):
    return quad_fmus


@pytest.fixture(scope="session")
def results(built):
    fmus = dict(built)
    paths = {k: Path(v) for k, v in fmus.items()}
    stimuli = check.stimuli_for_scenario(paths, LEMNISCATE_SPLIT, None, STEPS, lambda: fmus)
    stimuli.update(check.stimuli_for_scenario(paths, LEMNISCATE, None, STEPS, lambda: fmus))
    only = {k: p for k, p in paths.items() if k in ONLY_ARDRONE}
    stimuli.update(check.stimuli_for_scenario(only, ARDRONE, None, STEPS, lambda: fmus))
    # the stimuli come from a Jacobi run, where the adapters' four extra steps of lag make the
    # loop diverge once position control starts (6.83 s): 6 s, the rest on the ground and the take-off
    only = {k: p for k, p in paths.items() if k in ONLY_CONVENTIONS}
    stimuli.update(check.stimuli_for_scenario(only, CONVENTIONS, None, CONVENTIONS_STEPS, lambda: fmus))
    res = check.run_checks(fmus, check.CHECKS, stimuli, n_steps=STEPS)
    return {(r.fmu, r.check): r for r in res}


@pytest.mark.parametrize("name", list(build.SLAVES))
@pytest.mark.parametrize("which", check.CHECKS)
def test_built_fmu_passes(results, built, name, which):
    r = results[(name, which)]
    if r.status == "skip":
        # the only admissible skip: a check on inputs of an FMU that has none
        from fmpy import read_model_description
        md = read_model_description(str(built[name]), validate=False)
        assert which == "nonfinite-inputs" and "no Real inputs" in r.detail, r.detail
        assert not [v for v in md.modelVariables if v.causality == "input" and v.type == "Real"]
        return
    assert r.status == "pass", f"{name} {which}: {r.detail}"


def test_scenario_stimuli_reach_every_fmu(results):
    """Each built FMU is fed either its own instance's inputs or, for the baselines,
    the inputs of the instance with the same port set - never the generic stimulus: the
    lemniscate's (lemniscate-split's for the two controller FMUs), and the AR.Drone
    experiment's or the adapters' lemniscate's for the FMUs that only they have."""
    for (name, which), r in results.items():
        if which == "lifecycle":
            want = "scenario ardrone-experiment" if name in ONLY_ARDRONE else \
                "scenario lemniscate-conventions" if name in ONLY_CONVENTIONS else "scenario lemniscate"
            assert want in r.detail, f"{name}: {r.detail}"


# --------------------------------------------------------------------------- defect FMUs

# The defect FMUs are the qfx_* scripts of tests/fixture_fmus: QfxGood is well made, and each
# other one has the one defect its docstring names.


def _break_model_description(src: Path, dst: Path) -> Path:
    """A copy whose ModelStructure/Outputs omits the output x (FMI 2.0 section 2.2.8
    requires exactly one entry per output)."""
    with zipfile.ZipFile(src) as zin, zipfile.ZipFile(dst, "w") as zout:
        for item in zin.infolist():
            data = zin.read(item.filename)
            if item.filename == "modelDescription.xml":
                text = data.decode()
                assert 'name="x" valueReference="3"' in text   # the 4th variable
                cut = text.replace('<Unknown index="4"/>', "", 1)
                assert cut != text
                data = cut.encode()
            zout.writestr(item, data)
    return dst


@pytest.fixture(scope="session")
def fixtures(compliance_fmus, tmp_path_factory):
    fmus = dict(compliance_fmus)
    out = tmp_path_factory.mktemp("compliance-fixtures")
    fmus["QfxBadXml"] = _break_model_description(fmus["QfxGood"], out / "QfxBadXml.fmu")
    return fmus


# the checks run on each fixture: all on the good one, else the defect's and some others
FIXTURE_CHECKS = {
    "QfxGood": check.CHECKS,
    "QfxBadXml": check.CHECKS,
    "QfxLeakyState": ("state", "lifecycle", "instances", "reset"),
    "QfxGlobal": ("instances", "reset", "lifecycle"),
    "QfxNanThrough": ("nonfinite-inputs", "lifecycle", "instances", "reset", "state"),
    "QfxRaising": ("invalid-parameters", "lifecycle", "instances", "reset", "state", "nonfinite-inputs"),
    "QfxCrash": ("fuzz",),
}


@pytest.fixture(scope="session")
def fixture_results(fixtures):
    out = {}
    for name, checks in FIXTURE_CHECKS.items():
        for r in check.run_checks({name: fixtures[name]}, checks, n_steps=200, fuzz_examples=100):
            out[(r.fmu, r.check)] = r
    return out


def test_a_well_made_fmu_passes_every_check(fixture_results):
    failed = [f"{c}: {r.detail}" for (n, c), r in fixture_results.items() if n == "QfxGood"
              and r.status != "pass"]
    assert not failed


@pytest.mark.parametrize("fmu, which, why", [
    ("QfxBadXml", "fmpy-validate", "ModelStructure/Outputs"),
    ("QfxBadXml", "fmutool-check", "not listed in <Outputs>"),
    ("QfxLeakyState", "state", "differs"),
    ("QfxGlobal", "instances", "differs from a run on its own"),
    ("QfxGlobal", "reset", "differs"),
    ("QfxGlobal", "lifecycle", "differs from the first"),
    ("QfxNanThrough", "nonfinite-inputs", "fmi2DoStep returned fmi2OK"),
    ("QfxRaising", "invalid-parameters", "fmi2Fatal"),
    ("QfxCrash", "fuzz", "killed by SIGSEGV"),
])
def test_each_check_fails_on_its_defect(fixture_results, fmu, which, why):
    r = fixture_results[(fmu, which)]
    assert r.status == "fail", f"{fmu} {which} should fail: {r.detail}"
    assert why in r.detail, r.detail


def test_defects_do_not_fail_unrelated_checks(fixture_results):
    """The defect FMUs pass the checks that do not look at their defect."""
    unrelated = {"QfxLeakyState": ["lifecycle", "instances", "reset"],
                 "QfxNanThrough": ["lifecycle", "instances", "reset", "state"],
                 "QfxRaising": ["lifecycle", "instances", "reset", "state", "nonfinite-inputs"],
                 "QfxBadXml": ["lifecycle", "instances", "reset", "state", "invalid-parameters",
                               "nonfinite-inputs", "fuzz"]}
    for fmu, checks in unrelated.items():
        for c in checks:
            r = fixture_results[(fmu, c)]
            assert r.status == "pass", f"{fmu} {c}: {r.detail}"


def test_fuzz_reports_a_hang(fixtures):
    [r] = check.run_checks({"QfxHang": fixtures["QfxHang"]}, ["fuzz"], n_steps=50,
                           fuzz_examples=100, timeout=5)
    assert r.status == "fail" and "did not finish" in r.detail, r.detail


def test_a_check_whose_tool_is_missing_is_skipped_with_the_install_command(fixtures, tmp_path, monkeypatch):
    """Without hypothesis (in the check's host process) and without fmu-manipulation-toolbox
    (in quadfmu check itself) the two checks report SKIP and say what to install."""
    fake = tmp_path / "hidden"
    (fake / "hypothesis").mkdir(parents=True)
    (fake / "hypothesis" / "__init__.py").write_text("raise ImportError('hidden for this test')\n")
    monkeypatch.setenv("PYTHONPATH", str(fake))
    monkeypatch.setitem(sys.modules, "fmu_manipulation_toolbox", None)
    res = {r.check: r for r in check.run_checks({"QfxGood": fixtures["QfxGood"]}, ["fuzz", "fmutool-check"],
                                                 n_steps=20, fuzz_examples=5)}
    assert res["fuzz"].status == "skip" and "pip install 'quadfmu[check]'" in res["fuzz"].detail, res["fuzz"].detail
    assert res["fmutool-check"].status == "skip", res["fmutool-check"].detail
    assert "pip install 'quadfmu[check]'" in res["fmutool-check"].detail


def test_a_crash_at_exit_after_a_passing_check_is_a_failure(tmp_path, monkeypatch):
    """The exit code of the check's host process is part of the result: a process that
    reports PASS and then dies at exit fails the check."""
    fake = tmp_path / "crash"
    fake.mkdir()
    # sitecustomize runs in the worker (and only there: PYTHONPATH is set for this test)
    (fake / "sitecustomize.py").write_text(
        "import atexit, os, signal\natexit.register(lambda: os.kill(os.getpid(), signal.SIGABRT))\n")
    monkeypatch.setenv("PYTHONPATH", str(fake))
    fmu = build.ensure_built()["QuadReference"]
    [r] = check.run_checks({"QuadReference": fmu}, ["lifecycle"], n_steps=20)
    assert r.status == "fail", r.detail
    assert "SIGABRT at exit, after the check reported PASS" in r.detail, r.detail


# --------------------------------------------------------------------------- CLI


def _cli(argv, capsys):
    args = cli.build_parser().parse_args(argv)
    code = int(args._handler(args))
    return code, capsys.readouterr().out


def test_cli_prints_one_line_per_fmu_and_check_and_exits_1_on_failure(fixtures, capsys, tmp_path):
    argv = ["check", str(fixtures["QfxGood"]), str(fixtures["QfxNanThrough"]),
            "--checks", "lifecycle,nonfinite-inputs", "--steps", "50", "--json", str(tmp_path / "r.json")]
    code, out = _cli(argv, capsys)
    lines = [l for l in out.splitlines() if l.startswith("Qfx")]
    assert len(lines) == 4
    assert code == 1
    status = {(l.split()[0], l.split()[1]): l.split()[2] for l in lines}
    assert status[("QfxNanThrough", "nonfinite-inputs")] == "FAIL"
    assert status[("QfxGood", "lifecycle")] == "PASS"
    data = json.loads((tmp_path / "r.json").read_text())
    assert {(d["fmu"], d["check"]) for d in data} == set(status)


def test_cli_exits_0_when_every_check_passes(fixtures, capsys):
    code, out = _cli(["check", str(fixtures["QfxGood"]), "--checks", "lifecycle,state,reset",
                      "--steps", "50"], capsys)
    assert code == 0, out


def test_cli_names_the_check_extra_when_a_tool_is_missing(fixtures, tmp_path):
    """`pip install .` brings neither hypothesis nor fmu-manipulation-toolbox: quadfmu check
    (as a user runs it, in a process of its own) then says in one line what to install,
    exit code 2, before any check runs; a list of checks that needs neither still runs."""
    hidden = tmp_path / "hidden"
    for module in ("hypothesis", "fmu_manipulation_toolbox"):
        (hidden / module).mkdir(parents=True)
        (hidden / module / "__init__.py").write_text("raise ImportError('hidden for this test')\n")
    env = dict(os.environ, PYTHONPATH=str(hidden))
    fmu = str(fixtures["QfxGood"])
    p = subprocess.run([sys.executable, "-m", "quadfmu", "check", fmu], env=env, capture_output=True,
                       text=True, timeout=120)
    assert p.returncode == 2, p.stdout + p.stderr
    assert p.stdout == "" and len(p.stderr.splitlines()) == 1, p.stderr
    assert p.stderr.startswith("quadfmu: fmutool-check needs fmu-manipulation-toolbox, fuzz needs hypothesis "
                               "(not installed): pip install 'quadfmu[check]', or leave them out with --checks "
                               "fmpy-validate,lifecycle,"), p.stderr
    p = subprocess.run([sys.executable, "-m", "quadfmu", "check", fmu, "--checks", "fuzz,lifecycle"], env=env,
                       capture_output=True, text=True, timeout=120)
    assert p.returncode == 2 and p.stderr == ("quadfmu: fuzz needs hypothesis (not installed): pip install "
                                              "'quadfmu[check]', or leave it out with --checks lifecycle\n"), p.stderr
    p = subprocess.run([sys.executable, "-m", "quadfmu", "check", fmu, "--checks", "lifecycle", "--steps", "20"],
                       env=env, capture_output=True, text=True, timeout=120)
    assert p.returncode == 0 and "1 passed, 0 failed, 0 skipped" in p.stdout, p.stdout + p.stderr
