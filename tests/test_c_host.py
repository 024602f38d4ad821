"""quadfmu's C host (quadfmu/interop/c_host/fmi_host.c), compiled with gcc against the FMI 2.0
headers that fmpy ships, loads the FMUs with dlopen as Simulink or OpenModelica do, in a clean
environment (``env -i PATH=/usr/bin:/bin``: no LD_PRELOAD, PYTHONHOME or PYTHONPATH).

It has no event logic: the lemniscate's arming and mode switches come from the sequencer
FMU, whose Integer and Boolean outputs it connects like the Real ones. It must reproduce
our orchestrator (fmpy) bit for bit over the whole lemniscate, run every
FMU alone and eight in one process (the split loop and the baselines), and exit normally with code 0 every time: the host
frees its instances, unloads the libraries and returns from main (an abort at exit, 134,
is a crash even after a complete run). The FMUs' loader is what makes the clean
environment work; FMUs built without it need the environment of ``quadfmu host-env
--preload``.
"""
from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from quadfmu.fmus import build, loader
from quadfmu import cli
from quadfmu.interop import hostenv
from quadfmu.orchestrator import run_scenario
from tests.conftest import require_tool
from quadfmu.interop import c_host
from quadfmu.interop.c_host import write_plan, write_single_plan

pytestmark = pytest.mark.interop

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
LEMNISCATE = ROOT / "scenarios" / "lemniscate.toml"
# the split loop (position and attitude controllers as two FMUs): the position controller's
# baselines follow its instance "controller"
LEMNISCATE_SPLIT = ROOT / "scenarios" / "lemniscate-split.toml"
CLEAN = {"PATH": "/usr/bin:/bin"}
BASELINES = ("QuadPositionNested", "QuadPositionComponentwise", "QuadPositionComponentwiseRobust")


def _compile(tmp_path_factory, source, name):
    """A C program of tests/c_host, or (``fmi_host.c``) quadfmu's C host, compiled with gcc."""
    gcc = require_tool("gcc", "apt-get install gcc")
    if source == "fmi_host.c":
        return c_host.compile_host(tmp_path_factory.mktemp(name))
    exe = tmp_path_factory.mktemp(name) / name
    p = subprocess.run([gcc] + c_host.FLAGS + [f"-I{c_host.headers()}", "-o", str(exe), str(HERE / "c_host" / source),
                        "-ldl"], capture_output=True, text=True)
    assert p.returncode == 0, p.stderr
    return exe


@pytest.fixture(scope="module")
def host(tmp_path_factory):
    return _compile(tmp_path_factory, "fmi_host.c", "fmi_host")


@pytest.fixture(scope="module")
def probe(tmp_path_factory):
    return _compile(tmp_path_factory, "fmi_probe.c", "fmi_probe")


@pytest.fixture(scope="module")
def loaded_fmus(quad_fmus):
    """The project's FMUs, which a C host can load only with quadfmu's loader inside."""
    paths = quad_fmus
    missing = [n for n, p in paths.items() if not loader.installed(p)]
    if missing:
        pytest.skip(f"the FMUs were built without quadfmu's loader (no C compiler): {', '.join(missing)}")
    return paths


def run_host(host, plan, out, env_vars, timeout=300):
    return subprocess.run([str(host), str(plan), str(out)], env=env_vars, capture_output=True, text=True,
                          timeout=timeout)


def _load_csv(path):
    return np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)


@pytest.fixture(scope="module")
def fmpy_runs(loaded_fmus):
    out = {}
    for algorithm in ("gauss-seidel", "jacobi"):
        ref = run_scenario(LEMNISCATE, resolver=loaded_fmus, algorithm=algorithm, plots=False)
        assert ref.status == "completed", ref.message
        out[algorithm] = ref
    return out


@pytest.mark.parametrize("algorithm", ["gauss-seidel", "jacobi"])
def test_c_host_in_a_clean_environment_reproduces_fmpy_over_the_whole_run(host, loaded_fmus, fmpy_runs, algorithm,
                                                                          tmp_path):
    names = write_plan(LEMNISCATE, loaded_fmus, algorithm, tmp_path / "plan.txt", tmp_path / "unzip")
    p = run_host(host, tmp_path / "plan.txt", tmp_path / "out.csv", CLEAN)
    assert p.returncode == 0, p.stderr[-2000:]
    header = (tmp_path / "out.csv").read_text().split("\n", 1)[0].split(",")
    assert header == ["time"] + names
    data = _load_csv(tmp_path / "out.csv")
    ref = fmpy_runs[algorithm]
    assert data.shape == (len(ref.time), len(names) + 1)
    assert np.array_equal(data[:, 0], ref.time)
    diff = np.abs(data[:, 1:] - ref.exchanged)
    worst = int(np.argmax(diff.max(axis=0)))
    print(f"\nC host ({algorithm}, env -i) vs fmpy: largest difference {diff.max():.3g} ({names[worst]})")
    assert data[:, 1:].tobytes() == ref.exchanged.tobytes(), \
        f"largest difference {diff.max():.3g} in {names[worst]}"


def test_full_lemniscate_exits_0_every_time(host, loaded_fmus, tmp_path):
    """Two more whole flights (the test above flies two): exit code 0, nothing on stderr."""
    write_plan(LEMNISCATE, loaded_fmus, "gauss-seidel", tmp_path / "plan.txt", tmp_path / "unzip")
    codes = []
    for _ in range(2):
        p = run_host(host, tmp_path / "plan.txt", tmp_path / "out.csv", CLEAN)
        codes.append(p.returncode)
        assert p.stderr == "", p.stderr[-2000:]
    assert codes == [0, 0]


@pytest.mark.parametrize("name", list(build.SLAVES))
def test_each_fmu_alone_exits_0_every_time(host, loaded_fmus, name, tmp_path):
    """Each FMU alone in the process, start values as inputs, 100 steps, three times."""
    names = write_single_plan(loaded_fmus[name], tmp_path / "plan.txt", tmp_path / "unzip", 100)
    for _ in range(3):
        p = run_host(host, tmp_path / "plan.txt", tmp_path / "out.csv", CLEAN, timeout=60)
        assert p.returncode == 0, p.stderr[-2000:]
        data = _load_csv(tmp_path / "out.csv")
        assert data.shape == (101, len(names) + 1) and np.isfinite(data).all()


def test_all_eight_fmus_in_one_process_exit_0_every_time(host, loaded_fmus, tmp_path):
    """The split lemniscate's five FMUs plus the three baseline position controllers, which get
    the same inputs as ours (the sequencer's mode included), for 15 s, five times: exit 0; the
    lemniscate's signals are fmpy's bit for bit, and each baseline computes the same position
    error e_p from the same inputs as ours."""
    followers = {n: loaded_fmus[n] for n in BASELINES}
    names = write_plan(LEMNISCATE_SPLIT, loaded_fmus, "gauss-seidel", tmp_path / "plan.txt", tmp_path / "unzip",
                       n_steps=1500, followers=followers, follow="controller")
    ref = run_scenario(LEMNISCATE_SPLIT, resolver=loaded_fmus, algorithm="gauss-seidel", plots=False)
    assert ref.status == "completed", ref.message
    own = len(ref.names)
    for _ in range(5):
        p = run_host(host, tmp_path / "plan.txt", tmp_path / "out.csv", CLEAN)
        assert p.returncode == 0, p.stderr[-2000:]
    data = _load_csv(tmp_path / "out.csv")
    assert names[:own] == list(ref.names)
    assert data[:, 1:own + 1].tobytes() == ref.exchanged[:1501].tobytes()
    col = {n: i + 1 for i, n in enumerate(names)}
    for b in BASELINES:
        for axis in "xyz":
            assert np.array_equal(data[:, col[f"{b}.e_p_{axis}"]], data[:, col[f"controller.e_p_{axis}"]])
        assert np.isfinite(data[:, [col[n] for n in names if n.startswith(b)]]).all()


def test_valgrind_finds_no_memory_error_up_to_exit(host, loaded_fmus, tmp_path):
    """All eight FMUs for 5 steps under valgrind memcheck, exit included (pythonfmu's library
    alone reads freed memory in its exit-time destructor; the loader orders it)."""
    valgrind = require_tool("valgrind", "apt-get install valgrind")
    followers = {n: loaded_fmus[n] for n in BASELINES}
    write_plan(LEMNISCATE_SPLIT, loaded_fmus, "gauss-seidel", tmp_path / "plan.txt", tmp_path / "unzip", n_steps=5,
               followers=followers, follow="controller")
    p = subprocess.run([valgrind, "--error-exitcode=99", "--error-limit=no", str(host), str(tmp_path / "plan.txt"),
                        str(tmp_path / "out.csv")], env=CLEAN, capture_output=True, text=True, timeout=300)
    summary = [l for l in p.stderr.splitlines() if "ERROR SUMMARY" in l]
    assert p.returncode == 0, "\n".join(summary + p.stderr.splitlines()[-40:])
    assert summary and " 0 errors" in summary[-1], summary


def _bare_python():
    """A CPython >= 3.10 with a shared libpython that cannot import numpy, scipy or pythonfmu
    (from pyenv, or this interpreter's base): (prefix, libpython) or None."""
    prefixes = [sys.base_prefix]
    pyenv = shutil.which("pyenv")
    if pyenv:
        p = subprocess.run([pyenv, "versions", "--bare"], capture_output=True, text=True)
        for v in p.stdout.split():
            q = subprocess.run([pyenv, "prefix", v], capture_output=True, text=True)
            if q.returncode == 0 and q.stdout.strip():
                prefixes.append(q.stdout.strip())
    for prefix in prefixes:
        for minor in range(20, 9, -1):
            lib = Path(prefix) / "lib" / f"libpython3.{minor}.so.1.0"
            exe = Path(prefix) / "bin" / f"python3.{minor}"
            if not (lib.is_file() and exe.is_file()):
                continue
            code = ("import importlib.util as u, sys; "
                    "sys.exit(any(u.find_spec(m) for m in ('numpy', 'scipy', 'pythonfmu')))")
            if subprocess.run([str(exe), "-c", code], env=CLEAN).returncode == 0:
                return Path(prefix), lib
    return None


def test_c_host_flies_the_lemniscate_with_a_python_without_numpy_scipy_pythonfmu(host, loaded_fmus, fmpy_runs,
                                                                                tmp_path):
    """QUADFMU_PYTHON points the loader to a Python that has none of those packages: the FMUs
    need only the standard library and what they bundle. The process loads that libpython
    (LD_DEBUG shows it) and flies the whole lemniscate like fmpy (bit for bit on the same
    Python minor version; 3.12 and later sum floats with compensated summation)."""
    bare = _bare_python()
    if bare is None:
        pytest.skip("no CPython >= 3.10 without numpy, scipy and pythonfmu was found (pyenv or this base)")
    prefix, lib = bare
    names = write_plan(LEMNISCATE, loaded_fmus, "gauss-seidel", tmp_path / "plan.txt", tmp_path / "unzip")
    env = dict(CLEAN, QUADFMU_PYTHON=str(prefix), LD_DEBUG="files")
    p = run_host(host, tmp_path / "plan.txt", tmp_path / "out.csv", env)
    assert p.returncode == 0, p.stderr[-2000:]
    files = {l.split("file=", 1)[1].split()[0] for l in p.stderr.splitlines() if "file=" in l}
    assert {f for f in files if Path(f).name.startswith("libpython")} == {str(lib)}, files
    assert not [f for f in files if "site-packages" in f], files
    data = _load_csv(tmp_path / "out.csv")[:, 1:]
    ref = fmpy_runs["gauss-seidel"].exchanged
    scale = np.maximum(1.0, np.abs(ref).max(axis=0))
    rel = (np.abs(data - ref) / scale).max()
    print(f"\nC host with {lib.name} (no numpy/scipy/pythonfmu) vs fmpy on Python "
          f"{sys.version_info[0]}.{sys.version_info[1]}: largest relative difference {rel:.2g}")
    assert len(names) == ref.shape[1]
    if lib.name == f"libpython{sys.version_info[0]}.{sys.version_info[1]}.so.1.0":
        assert data.tobytes() == ref.tobytes()
    else:
        assert rel <= 1e-9


def test_the_loader_exports_every_fmi2_function_and_answers_without_python(probe, loaded_fmus, tmp_path):
    """All 34 FMI 2.0 co-simulation functions are exported; fmi2GetVersion and
    fmi2GetTypesPlatform answer before any instance exists; with QUADFMU_PYTHON pointing
    nowhere, fmi2Instantiate returns NULL and logs one message naming the variable, and the
    host goes on (exit 0)."""
    import zipfile
    for name, path in loaded_fmus.items():
        d = tmp_path / name
        with zipfile.ZipFile(path) as zf:
            zf.extractall(d)
        from fmpy import read_model_description
        md = read_model_description(str(path), validate=False)
        lib = d / "binaries" / "linux64" / f"{md.coSimulation.modelIdentifier}.so"
        env = dict(CLEAN, QUADFMU_PYTHON=str(tmp_path / "no-python-here"))
        p = subprocess.run([str(probe), str(lib), (d / "resources").as_uri(), md.guid], env=env,
                           capture_output=True, text=True, timeout=60)
        lines = p.stdout.splitlines()
        assert p.returncode == 0, p.stdout + p.stderr
        assert "exported 34/34" in lines and "version 2.0" in lines and "platform default" in lines
        assert "instantiate failed" in lines
        logs = [l for l in lines if l.startswith("log ")]
        assert len(logs) == 1 and "QUADFMU_PYTHON" in logs[0] and logs[0].startswith("log 3 "), logs


@pytest.fixture(scope="module")
def plain_fmus(tmp_path_factory):
    """The FMUs as pythonfmu builds them, without quadfmu's loader."""
    return build.build_all(tmp_path_factory.mktemp("plain-fmus"), names=list(build.SLAVES), loader=False)


def test_without_the_loader_a_clean_host_cannot_load_them_and_host_env_preload_fixes_it(host, plain_fmus,
                                                                                      tmp_path):
    try:
        env = hostenv.host_env(preload=True)
    except hostenv.HostEnvError as e:
        pytest.skip(str(e))
    write_plan(LEMNISCATE, plain_fmus, "jacobi", tmp_path / "plan.txt", tmp_path / "unzip", n_steps=20)
    p = run_host(host, tmp_path / "plan.txt", tmp_path / "out.csv", CLEAN)
    assert p.returncode == 4, p.stderr
    assert "undefined symbol" in p.stderr
    p = run_host(host, tmp_path / "plan.txt", tmp_path / "out.csv", env.apply(CLEAN))
    assert p.returncode == 0, p.stderr[-2000:]


def test_host_env_cli(capsys):
    parser = cli.build_parser()
    args = parser.parse_args(["host-env", "--format", "json"])
    assert args._handler(args) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["environment"] == {"QUADFMU_PYTHON": sys.base_prefix}
    lib = Path(data["libpython"])
    assert lib.is_file() and lib.name.startswith(f"libpython{sys.version_info[0]}.{sys.version_info[1]}")
    args = parser.parse_args(["host-env", "--preload", "--format", "json"])
    assert args._handler(args) == 0
    variables = json.loads(capsys.readouterr().out)["environment"]
    preload = "DYLD_INSERT_LIBRARIES" if sys.platform == "darwin" else "LD_PRELOAD"
    assert variables == {preload: str(lib), "PYTHONHOME": sys.base_prefix}
    args = parser.parse_args(["host-env"])
    assert args._handler(args) == 0
    assert f"export QUADFMU_PYTHON={sys.base_prefix}" in capsys.readouterr().out


def test_host_env_preload_settings_start_this_python(tmp_path):
    """The base interpreter, given only the printed PYTHONHOME, finds its standard library
    (the FMUs need nothing else)."""
    env = hostenv.host_env(preload=True)
    base = getattr(sys, "_base_executable", None) or sys.executable
    clean = dict(CLEAN, **{k: v for k, v in env.variables().items() if k != env.preload_var})
    p = subprocess.run([base, "-c", "import math, json, sys; print(sys.prefix)"], env=clean,
                       capture_output=True, text=True)
    assert p.returncode == 0, p.stderr
    assert p.stdout.strip() == sys.base_prefix


#: the independent checkers FMUComplianceChecker (fmuCheck.linux64) and Reference-FMUs' fmusim,
#: prebuilt; not project dependencies
TOOLS = Path(os.environ.get("QUADFMU_TOOLS", ROOT.parent / "shared" / "tools"))


#: the Debian packages a checker links against (FMUComplianceChecker is static)
TOOL_LIBRARIES = {"fmusim": "apt-get install libxml2 libminizip1 libsundials-cvode6"}


def _tool(name):
    """The checker's path; the calling test is skipped, in one line, when it is absent or
    cannot start (a shared library missing)."""
    exe = TOOLS / name
    if not exe.is_file():
        pytest.skip(f"{name} is not in {TOOLS}: build FMUComplianceChecker and Reference-FMUs' fmusim "
                    f"and set QUADFMU_TOOLS to their folder")
    p = subprocess.run([str(exe), "-h"] if name == "fmuCheck.linux64" else [str(exe), "--help"], env=CLEAN,
                       capture_output=True, text=True)
    if "error while loading shared libraries" in p.stderr:
        hint = TOOL_LIBRARIES.get(name, "")
        pytest.skip(f"{name} cannot start here: {p.stderr.strip().splitlines()[-1]}"
                    + (f" (install: {hint})" if hint else ""))
    return exe


@pytest.mark.parametrize("name", list(build.SLAVES))
def test_independent_checkers_run_each_fmu_in_a_clean_environment_and_agree(loaded_fmus, name, tmp_path):
    """FMUComplianceChecker (FMI Library) and fmusim (Reference-FMUs), both started with
    env -i: exit code 0, no warning or error from the checker, and the same outputs
    (inputs at their start values, 2 s at 10 ms)."""
    fmucheck, fmusim = _tool("fmuCheck.linux64"), _tool("fmusim")
    p = subprocess.run([str(fmucheck), "-h", "0.01", "-s", "2", "-o", str(tmp_path / "fc.csv"), "-e",
                        str(tmp_path / "fc.log"), str(loaded_fmus[name])], env=CLEAN, capture_output=True, text=True,
                       timeout=120)
    log = (tmp_path / "fc.log").read_text(errors="replace")
    assert p.returncode == 0, log[-2000:]
    assert "\t0 Warning(s)" in log and "\t0 Error(s)" in log, log[-500:]
    q = subprocess.run([str(fmusim), "--interface-type", "cs", "--stop-time", "2", "--output-interval", "0.01",
                        "--output-file", str(tmp_path / "fs.csv"), str(loaded_fmus[name])], env=CLEAN,
                       capture_output=True, text=True, timeout=120)
    assert q.returncode == 0, q.stderr[-2000:]
    a = np.genfromtxt(tmp_path / "fc.csv", delimiter=",", names=True)
    b = np.genfromtxt(tmp_path / "fs.csv", delimiter=",", names=True)
    assert a.dtype.names == b.dtype.names and len(a) == len(b) == 201
    # the two hosts count time differently (last bits); the FMUs' outputs are identical, except
    # where they are full-precision numbers (the sensors' noise: fmusim writes 16 significant
    # digits, fmuCheck 17) or depend on the step the host passes (the sensors' velocity estimate
    # divides by it): there they agree to 1e-14 of max(1, max |x|)
    assert np.abs(a["time"] - b["time"]).max() <= 1e-12
    for col in a.dtype.names[1:]:
        scale = max(1.0, float(np.abs(a[col]).max()))
        assert np.array_equal(a[col], b[col]) or (
            name == "QuadSensors" and np.abs(a[col] - b[col]).max() <= 1e-14 * scale), col
