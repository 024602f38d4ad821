"""The native counterparts (quadfmu.interop.counterparts): C FMUs that take the place of quadfmu's
plant and attitude controller. The shared checker passes on each in a host without Python; the C
attitude law agrees with controllers/attitude.py for random admissible inputs (two independent
implementations of (57)-(73)); the C plant, through the conventions adapter, flies an open-loop
manoeuvre as quadfmu's plant does; and each model description says what its binary does."""
from __future__ import annotations

import math
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from quadfmu import paper
from quadfmu.counterparts import Native, compare_attitude, compare_plant
from quadfmu.interop import counterparts as cp

pytestmark = pytest.mark.interop

ROOT = Path(__file__).resolve().parent.parent
TOOLS = Path(os.environ.get("QUADFMU_TOOLS", ROOT.parent / "shared" / "tools"))
CLEAN = {"PATH": "/usr/bin:/bin"}
H = 0.01


@pytest.fixture(scope="module")
def counterparts(tmp_path_factory):
    try:
        return cp.build_all(tmp_path_factory.mktemp("counterparts"))
    except cp.CounterpartUnavailable as e:
        pytest.skip(str(e))


def vec(name, n, first=1):
    return [f"{name}[{i}]" for i in range(first, first + n)]


# --------------------------------------------------------------------------- the checker


def _fmucheck():
    exe = TOOLS / "fmuCheck.linux64"
    if not exe.is_file():
        pytest.skip(f"fmuCheck.linux64 is not in {TOOLS}: set QUADFMU_TOOLS to the folder of FMUComplianceChecker")
    return exe


@pytest.mark.parametrize("name", list(cp.COUNTERPARTS))
def test_the_compliance_checker_passes_each_counterpart_with_no_python_in_the_environment(counterparts, name,
                                                                                       tmp_path):
    """FMUComplianceChecker, started with env -i (no Python anywhere in its environment): exit 0, no
    warning or error from the FMU or the checker, 2 s at 10 ms."""
    exe = _fmucheck()
    p = subprocess.run([str(exe), "-h", "0.01", "-s", "2", "-o", str(tmp_path / "out.csv"), "-e",
                        str(tmp_path / "log.txt"), str(counterparts[name])],
                       env=CLEAN, capture_output=True, text=True, timeout=120)
    log = (tmp_path / "log.txt").read_text(errors="replace")
    assert p.returncode == 0, log[-2000:]
    assert "\t0 Warning(s)" in log and "\t0 Error(s)" in log and "FMU reported:\n\t0 warning(s) and error(s)" in log, \
        log[-800:]
    rows = (tmp_path / "out.csv").read_text().strip().splitlines()
    assert len(rows) == 202


@pytest.mark.parametrize("name", list(cp.COUNTERPARTS))
def test_fmpy_validates_each_counterpart_and_its_start_values_are_its_binary_s(counterparts, name):
    """The model description passes fmpy's schema and semantic checks, and every parameter and input
    reads back from the binary as the start value the description declares (the C tables and the
    XML say the same)."""
    from fmpy.validation import validate_fmu
    assert validate_fmu(str(counterparts[name])) == []
    n = Native(counterparts[name])
    try:
        for v in n.md.modelVariables:
            if v.causality in ("parameter", "input"):
                got = n.s.getReal([v.valueReference])[0] if v.type == "Real" else n.s.getBoolean([v.valueReference])[0]
                want = float(v.start) if v.type == "Real" else v.start in (True, "true")
                assert got == want, v.name
    finally:
        n.close()


def test_an_invalid_parameter_is_refused_at_initialization_naming_it(counterparts):
    """fmi2ExitInitializationMode returns fmi2Error, and the logged message names the parameter."""
    from fmpy import extract, read_model_description
    from fmpy.fmi1 import FMICallException
    from fmpy.fmi2 import FMU2Slave
    from quadfmu.orchestrator.units import fmi_callbacks
    for name, bad, key in (("CounterpartPlant", {"m": -0.55}, "'m'"), ("CounterpartPlant", {"J[2,2]": -1.0}, "'J'"),
                           ("CounterpartPlant", {"k_f": 0.0}, "'k_f'"), ("CounterpartAttitude", {"K_q[2]": 0.0}, "'K_q[2]'")):
        md = read_model_description(str(counterparts[name]))
        d = extract(str(counterparts[name]))
        msgs: list = []
        cb, _logger = fmi_callbacks(lambda status, category, message: msgs.append(message))
        s = FMU2Slave(guid=md.guid, unzipDirectory=d, modelIdentifier=name, instanceName="bad")
        s.instantiate(loggingOn=True, callbacks=cb)
        s.setReal([next(v.valueReference for v in md.modelVariables if v.name == k) for k in bad], list(bad.values()))
        s.enterInitializationMode()
        with pytest.raises(FMICallException):
            s.exitInitializationMode()
        assert any(key in m for m in msgs), msgs
        with pytest.raises(FMICallException):
            s.doStep(0.0, 0.01)                 # and it refuses to step
        s.freeInstance()
        shutil.rmtree(d, ignore_errors=True)


def test_the_fmu_state_restores_a_run_bit_for_bit(counterparts):
    """fmi2GetFMUstate after 1 s, 50 more steps, fmi2SetFMUstate, the same 50 steps: the same outputs."""
    p = Native(counterparts["CounterpartPlant"], real={"r_start[3]": 1.0}, boolean={"ground": False})
    outs = vec("r", 3) + vec("v", 3) + vec("q", 4) + vec("w", 3)
    try:
        def run(k0, k1):
            for k in range(k0, k1):
                p.set(dict(zip(vec("omega", 4), (370.0 + math.sin(k / 10), 367.0, 366.0, 369.0))))
                p.s.doStep(k * H, H)
            return p.get(outs)
        run(0, 100)
        state = p.s.getFMUstate()
        first = run(100, 150)
        p.s.setFMUstate(state)
        assert run(100, 150) == first
        blob = p.s.serializeFMUstate(state)
        p.s.setFMUstate(p.s.deSerializeFMUstate(blob))
        assert run(100, 150) == first
        p.s.freeFMUstate(state)
    finally:
        p.close()


# --------------------------------------------------------------------------- the C attitude law


@pytest.mark.parametrize("conversion, use_integral", [("paper", True), ("exact", True), ("paper", False)])
def test_the_c_attitude_law_agrees_with_controllers_attitude(counterparts, conversion, use_integral):
    """500 samples of random admissible inputs (unit quaternions q near a random walk and q_d
    anywhere, so q4e takes both signs; rates, accelerations, K_delta, a_d, j_d of the loop's order),
    the controller disabled for the first 20 then enabled (the sign latch (65) at the first enabled
    sample), the same gains set in both: tau, e_q, e_w, q_i and sigma agree to 1e-13 of max(1, |outputs|),
    and the torque to 1e-12 of its own size."""
    worst_tau, worst = compare_attitude(counterparts["CounterpartAttitude"], conversion, use_integral, seed=7)
    print(f"C attitude law against controllers/attitude.py ({conversion}, integral {use_integral}): "
          f"torque {worst_tau:.3g} of |tau|, every output {worst:.3g} of max(1, |outputs|)")
    assert worst <= 1e-13 and worst_tau <= 1e-12


def test_the_c_attitude_law_holds_its_torque_between_steps(counterparts):
    """The torque read after a step is the command computed for that step's inputs (held over the
    step), as quadfmu's attitude FMU gives it; a new input changes it before the next step."""
    c = Native(counterparts["CounterpartAttitude"])
    try:
        c.set({"state.w[1]": 0.3})
        before = c.get(vec("attitude_cmd.tau", 3))
        c.s.doStep(0.0, H)
        assert c.get(vec("attitude_cmd.tau", 3)) == before
        c.set({"state.w[1]": -0.3})
        assert c.get(vec("attitude_cmd.tau", 3)) != before
    finally:
        c.close()


# --------------------------------------------------------------------------- the C plant


def test_the_c_plant_flies_an_open_loop_manoeuvre_as_quadfmus_plant(counterparts):
    """3 s of a thrust and torque profile (T around m g, torques of 0.1-0.2 mN m), from 1 m up: quadfmu's
    plant (RK4, 4 substeps) and the C plant (ENU, FLU, world velocity, scalar-first quaternion, fed
    rotor speeds by the adapter, Dormand-Prince with rtol 1e-10), its state converted back by the
    adapter, agree to the integrators' difference: 1e-9 in position, velocity, attitude and rate."""
    worst, climb = compare_plant(counterparts["CounterpartPlant"])
    print(f"C plant through the adapter against quadfmu's plant, 3 s open loop: largest state difference {worst:.3g}")
    assert climb > 0.5          # it moved: the comparison is not of two resting bodies
    assert worst <= 1e-9


def test_the_c_plant_hovers_at_the_rotor_speed_that_carries_m_g_and_rests_on_the_ground_below_it(counterparts):
    m, g, k_f = paper.M, paper.G, 1.0e-5
    w_h = math.sqrt(m * g / (4 * k_f))
    air = Native(counterparts["CounterpartPlant"], real={"r_start[3]": 1.0}, boolean={"ground": False})
    ground = Native(counterparts["CounterpartPlant"])
    try:
        for k in range(100):
            air.set(dict(zip(vec("omega", 4), (w_h,) * 4)))
            air.s.doStep(k * H, H)
            ground.set(dict(zip(vec("omega", 4), (0.999 * w_h,) * 4)))
            ground.s.doStep(k * H, H)
        assert max(abs(x - y) for x, y in zip(air.get(vec("r", 3) + vec("v", 3)), (0, 0, 1.0, 0, 0, 0))) < 1e-12
        assert ground.get(vec("r", 3) + vec("v", 3)) == [0.0] * 6
        ground.set(dict(zip(vec("omega", 4), (1.01 * w_h,) * 4)))
        ground.s.doStep(1.0, H)
        assert ground.get(["r[3]"])[0] > 0.0
    finally:
        air.close()
        ground.close()


# --------------------------------------------------------------------------- the build


def test_without_a_compiler_the_build_says_so_in_one_line(tmp_path, monkeypatch):
    monkeypatch.setenv("CC", "no-such-compiler-here")
    with pytest.raises(cp.CounterpartUnavailable) as e:
        cp.build("CounterpartPlant", tmp_path)
    assert "no-such-compiler-here" in str(e.value) and "\n" not in str(e.value)
    env = dict(os.environ, CC="no-such-compiler-here")
    r = subprocess.run([sys.executable, "-m", "quadfmu", "counterparts", "--out", str(tmp_path)], env=env,
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1 and "Traceback" not in r.stderr


def test_the_command_builds_the_counterparts(tmp_path):
    r = subprocess.run([sys.executable, "-m", "quadfmu", "counterparts", "--out", str(tmp_path)],
                       capture_output=True, text=True, timeout=120)
    if r.returncode == 2 and "C compiler" in r.stderr:
        pytest.skip(r.stderr.strip())
    assert r.returncode == 0, r.stderr
    assert sorted(p.name for p in tmp_path.glob("*.fmu")) == sorted(f"{n}.fmu" for n in cp.COUNTERPARTS)
    r = subprocess.run([sys.executable, "-m", "quadfmu", "counterparts", "--out", str(tmp_path), "NoSuch"],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 2 and "NoSuch" in r.stderr and len(r.stderr.strip().splitlines()) == 1


# --------------------------------------------------------------------------- in their slots


def test_quadfmu_slot_finds_what_each_counterpart_needs(counterparts):
    from quadfmu import slotmatch
    m = slotmatch.match("plant", counterparts["CounterpartPlant"])
    assert m.ok and not m.linear and m.unfed == []
    assert m.adapters == {"conventions_state": {"state": "to_quadfmu", "world": "ENU", "body": "FLU",
                                                "quaternion": "scalar_first", "velocity": "inertial"},
                          "conventions_command": {"command": "from_quadfmu", "actuation": "rotor_speed"}}
    assert [p.port for p in m.ports if p.status == "missing"] == ["b", "on_ground", "clipped_T", "clipped_tau"]
    assert m.initial == {"p0": vec("r_start", 3), "q0": vec("q_start", 4)}
    a = slotmatch.match("attitude", counterparts["CounterpartAttitude"])
    assert a.ok and a.unfed == []
    assert a.adapters == {"conventions_state": {"state": "from_quadfmu", "quaternion": "scalar_first"},
                          "conventions_desired": {"state": "from_quadfmu", "quaternion": "scalar_first"}}
    assert a.endpoints["tau_x"] == (slotmatch.FOREIGN, "attitude_cmd.tau[1]")
    assert a.endpoints["K_delta_z"] == (slotmatch.FOREIGN, "coupling.K_delta[3]")
    assert ("e_q_4", "attitude_cmd.e_q[1]", 1.0, 0.0, "output") in a.linear
    assert a.initial == {}
