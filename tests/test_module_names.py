"""FMUs of different builds in one process each run their own code.

All Python FMUs of a process share one interpreter and one ``sys.modules``. A second build
of QuadPlant is made from a copy of the source tree whose plant integrates with 1.5 g
(one constant changed in the copy's ``plant/dynamics.py``). Loaded together with the
project's QuadPlant, in one fmpy process and in one C host process, each falls as it falls
when loaded alone in a fresh process, bit for bit: the patched one 1.5 times as far (free
fall from rest, no ground, no thrust: z(t) = g t^2 / 2 up to the integrator's rounding).
"""
from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest

from quadfmu.fmus import build

ROOT = Path(__file__).resolve().parent.parent
N_STEPS, H = 60, 0.01
ORIGINAL = "        return (b[0], b[1], self.g + b[2])\n"
PATCHED = "        return (b[0], b[1], 1.5 * self.g + b[2])\n"


def _patched_build(tmp: Path, standalone: bool = False) -> tuple[Path, str]:
    """QuadPlant built from a copy of the tree with 1.5 g: (the .fmu, its package name)."""
    src = tmp / "src" / "quadfmu"
    shutil.copytree(ROOT / "app", src, ignore=shutil.ignore_patterns("__pycache__"))
    for folder in ("paper", "plant", "controllers", "fmus"):
        shutil.copytree(ROOT / folder, src / folder, ignore=shutil.ignore_patterns("__pycache__", "*.so"))
    dyn = src / "plant" / "dynamics.py"
    text = dyn.read_text()
    assert text.count(ORIGINAL) == 1, "the plant's gravity line moved; update the patch"
    dyn.write_text(text.replace(ORIGINAL, PATCHED))
    code = ("import sys; sys.path.insert(0, sys.argv[1]); import quadfmu\n"
            "assert quadfmu.__file__.startswith(sys.argv[1]), quadfmu.__file__\n"
            "from quadfmu.fmus import build\n"
            "build.build_all(sys.argv[2], names=['QuadPlant'], pure=True, standalone=sys.argv[3] == '1')\n"
            "print(build.package_name())\n")
    env = dict(os.environ, QUADFMU_PURE="1")
    p = subprocess.run([sys.executable, "-c", code, str(tmp / "src"), str(tmp / "out"), "1" if standalone else "0"],
                       capture_output=True, text=True, env=env, cwd=tmp, timeout=600)
    assert p.returncode == 0, p.stderr[-2000:]
    package = p.stdout.split()[-1]
    assert package != build.package_name()
    return tmp / "out" / "QuadPlant.fmu", package


@pytest.fixture(scope="module")
def two_plants(tmp_path_factory, quad_fmus):
    """(the project's QuadPlant, the patched copy's QuadPlant, the copy's package name)."""
    fmu, package = _patched_build(tmp_path_factory.mktemp("patched-tree"))
    return quad_fmus["QuadPlant"], fmu, package


_FLY = r"""
import json, sys
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave
N, H = int(sys.argv[1]), float(sys.argv[2])
plants = []
for i, path in enumerate(sys.argv[3:]):
    md = read_model_description(path)
    vr = {v.name: v.valueReference for v in md.modelVariables}
    s = FMU2Slave(guid=md.guid, unzipDirectory=extract(path), modelIdentifier=md.coSimulation.modelIdentifier,
                  instanceName=f"plant{i}")
    s.instantiate()
    s.setupExperiment(startTime=0.0)
    s.setBoolean([vr["ground"]], [False])
    s.enterInitializationMode()
    s.exitInitializationMode()
    plants.append((s, vr["p_z"]))
z = [[] for _ in plants]
for k in range(N):
    for j, (s, pz) in enumerate(plants):          # interleaved: both live in one interpreter
        s.doStep(k * H, H)
        z[j].append(s.getReal([pz])[0])
for s, _ in plants:
    s.terminate()
    s.freeInstance()
print(json.dumps(z))
"""


def _fly_fmpy(*fmus):
    p = subprocess.run([sys.executable, "-c", _FLY, str(N_STEPS), repr(H), *map(str, fmus)], capture_output=True,
                       text=True, timeout=300)
    assert p.returncode == 0, p.stderr[-2000:]
    return [np.array(z) for z in json.loads(p.stdout)]


def _check(alone_a, alone_b, together_a, together_b):
    t = H * np.arange(1, N_STEPS + 1)
    # each build's own code, bit for bit as when it is alone in its process
    assert together_a.tobytes() == alone_a.tobytes()
    assert together_b.tobytes() == alone_b.tobytes()
    # and they are two different models: free fall with g and with 1.5 g (NED, z down)
    from quadfmu import paper
    assert np.allclose(alone_a, paper.G * t ** 2 / 2, rtol=1e-9, atol=1e-12)
    assert np.allclose(alone_b, 1.5 * paper.G * t ** 2 / 2, rtol=1e-9, atol=1e-12)


def test_two_builds_in_one_fmpy_process_each_run_their_own_code(two_plants):
    a, b, _ = two_plants
    (alone_a,), (alone_b,) = _fly_fmpy(a), _fly_fmpy(b)
    together_a, together_b = _fly_fmpy(a, b)
    _check(alone_a, alone_b, together_a, together_b)
    together_b2, together_a2 = _fly_fmpy(b, a)                 # whichever is loaded first
    _check(alone_a, alone_b, together_a2, together_b2)


def _plan(fmus, path: Path, unzip: Path):
    from fmpy import read_model_description
    lines = ["quadfmu-c-host-plan 2", f"step_size {H!r}", "start_time 0.0", f"stop_time {N_STEPS * H!r}",
             f"n_steps {N_STEPS}", "algorithm gauss-seidel"]
    for i, fmu in enumerate(fmus):
        md = read_model_description(str(fmu), validate=False)
        vr = {v.name: v.valueReference for v in md.modelVariables}
        d = unzip / str(i)
        with zipfile.ZipFile(fmu) as zf:
            zf.extractall(d)
        lines.append(f"fmu {i} plant{i} {md.coSimulation.modelIdentifier} {md.guid} {d}")
        lines.append(f"param {i} B {vr['ground']} 0")
        lines.append(f"record {i} R {vr['p_z']} plant{i}.p_z")
    order = " ".join(str(i) for i in range(len(fmus)))
    lines += [f"order {order}", f"init_order {order}"]
    path.write_text("\n".join(lines) + "\n")


def _fly_c(host, fmus, tmp: Path, hidden: bool = False):
    tmp.mkdir(parents=True, exist_ok=True)
    _plan(fmus, tmp / "plan.txt", tmp / "unzip")
    cmd = [str(host), str(tmp / "plan.txt"), str(tmp / "out.csv")]
    if hidden:
        from tests import hidden_python
        p = hidden_python.run(cmd, timeout=300)
    else:
        p = subprocess.run(cmd, env={"PATH": "/usr/bin:/bin"}, capture_output=True, text=True, timeout=300)
    assert p.returncode == 0, p.stderr[-2000:]
    data = np.loadtxt(tmp / "out.csv", delimiter=",", skiprows=1, ndmin=2)
    return [data[1:, 1 + i] for i in range(len(fmus))]          # row 0 is t = 0


@pytest.mark.interop
def test_two_builds_in_one_c_host_process_each_run_their_own_code(two_plants, tmp_path_factory, tmp_path):
    from quadfmu.fmus import loader
    from tests.test_c_host import _compile
    a, b, _ = two_plants
    if not (loader.installed(a) and loader.installed(b)):
        pytest.skip("the FMUs were built without quadfmu's loader (no C compiler)")
    host = _compile(tmp_path_factory, "fmi_host.c", "fmi_host")
    (alone_a,), (alone_b,) = _fly_c(host, [a], tmp_path / "a"), _fly_c(host, [b], tmp_path / "b")
    together_a, together_b = _fly_c(host, [a, b], tmp_path / "ab")
    _check(alone_a, alone_b, together_a, together_b)
    # the C host (the FMU's own compiled or pure modules) and fmpy agree bit for bit
    (fmpy_a,), (fmpy_b,) = _fly_fmpy(a), _fly_fmpy(b)
    assert alone_a.tobytes() == fmpy_a.tobytes() and alone_b.tobytes() == fmpy_b.tobytes()


@pytest.mark.interop
@pytest.mark.slow
def test_two_standalone_builds_in_one_c_host_with_no_python_each_run_their_own_code(tmp_path_factory, tmp_path):
    """The same with both QuadPlants built --standalone and every Python of the machine hidden:
    the second FMU's runtime joins the first one's interpreter, and each runs its own code."""
    from quadfmu.fmus.loader import runtime
    from tests import hidden_python
    from tests.test_c_host import _compile
    why = hidden_python.available() or (None if runtime.plan()[0] else runtime.plan()[1])
    if why:
        pytest.skip(why)
    a = build.ensure_built(standalone=True)["QuadPlant"]
    b, _ = _patched_build(tmp_path_factory.mktemp("patched-standalone"), standalone=True)
    host = _compile(tmp_path_factory, "fmi_host.c", "fmi_host")
    (alone_a,), (alone_b,) = _fly_c(host, [a], tmp_path / "a", True), _fly_c(host, [b], tmp_path / "b", True)
    together_a, together_b = _fly_c(host, [a, b], tmp_path / "ab", True)
    _check(alone_a, alone_b, together_a, together_b)
    together_b2, together_a2 = _fly_c(host, [b, a], tmp_path / "ba", True)
    _check(alone_a, alone_b, together_a2, together_b2)
