"""The compiled models (mypyc, quadfmu.fmus.compile) are the same models as the Python
source: every shipped scenario, run in-process once with the compiled modules and once
with the pure-Python ones (two fresh processes), records the same numbers bit for bit on
every signal. The FMUs carry the compiled modules beside their source, import them with
nothing but the standard library, and another CPython imports the source instead.

Skipped, with the reason, where nothing can be compiled (no C compiler, no mypy).
"""
from __future__ import annotations

import os
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest

from quadfmu.fmus import build, compile as _compile

ROOT = Path(__file__).resolve().parent.parent


@pytest.fixture(scope="module")
def compiled_folder():
    folder, why = _compile.ensure_compiled()
    if folder is None:
        pytest.skip(f"the models cannot be compiled here: {why}")
    return folder


def _records(out: Path, pure: bool) -> subprocess.Popen:
    env = dict(os.environ)
    env.pop(_compile.PURE_ENV, None)
    if pure:
        env[_compile.PURE_ENV] = "1"
    return subprocess.Popen([sys.executable, "-m", "tests.compiled_runs", str(out)], cwd=ROOT, env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)


@pytest.mark.slow
def test_compiled_and_pure_runs_of_every_shipped_scenario_record_the_same_numbers(compiled_folder, tmp_path):
    procs = {kind: _records(tmp_path / f"{kind}.npz", kind == "pure") for kind in ("compiled", "pure")}
    for kind, p in procs.items():
        out, _ = p.communicate(timeout=900)
        assert p.returncode == 0, f"{kind} runs failed:\n{out[-3000:]}"
    c = np.load(tmp_path / "compiled.npz")
    p = np.load(tmp_path / "pure.npz")
    assert str(c["models"]) == "compiled" and str(p["models"]) == "pure"
    runs = sorted(k[:-len("/values")] for k in p.files if k.endswith("/values"))
    assert sorted(k for k in c.files) == sorted(k for k in p.files)
    scenarios = {r.split("/")[0] for r in runs}
    from quadfmu.interop.counterparts import COUNTERPARTS
    from quadfmu.orchestrator import read_scenario

    native = {f.stem for f in (ROOT / "scenarios").glob("*.toml")
              if any(spec.fmu in COUNTERPARTS for spec in read_scenario(f).fmus.values())}
    assert scenarios == {f.stem for f in (ROOT / "scenarios").glob("*.toml")} - native
    assert native        # the counterpart scenarios, which fly native FMUs only
    differ = []
    for run in runs:
        assert str(c[run + "/status"]) == str(p[run + "/status"]) == "completed", run
        assert list(c[run + "/names"]) == list(p[run + "/names"])
        assert np.array_equal(c[run + "/time"], p[run + "/time"])
        a, b = c[run + "/values"], p[run + "/values"]
        assert a.shape == b.shape and a.shape[0] > 100, (run, a.shape)
        if not np.array_equal(a, b, equal_nan=True):
            scale = np.maximum(np.abs(b), 1e-300)
            rel = np.nanmax(np.abs(a - b) / scale)
            worst = list(p[run + "/names"])[int(np.nanargmax(np.nanmax(np.abs(a - b) / scale, axis=0)))]
            differ.append(f"{run}: largest relative difference {rel:.3g} ({worst})")
    # bit for bit: -ffp-contract=off keeps every operation rounded as CPython rounds it
    assert not differ, "compiled and pure records differ:\n" + "\n".join(differ)


def test_each_fmu_carries_the_compiled_models_beside_their_source(compiled_folder, quad_fmus, tmp_path):
    path = quad_fmus["QuadPlant"]
    pkg = build.package_name()
    with zipfile.ZipFile(path) as zf:
        names = set(zf.namelist())
        zf.extractall(tmp_path)
    for module in _compile.MODULES:
        stem = "resources/" + "/".join(_compile.renamed(module, pkg).split("."))
        assert stem + ".py" in names, module                      # the fallback of any other Python
        assert stem + _compile.abi_suffix() in names, module
    assert "resources/" + "/".join(_compile.renamed(_compile.SHARED, pkg).split(".")) + _compile.abi_suffix() in names
    # only these are not Python source under resources/<the build's package>
    binaries = {n for n in names if n.startswith(f"resources/{pkg}/") and not n.endswith(".py")}
    assert len(binaries) == len(_compile.MODULES) + 1, sorted(binaries)

    # a bare interpreter (-I -S: no site-packages, so no mypy) with only resources/ on the path,
    # as an FMU host has: the compiled modules load, need only the standard library, and the
    # plant steps as the pure-Python plant of this process does
    code = (
        "import sys, json; sys.path.insert(0, sys.argv[1])\n"
        f"import {pkg}.plant.dynamics as d, {pkg}.controllers.position as p\n"
        f"import {pkg}.controllers.reference as r, {pkg}.controllers.attitude as a\n"
        "P = d.QuadrotorPlant(p0=(0.1, -0.2, -1.0), w0=(0.3, -0.1, 0.2))\n"
        "for k in range(50): P.step(0.01, 5.5 + 0.01 * k, (1e-3, -2e-3, 5e-4))\n"
        "mods = {m: (type(x.__spec__.loader).__name__, getattr(x, '__file__', None))\n"
        "        for m, x in list(sys.modules.items()) if getattr(x, '__spec__', None)}\n"
        "print(json.dumps({'state': P.state(), 'mods': mods}))\n")
    res = tmp_path / "resources"
    out = subprocess.run([sys.executable, "-I", "-S", "-c", code, str(res)], capture_output=True, text=True,
                         env={"PATH": "/usr/bin:/bin"})
    assert out.returncode == 0, out.stderr
    import json
    got = json.loads(out.stdout)
    for module in _compile.MODULES[:3] + ("quadfmu.controllers.position", "quadfmu.controllers.reference",
                                          "quadfmu.controllers.attitude"):
        module = _compile.renamed(module, pkg)
        assert got["mods"][module][0] == "ExtensionFileLoader", (module, got["mods"][module])
    foreign = {m for m, (_, f) in got["mods"].items()
               if f and not (f.startswith(str(res)) or f.startswith(sys.base_prefix))}
    assert not foreign, foreign
    assert not any(m.split(".")[0] in ("mypy", "mypyc", "librt", "mypy_extensions") for m in got["mods"])

    from quadfmu.plant.dynamics import QuadrotorPlant
    assert _compile.models_in_use() == "pure"
    P = QuadrotorPlant(p0=(0.1, -0.2, -1.0), w0=(0.3, -0.1, 0.2))
    for k in range(50):
        P.step(0.01, 5.5 + 0.01 * k, (1e-3, -2e-3, 5e-4))
    assert got["state"] == P.state()


def _other_cpython() -> str | None:
    """A CPython 3.x other than this one (pyenv's, or python3.X on PATH that is not a pyenv
    shim), or None."""
    for minor in (12, 13, 10, 14):
        if minor == sys.version_info[1]:
            continue
        if shutil.which("pyenv"):
            v = subprocess.run(["pyenv", "versions", "--bare"], capture_output=True, text=True).stdout.split()
            found = sorted((x for x in v if x.startswith(f"3.{minor}.") and x.count(".") == 2),
                           key=lambda x: int(x.split(".")[2]))
            if found:
                prefix = subprocess.run(["pyenv", "prefix", found[-1]], capture_output=True, text=True)
                exe = Path(prefix.stdout.strip()) / "bin" / f"python3.{minor}"
                if prefix.returncode == 0 and exe.is_file():
                    return str(exe)
        exe = shutil.which(f"python3.{minor}")
        if exe and "shims" not in exe:
            return exe
    return None


def test_another_cpython_imports_the_python_source_the_fmu_carries(compiled_folder, quad_fmus, tmp_path):
    exe = _other_cpython()
    if exe is None:
        pytest.skip("no other CPython 3.10+ on this machine")
    with zipfile.ZipFile(quad_fmus["QuadPlant"]) as zf:
        zf.extractall(tmp_path)
    code = ("import sys; sys.path.insert(0, sys.argv[1])\n"
            f"import {build.package_name()}.plant.dynamics as d\n"
            "P = d.QuadrotorPlant(p0=(0.1, -0.2, -1.0), w0=(0.3, -0.1, 0.2))\n"
            "for k in range(50): P.step(0.01, 5.5 + 0.01 * k, (1e-3, -2e-3, 5e-4))\n"
            "print(type(d.__spec__.loader).__name__, repr(P.state()))\n")
    out = subprocess.run([exe, "-I", "-S", "-c", code, str(tmp_path / "resources")], capture_output=True,
                         text=True, env={"PATH": "/usr/bin:/bin"})
    assert out.returncode == 0, out.stderr
    loader_name, state = out.stdout.split(" ", 1)
    assert loader_name == "SourceFileLoader"
    from quadfmu.plant.dynamics import QuadrotorPlant
    P = QuadrotorPlant(p0=(0.1, -0.2, -1.0), w0=(0.3, -0.1, 0.2))
    for k in range(50):
        P.step(0.01, 5.5 + 0.01 * k, (1e-3, -2e-3, 5e-4))
    assert eval(state) == P.state()


def test_a_pure_build_says_so_and_carries_no_extension(tmp_path, capfd):
    built = build.build_all(tmp_path / "out", names=["QuadReference"], pure=True)
    err = capfd.readouterr().err
    lines = [l for l in err.splitlines() if "models" in l and l.startswith("quadfmu build:")]
    assert len(lines) == 1 and "pure-Python models" in lines[0] and "--pure" in lines[0], err
    with zipfile.ZipFile(built["QuadReference"]) as zf:
        assert not [n for n in zf.namelist() if n.startswith(f"resources/{build.package_name()}/")
                    and not n.endswith(".py")]
    assert build.content_hash(pure=True) != build.content_hash(pure=False) or not _compile.plan()[0]


def test_a_process_never_mixes_compiled_and_pure_models(compiled_folder, monkeypatch):
    import quadfmu.plant.dynamics  # noqa: F401  (the pure-Python models are in use here)
    monkeypatch.delenv(_compile.PURE_ENV, raising=False)
    ok, why = _compile.activate(compiled_folder)
    assert not ok and "already imported" in why
    assert _compile.active() is None and _compile.models_in_use() == "pure"


def test_without_mypyc_the_build_says_so_and_the_fmus_are_pure(tmp_path, monkeypatch, capfd):
    monkeypatch.setattr(_compile.importlib.util, "find_spec",
                        lambda name, *a: None if name == "mypyc" else _find_spec(name, *a))
    assert _compile.mypyc_version() is None
    assert _compile.ensure_compiled() == (None, _compile.plan()[1])
    built = build.build_all(tmp_path / "out", names=["QuadReference"])
    err = capfd.readouterr().err
    lines = [l for l in err.splitlines() if "models" in l and l.startswith("quadfmu build:")]
    assert len(lines) == 1 and "pure-Python models" in lines[0] and "pip install mypy" in lines[0], err
    with zipfile.ZipFile(built["QuadReference"]) as zf:
        assert not [n for n in zf.namelist() if n.endswith(".so") and n.startswith("resources/")]


_find_spec = __import__("importlib.util").util.find_spec


def test_a_failed_compilation_falls_back_to_pure_and_is_not_retried(tmp_path, monkeypatch, capfd):
    """A C compiler that fails (here ``false``): the build says why in one line, the FMUs are
    pure, and the failure is remembered for these sources, so the next build does not retry."""
    if _compile.mypyc_version() is None or shutil.which("false") is None:
        pytest.skip("needs mypyc and the false command")
    monkeypatch.setenv("QUADFMU_CACHE", str(tmp_path / "cache"))
    monkeypatch.setenv("CC", "false")
    folder, why = _compile.ensure_compiled()
    assert folder is None and why.startswith("mypyc failed"), why
    assert _compile.failed_before()
    assert _compile.ensure_compiled() == (None, why)            # remembered, not compiled again
    built = build.build_all(tmp_path / "out", names=["QuadReference"], loader=False)
    err = capfd.readouterr().err
    lines = [l for l in err.splitlines() if "models" in l and l.startswith("quadfmu build:")]
    assert len(lines) == 1 and "pure-Python models" in lines[0] and "mypyc failed" in lines[0], err
    with zipfile.ZipFile(built["QuadReference"]) as zf:
        assert not [n for n in zf.namelist() if n.endswith(".so") and n.startswith("resources/")]
    # the FMU cache key says pure too, so that deleting the .failed file builds compiled FMUs
    assert build._models_plan(False) == (False, "compiling them failed before")


def test_the_command_line_imports_no_model_module_before_a_command_chooses_the_build():
    """The compiled models can only be put in place before the first model module is
    imported; importing the command line (every command does) must leave that choice open."""
    code = ("import sys; from quadfmu import cli; from quadfmu.fmus import compile as c; "
            "print(','.join(m for m in sys.modules if m.startswith(('quadfmu.plant.', 'quadfmu.controllers.'))))")
    out = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "", f"imported with the command line: {out.stdout.strip()}"
