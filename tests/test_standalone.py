"""Standalone FMUs (``quadfmu build --standalone``) on a machine with no Python.

Every Python installation of this machine is hidden from the host process (a mount
namespace, see tests/hidden_python.py) and its ``PYTHON*`` variables point at a folder
whose ``math``, ``encodings`` and ``quadfmu`` modules raise when imported: the checkers
(FMUComplianceChecker, fmusim) run every standalone FMU with 0 errors and exit 0, and the C
host flies the lemniscate with its four FMUs in one process, bit for bit as fmpy flies the
same FMUs. The same FMUs without their bundled runtime, with a damaged one, or on a host
whose glibc is older than the one they need, fail at fmi2Instantiate with one log message
naming the file and what to do, and the host goes on.
"""
from __future__ import annotations

import io
import re
import shutil
import subprocess
import zipfile
from pathlib import Path

import numpy as np
import pytest

from quadfmu.fmus import build, loader
from quadfmu.fmus.loader import runtime
from quadfmu.orchestrator import run_scenario
from tests import hidden_python
from quadfmu.interop.c_host import write_plan
from tests.conftest import require_tool
from tests.test_c_host import LEMNISCATE, _load_csv, _tool, host, probe  # noqa: F401 (fixtures)

pytestmark = pytest.mark.interop

FLIGHT = ("QuadPlant", "QuadReference", "QuadController", "QuadSequencer")   # the lemniscate's FMUs


@pytest.fixture(scope="module")
def namespace():
    why = hidden_python.available()
    if why:
        pytest.skip(why)


@pytest.fixture(scope="module")
def standalone_fmus():
    ok, why = runtime.plan()
    if not ok:
        pytest.skip(f"no standalone build here: {why}")
    return build.ensure_built(standalone=True)


@pytest.fixture(scope="module")
def poison(tmp_path_factory):
    """A folder that PYTHONHOME and PYTHONPATH point at: importing anything from it fails."""
    d = tmp_path_factory.mktemp("poison")
    for name in ("math.py", "encodings/__init__.py", "quadfmu/__init__.py", "pythonfmu/__init__.py", "site.py"):
        (d / name).parent.mkdir(parents=True, exist_ok=True)
        (d / name).write_text("raise ImportError('imported from the host environment')\n")
    (d / "lib").mkdir(exist_ok=True)
    return d




def test_a_standalone_fmu_carries_its_runtime_and_the_normal_build_does_not(standalone_fmus, quad_fmus):
    for name, path in standalone_fmus.items():
        with zipfile.ZipFile(path) as zf:
            names = set(zf.namelist())
            cfg = zf.read(loader.CONFIG).decode()
        folder = f"resources/{runtime.FOLDER}/"
        lib = re.search(r"^runtime_lib=(.+)$", cfg, re.M).group(1)
        assert {folder + lib, folder + "LICENSE.txt", folder + "boot.so"} <= names, name
        assert any(n.startswith(folder + "lib-dynload/math.") for n in names), name
        assert "Python Software Foundation" in zipfile.ZipFile(path).read(folder + "LICENSE.txt").decode()
        assert path.stat().st_size <= 8_000_000, f"{name}: {path.stat().st_size} bytes"
    for name, path in quad_fmus.items():
        with zipfile.ZipFile(path) as zf:
            assert not any(runtime.FOLDER in n for n in zf.namelist()), name
            assert "runtime=" not in zf.read(loader.CONFIG).decode()


def test_the_checkers_run_every_standalone_fmu_with_no_python_on_the_machine(namespace, standalone_fmus,
                                                                             poison, tmp_path):
    fmucheck, fmusim = _tool("fmuCheck.linux64"), _tool("fmusim")
    failures = []
    for name, path in standalone_fmus.items():
        p = hidden_python.run([fmucheck, "-h", "0.01", "-s", "0.5", "-o", tmp_path / f"{name}.csv",
                               "-e", tmp_path / f"{name}.log", path], poison=poison, timeout=120)
        assert p.returncode != hidden_python.HIDDEN_CHECK_FAILED, "the building Python is still visible"
        log = (tmp_path / f"{name}.log").read_text(errors="replace")
        if p.returncode != 0 or "FMU reported:\n\t0 warning(s) and error(s)" not in log:
            failures.append(f"fmuCheck {name}: exit {p.returncode}: {log[-600:]}")
        p = hidden_python.run([fmusim, "--interface-type", "cs", "--stop-time", "0.5", "--output-interval",
                               "0.01", "--output-file", tmp_path / f"{name}.sim.csv", path], poison=poison,
                              timeout=120)
        if p.returncode != 0:
            failures.append(f"fmusim {name}: exit {p.returncode}: {(p.stdout + p.stderr)[-600:]}")
        else:
            rows = np.loadtxt(tmp_path / f"{name}.sim.csv", delimiter=",", skiprows=1, ndmin=2)
            assert rows.shape[0] == 51 and np.isfinite(rows).all(), name
    assert not failures, "\n".join(failures)


@pytest.mark.slow
def test_the_c_host_flies_the_lemniscate_with_no_python_on_the_machine_as_fmpy_does(namespace, standalone_fmus,
                                                                                   host, poison, tmp_path):
    """The lemniscate's four standalone FMUs (the sequencer included) in one C process share the
    first one's interpreter (LD_DEBUG shows one libpython, the bundled one) and give fmpy's
    numbers bit for bit."""
    four = {n: standalone_fmus[n] for n in FLIGHT}
    ref = run_scenario(LEMNISCATE, resolver=four, algorithm="gauss-seidel", plots=False)
    assert ref.status == "completed", ref.message
    names = write_plan(LEMNISCATE, four, "gauss-seidel", tmp_path / "plan.txt", tmp_path / "unzip")
    p = hidden_python.run([host, tmp_path / "plan.txt", tmp_path / "out.csv"], poison=poison,
                          env_extra={"LD_DEBUG": "files"})
    assert p.returncode == 0, p.stderr[-2000:]
    loaded = {l.split("file=", 1)[1].split()[0] for l in p.stderr.splitlines() if "file=" in l}
    libs = {f for f in loaded if Path(f).name.startswith("libpython")}
    assert len(libs) == 1 and f"/{runtime.FOLDER}/" in next(iter(libs)), libs
    assert not [f for f in loaded if str(poison) in f], loaded
    data = _load_csv(tmp_path / "out.csv")
    assert len(names) == ref.exchanged.shape[1]
    assert np.array_equal(data[:, 0], ref.time)
    assert data[:, 1:].tobytes() == ref.exchanged.tobytes()


def _rezip(src: Path, dest: Path, drop=(), replace=None):
    """A copy of an FMU without the members ``drop`` selects, with members replaced."""
    replace = replace or {}
    with zipfile.ZipFile(src) as zin, zipfile.ZipFile(dest, "w", zipfile.ZIP_DEFLATED) as zout:
        for item in zin.infolist():
            if any(d(item.filename) for d in drop):
                continue
            data = zin.read(item.filename)
            zout.writestr(item, replace[item.filename](data) if item.filename in replace else data)
    return dest


def _probe_instantiate(probe, fmu: Path, where: Path, poison):
    from fmpy import read_model_description
    md = read_model_description(str(fmu), validate=False)
    with zipfile.ZipFile(fmu) as zf:
        zf.extractall(where)
    lib = where / "binaries" / "linux64" / f"{md.coSimulation.modelIdentifier}.so"
    p = hidden_python.run([probe, lib, (where / "resources").as_uri(), md.guid], poison=poison, timeout=60)
    assert p.returncode == 0, p.stdout + p.stderr
    lines = p.stdout.splitlines()
    return lines, [l for l in lines if l.startswith("log ")]


def test_broken_or_missing_runtime_and_an_old_glibc_fail_at_instantiate_with_one_message(
        namespace, standalone_fmus, probe, poison, tmp_path):
    src = standalone_fmus["QuadPlant"]
    folder = f"resources/{runtime.FOLDER}/"
    cfg = zipfile.ZipFile(src).read(loader.CONFIG).decode()
    lib = re.search(r"^runtime_lib=(.+)$", cfg, re.M).group(1)
    zip_name = re.search(r"^runtime_zip=(.+)$", cfg, re.M).group(1)
    cases = {
        "removed": (dict(drop=[lambda n: n.startswith(folder)]), f"{runtime.FOLDER}/{lib} is missing"),
        "damaged libpython": (dict(replace={folder + lib: lambda b: b[:len(b) // 2]}),
                              f"{runtime.FOLDER}/{lib} differs"),
        "damaged zip": (dict(replace={folder + zip_name: lambda b: b[:100] + b"\0" * 64 + b[164:]}),
                        f"{runtime.FOLDER}/{zip_name} differs"),
        "old glibc": (dict(replace={loader.CONFIG: lambda b: re.sub(rb"(?m)^glibc=.*$", b"glibc=9.99", b)}),
                      "needs glibc 9.99 or newer"),
    }
    for case, (edit, needle) in cases.items():
        fmu = _rezip(src, tmp_path / f"{case.replace(' ', '-')}.fmu", **edit)
        lines, logs = _probe_instantiate(probe, fmu, tmp_path / case.replace(" ", "-"), poison)
        assert "instantiate failed" in lines, (case, lines)
        assert len(logs) == 1 and logs[0].startswith("log 3 ") and needle in logs[0], (case, logs)
        assert "QUADFMU_PYTHON" in logs[0] and ("quadfmu build --standalone" in logs[0] or case == "old glibc")
    # and the intact FMU instantiates in the same conditions
    lines, logs = _probe_instantiate(probe, src, tmp_path / "intact", poison)
    assert "instantiate ok" in lines, lines


def test_without_what_a_standalone_build_needs_the_command_says_which_in_one_line(tmp_path, monkeypatch, capsys):
    from quadfmu import cli
    monkeypatch.setenv("CC", str(tmp_path / "no-such-cc"))
    monkeypatch.setenv("PATH", str(tmp_path))            # no cc, gcc or clang either
    assert cli.main(["build", "--standalone", "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "cannot build standalone FMUs" in err[0] and "C compiler" in err[0], err
    assert not (tmp_path / "out").exists() or not list((tmp_path / "out").iterdir())


def test_export_ssp_standalone_puts_the_standalone_fmus_in_the_archive(standalone_fmus, tmp_path):
    from quadfmu import cli
    out = tmp_path / "lemniscate.ssp"
    assert cli.main(["export-ssp", str(LEMNISCATE), "--standalone", "--out", str(out)]) == 0
    with zipfile.ZipFile(out) as zf:
        fmus = [n for n in zf.namelist() if n.startswith("resources/") and n.endswith(".fmu")]
        assert len(fmus) == len(FLIGHT), fmus
        for n in fmus:
            # the archive's copy of each FMU (its start values set to the scenario's) carries
            # the standalone build's runtime, file for file
            model = Path(n).stem.split("_", 1)[0]
            with zipfile.ZipFile(io.BytesIO(zf.read(n))) as inner, \
                    zipfile.ZipFile(standalone_fmus[model]) as built:
                rt = [m for m in built.namelist() if f"/{runtime.FOLDER}/" in m and not m.endswith("/")]
                assert rt, model
                for m in rt:
                    assert inner.read(m) == built.read(m), (n, m)


def test_a_preloaded_libpython_is_started_isolated_with_the_runtime_or_named_if_another_version(
        namespace, standalone_fmus, probe, poison, tmp_path):
    """A host started with LD_PRELOAD of a libpython runs no interpreter yet: the loader starts
    that one, isolated, with the FMU's runtime when it is the runtime's version; another
    version fails with one message naming it (a second libpython in one process cannot work)."""
    import glob
    import sys
    from fmpy import read_model_description
    src = standalone_fmus["QuadPlant"]
    md = read_model_description(str(src), validate=False)
    d = tmp_path / "fmu"
    with zipfile.ZipFile(src) as zf:
        zf.extractall(d)
    cmd = [probe, d / "binaries" / "linux64" / f"{md.coSimulation.modelIdentifier}.so", (d / "resources").as_uri(),
           md.guid]
    own = next((d / "resources" / runtime.FOLDER).glob("libpython3*.so*"))
    p = hidden_python.run(cmd, poison=poison, env_extra={"LD_PRELOAD": str(own)}, timeout=60)
    assert p.returncode == 0 and "instantiate ok" in p.stdout.splitlines(), p.stdout + p.stderr
    other = [f for f in glob.glob(str(Path(sys.base_prefix).parent / "3.1*" / "lib" / "libpython3.*.so.1.0"))
             if f"libpython3.{sys.version_info[1]}." not in f]
    if not other:
        pytest.skip("no libpython of another CPython 3.1x version next to this one")
    p = subprocess.run([str(c) for c in cmd], env={"PATH": "/usr/bin:/bin", "LD_PRELOAD": other[0]},
                       capture_output=True, text=True, timeout=60)
    logs = [l for l in p.stdout.splitlines() if l.startswith("log ")]
    assert p.returncode == 0 and "instantiate failed" in p.stdout.splitlines(), p.stdout + p.stderr
    assert len(logs) == 1 and "not the version of this FMU's bundled Python" in logs[0], logs
