"""quadfmu's loader (fmus/loader/fmi2_loader.c) serves gets and sets in C, calls do_step itself and
keeps one Python thread state per host thread; it must answer every call as pythonfmu's own
library does.

* The same random call sequences (initialization, gets and sets of every type, value references
  out of range or of another type, fixed parameters set after initialization, NaN and infinite
  inputs, bad step sizes, status queries, FMU states, logging categories, resets) on an FMU built
  with the loader and on the same FMU as pythonfmu builds it, both loaded in this process: every
  call returns the same status, the same values and logs the same messages.
* A C host pays for no thread state per call: the C host's mmap/munmap count does not grow with
  the number of steps (strace).
* Two host threads, each with its own instances, and instances handed from thread to thread
  every few steps fly the lemniscate bit for bit as one thread does, and valgrind finds no error
  up to the exit.
"""
from __future__ import annotations

import ctypes
import math
import random
import re
import subprocess
import zipfile
from pathlib import Path

import pytest

from quadfmu.fmus import build, loader
from quadfmu.interop import c_host
from quadfmu.interop.compliance.host import Library
from tests.conftest import require_tool
from tests.test_c_host import host  # noqa: F401 (fixture)

pytestmark = pytest.mark.interop

ROOT = Path(__file__).resolve().parent.parent
LEMNISCATE = ROOT / "scenarios" / "lemniscate.toml"
#: a controller (outputs follow inputs in initialization mode), a plant and the Integer/Boolean source
COMPARED = ("QuadPositionController", "QuadPlant", "QuadSequencer")


@pytest.fixture(scope="module")
def loaded_fmus(quad_fmus):
    missing = [n for n in COMPARED if not loader.installed(quad_fmus[n])]
    if missing:
        pytest.skip(f"the FMUs were built without quadfmu's loader (no C compiler): {', '.join(missing)}")
    return quad_fmus


@pytest.fixture(scope="module")
def libraries(loaded_fmus, tmp_path_factory):
    """name -> (the loader's library, pythonfmu's own library) of the same FMU, in this process."""
    from fmpy import read_model_description
    plain = build.build_all(tmp_path_factory.mktemp("plain"), names=list(COMPARED), loader=False)
    out = {}
    for name in COMPARED:
        pair = []
        for kind, path in (("loader", loaded_fmus[name]), ("pythonfmu", plain[name])):
            d = tmp_path_factory.mktemp(f"{name}-{kind}")
            with zipfile.ZipFile(path) as zf:
                zf.extractall(d)
            lib = Library(str(d), read_model_description(str(path), validate=False))
            for fn, res in (("fmi2GetRealStatus", ctypes.c_double), ("fmi2GetBooleanStatus", ctypes.c_int)):
                f = lib.dll[fn]
                f.argtypes, f.restype = [ctypes.c_void_p, ctypes.c_int, ctypes.POINTER(res)], ctypes.c_int
                lib.f[fn] = f
            pair.append((lib, str(d)))
        out[name] = pair
    return out


def _sequence(md, rng: random.Random, n: int) -> list[tuple]:
    """A call sequence: initialization (with gets and sets in initialization mode), then n calls."""
    by = {}
    for v in md.modelVariables:
        by.setdefault((v.causality, "Integer" if v.type == "Enumeration" else v.type), []).append(v.valueReference)
    every = {t: sorted(vr for (c, tt), vrs in by.items() if tt == t for vr in vrs)
             for t in ("Real", "Integer", "Boolean")}
    inputs = {t: by.get(("input", t), []) for t in ("Real", "Integer", "Boolean")}
    fixed = [(t, vr) for (c, t), vrs in by.items() if c == "parameter" and t != "String" for vr in vrs]
    n_vars = len(md.modelVariables)

    def value(t):
        if t == "Real":
            return rng.choice([rng.uniform(-2.0, 2.0), rng.uniform(-2.0, 2.0), 0.0, math.nan, math.inf, -math.inf])
        return rng.choice([0, 1, 2, -1, 7]) if t == "Integer" else rng.random() < 0.5

    def refs(t):
        pool = every[t] or [0]
        vrs = rng.sample(pool, min(len(pool), rng.randint(1, 6)))
        if rng.random() < 0.15:           # out of range, or a variable of another type
            vrs.insert(rng.randrange(len(vrs) + 1), rng.choice([n_vars + 3, 2 ** 31 + 5, rng.choice(
                [vr for tt, v in every.items() if tt != t for vr in v] or [n_vars])]))
        return vrs

    def some_call():
        r = rng.random()
        kinds = [t for t in ("Real", "Integer", "Boolean") if every[t]]
        t = rng.choice(kinds)
        if r < 0.25 and any(inputs.values()):
            t = rng.choice([k for k in kinds if inputs[k]])
            vrs = rng.sample(inputs[t], min(len(inputs[t]), rng.randint(1, 8)))
            return ("set", t, vrs, [value(t) for _ in vrs])
        if r < 0.45:
            return ("get", t, refs(t))
        if r < 0.5:
            vrs = refs(t)
            return ("set", t, vrs, [value(t) for _ in vrs])
        if r < 0.53 and fixed:
            t, vr = rng.choice(fixed)
            return ("set", t, [vr], [value(t)])
        if r < 0.8:
            return ("step", rng.choice([0.01] * 12 + [0.0, -0.01, math.nan, 0.02]))
        if r < 0.85:
            return ("status", rng.choice([2, 0, 3]), rng.choice([3, 0]))
        if r < 0.9:
            return ("state", rng.choice(["get", "set", "set"]))
        if r < 0.94:
            return ("debug", rng.random() < 0.8, rng.choice([[], ["logStatusError"], ["logStatusWarning", "logAll"]]))
        if r < 0.96:
            return ("reset",)
        return ("get", t, [])

    calls = [("setup",)]
    for _ in range(rng.randint(0, 3)):    # before initialization: start values, and any other call
        calls.append(some_call())
    calls.append(("enter",))
    for _ in range(rng.randint(0, 4)):    # in initialization mode, where outputs follow the inputs
        calls.append(rng.choice([("get", "Real", refs("Real")), some_call()]))
    calls.append(("exit",))
    for _ in range(n):
        c = some_call()
        calls.append(c)
        if c[0] == "reset":
            calls += [("setup",), ("enter",), ("exit",)]
    return calls


def _canon(x):
    if isinstance(x, float) and math.isnan(x):
        return "nan"
    return x


def _execute(lib: Library, folder: str, calls: list[tuple]) -> list[tuple]:
    """Run the calls on a fresh instance; per call (status, values, messages logged meanwhile)."""
    inst = lib.instantiate("same")
    out, states, t = [], [], 0.0
    try:
        for call in calls:
            mark = inst.mark()
            kind, values = call[0], None
            if kind == "setup":
                st = inst.setup(0.0, 60.0)
            elif kind == "enter":
                st = inst.enter()
            elif kind == "exit":
                st = inst.exit()
            elif kind == "reset":
                st = inst.reset()
                t = 0.0
            elif kind == "set":
                st = inst.set(call[1], call[2], call[3])
            elif kind == "get":
                st, values = inst.get(call[1], call[2])
                values = [_canon(v) for v in values]
            elif kind == "step":
                st = inst.do_step(t, call[1])
                if st <= 1:
                    t += call[1]
            elif kind == "status":
                real, boolean = ctypes.c_double(), ctypes.c_int()
                st = (lib.f["fmi2GetRealStatus"](inst.comp, call[1], ctypes.byref(real)),
                      lib.f["fmi2GetBooleanStatus"](inst.comp, call[2], ctypes.byref(boolean)))
                values = [_canon(real.value), boolean.value]
            elif kind == "state":
                if call[1] == "get":
                    st, s = inst.get_state()
                    states.append(s)
                elif states:
                    st = inst.set_state(states[-1])
                else:
                    st = None
            else:
                cats = call[2]
                arr = (ctypes.c_char_p * len(cats))(*[c.encode() for c in cats]) if cats else None
                st = lib.f["fmi2SetDebugLogging"](inst.comp, 1 if call[1] else 0, len(cats), arr)
            messages = [(s, c, m.replace(folder, "<fmu>")) for s, c, m in inst.log[mark:]]
            out.append((call, st, values, messages))
        for s in states:
            inst.free_state(s)
    finally:
        inst.free()
    return out


@pytest.mark.parametrize("name", COMPARED)
def test_the_loader_answers_every_call_as_pythonfmu_does(libraries, name):
    (fast, fast_dir), (plain, plain_dir) = libraries[name]
    rng = random.Random(f"same answers {name}")
    n_sequences, n_calls = 25, 60
    compared = 0
    for i in range(n_sequences):
        calls = _sequence(fast.md, rng, n_calls)
        a, b = _execute(fast, fast_dir, calls), _execute(plain, plain_dir, calls)
        for k, (x, y) in enumerate(zip(a, b)):
            assert x == y, f"sequence {i}, call {k}: the loader gave {x[1:]}, pythonfmu {y[1:]} for {x[0]}"
        compared += len(a)
    print(f"\n{name}: {compared} calls, the same statuses, values and messages")


def _plan(fmus, tmp_path, n_steps):
    c_host.write_plan(LEMNISCATE, fmus, "gauss-seidel", tmp_path / "plan.txt", tmp_path / "unzip", n_steps=n_steps)
    return tmp_path / "plan.txt"


def test_a_c_host_makes_no_thread_state_per_call(host, loaded_fmus, tmp_path):
    """pythonfmu alone builds and deletes a thread state (an mmap and a munmap) at every call from a
    host thread; with the loader, 400 steps (6000 calls) cost the process as many as 100."""
    strace = require_tool("strace", "apt-get install strace")
    exe = host
    counts = {}
    for n in (100, 400):
        plan = _plan(loaded_fmus, tmp_path / str(n), n)
        p = subprocess.run([strace, "-f", "-c", "-e", "trace=mmap,munmap", str(exe), str(plan),
                            str(tmp_path / f"{n}.csv")], env=c_host.CLEAN_ENV, capture_output=True, text=True,
                           timeout=300)
        assert p.returncode == 0, p.stderr[-2000:]
        counts[n] = {m.group(2): int(m.group(1)) for m in re.finditer(r"^\s*[\d.]+\s+[\d.]+\s+\d+\s+(\d+)\s+(?:\d+\s+)?(\w+)$",
                                                                      p.stderr, re.M)}
    grown = {call: counts[400].get(call, 0) - counts[100].get(call, 0) for call in ("mmap", "munmap")}
    print(f"\nmmap/munmap over 100 and 400 steps: {counts[100]}, {counts[400]}")
    assert counts[100].get("mmap", 0) > 0, counts
    assert max(grown.values()) <= 30, f"300 more steps made {grown} more calls"


def test_two_threads_and_instances_moved_between_threads_fly_as_one_thread(host, loaded_fmus, tmp_path):
    plan = _plan(loaded_fmus, tmp_path, 1500)
    exe = host
    runs = {"one": [], "two": ["--threads", "2"], "handoff": ["--handoff", "7"],
            "both": ["--threads", "2", "--handoff", "50"]}
    for label, options in runs.items():
        p = subprocess.run([str(exe), *options, str(plan), str(tmp_path / f"{label}.csv")], env=c_host.CLEAN_ENV,
                           capture_output=True, text=True, timeout=300)
        assert p.returncode == 0 and p.stderr == "", (label, p.stderr[-2000:])
    one = (tmp_path / "one.csv").read_bytes()
    assert one.count(b"\n") == 1502
    for name in ("two.csv", "two.csv.1", "handoff.csv", "both.csv", "both.csv.1"):
        assert (tmp_path / name).read_bytes() == one, name


def test_valgrind_finds_no_error_with_two_threads_and_instances_moved_between_threads(host, loaded_fmus, tmp_path):
    """Two copies of the lemniscate's five FMUs, each initialized on a thread of its own and then
    stepped on a new thread every 3 steps (the thread states made at each thread's first call
    and dropped at its end), under valgrind memcheck, exit included."""
    valgrind = require_tool("valgrind", "apt-get install valgrind")
    plan = _plan(loaded_fmus, tmp_path, 9)
    exe = host
    p = subprocess.run([valgrind, "--error-exitcode=99", "--error-limit=no", str(exe), "--threads", "2",
                        "--handoff", "3", str(plan), str(tmp_path / "out.csv")], env=c_host.CLEAN_ENV,
                       capture_output=True, text=True, timeout=600)
    summary = [line for line in p.stderr.splitlines() if "ERROR SUMMARY" in line]
    assert p.returncode == 0, "\n".join(summary + p.stderr.splitlines()[-40:])
    assert summary and " 0 errors" in summary[-1], summary
    assert (tmp_path / "out.csv").read_bytes() == (tmp_path / "out.csv.1").read_bytes()
