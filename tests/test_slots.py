"""The slots' contracts (quadfmu.fmus.slots), their pages (docs/slots/), the conventions adapter in
quadfmu's master, and ``quadfmu slot`` on quadfmu's own FMUs, on foreign model descriptions and on
bad input."""
from __future__ import annotations

import json
import math
import subprocess
import sys
import zipfile
from pathlib import Path
from xml.etree.ElementTree import tostring

import numpy as np
import pytest

from quadfmu import slotmatch
from quadfmu.fmus import build
from quadfmu.fmus.slots import SLOT_NAMES, slots, unit_of
from quadfmu.orchestrator import parse_scenario, run_scenario
from quadfmu.report import slots as slot_pages

ROOT = Path(__file__).resolve().parent.parent


# --------------------------------------------------------------------------- the contracts


def test_the_slot_pages_are_current():
    for name, text in slot_pages.pages().items():
        assert (ROOT / "docs" / "slots" / f"{name}.md").read_text(encoding="utf-8") == text, \
            f"docs/slots/{name}.md is stale: python -m quadfmu.report.slots"
    assert sorted(p.stem for p in (ROOT / "docs" / "slots").glob("*.md")) == sorted(SLOT_NAMES)


def test_every_fmu_of_quadfmu_in_a_slot_meets_its_contract(quad_classes):
    """Each port of a slot exists in each of quadfmu's FMUs for the slot, with the same FMI variables,
    causality, type and unit (the contract reads the port tables, so this checks the tables the
    contract names are those the FMUs declare); the slots' names are the loop's."""
    assert list(slots()) == list(SLOT_NAMES)
    checked = 0
    for slot in slots().values():
        assert slot.ports and any(p.required for p in slot.ports), slot.name
        for model in slot.ours:
            if model not in build.SLAVES:
                continue                       # the combined controller, not in this build
            inst = quad_classes[model](instance_name="contract")
            variables = {v.name: v for v in inst.vars.values()}
            for port in slot.ports:
                for name in port.variables:
                    v = variables.get(name)
                    assert v is not None, f"{model} lacks {name} of the {slot.name} slot"
                    assert v.causality.name == port.causality, (model, name)
                    assert type(v).__name__ == port.type, (model, name)
                    assert unit_of(v.description or "") == port.unit, (model, name, v.description)
                    checked += 1
    assert checked > 200


def test_the_combined_controller_has_no_feedthrough_and_the_plant_none_either():
    s = slots()
    assert not s["plant"].feedthrough and not s["controller"].feedthrough and not s["reference"].feedthrough
    assert s["position"].feedthrough and s["attitude"].feedthrough
    assert {p.name for p in s["controller"].ports if p.required} == {"p", "v", "q", "w", "p_d", "T", "tau"}


# --------------------------------------------------------------------------- the adapter in the master


def test_the_adapter_adds_no_step_under_gauss_seidel_and_one_under_jacobi():
    """FMI 2.0 co-simulation: a Jacobi master exchanges at communication points, so a unit with direct
    feedthrough between a plant and a controller delays what the controller samples by one step; a
    Gauss-Seidel master hands it on in the same step."""
    assert slot_pages.adapter_lag("gauss-seidel") == 0
    assert slot_pages.adapter_lag("jacobi") == 1


def _closed_loop(adapters: bool, stop=1.5):
    """step-2-2-2's loop from hover (base/flight.toml), quadfmu's plant, with or without identity
    adapters in the state path (plant -> controllers) and the command path (controllers -> plant)."""
    fmus = {"reference": {"fmu": "QuadReference", "parameters": {"kind": "step", "p0_z": -1.0, "p1_x": 2.0,
                                                                 "p1_y": 2.0, "p1_z": -3.0}},
            "position": {"fmu": "QuadPositionController"},
            "attitude": {"fmu": "QuadAttitudeController"},
            "plant": {"fmu": "QuadPlant", "parameters": {"ground": False, "p0_z": -1.0}}}
    conns = [{"from": "reference", "to": "position", "match": "name"},
             {"from": "reference", "to": "attitude", "match": "name"},
             {"from": "position", "to": "attitude", "match": "name"}]
    if adapters:
        fmus["state"] = {"fmu": "QuadConventions"}
        fmus["command"] = {"fmu": "QuadConventions"}
        conns += [{"from": "plant", "to": "state", "match": "name", "prefix_to": "in_"},
                  {"from": "state", "to": "position", "match": "name", "prefix_from": "out_"},
                  {"from": "state", "to": "attitude", "match": "name", "prefix_from": "out_"},
                  {"from": "position", "to": "command", "match": "name", "prefix_to": "in_"},
                  {"from": "attitude", "to": "command", "match": "name", "prefix_to": "in_"},
                  {"from": "command", "to": "plant", "match": "name", "prefix_from": "out_"}]
    else:
        conns += [{"from": "plant", "to": "position", "match": "name"},
                  {"from": "plant", "to": "attitude", "match": "name"},
                  {"from": "position", "to": "plant", "match": "name"},
                  {"from": "attitude", "to": "plant", "match": "name"}]
    data = {"scenario": {"name": "loop", "step_size": 0.01, "stop_time": stop}, "fmus": fmus, "connections": conns,
            "record": {"signals": ["plant.p_x", "plant.p_y", "plant.p_z"]}}
    return run_scenario(parse_scenario(data, file="loop"), resolver=build.slave_classes(), in_process=True)


def test_identity_adapters_in_both_paths_of_the_loop_fly_the_same_flight_under_gauss_seidel():
    """One adapter between the plant and the controllers, another between the controllers and the
    plant: the master orders the loop (no algebraic loop) and, in quadfmu's conventions, the flight is
    the direct one to the rounding of the quaternion's renormalisation."""
    a, b = _closed_loop(True), _closed_loop(False)
    assert a.status == b.status == "completed"
    assert np.ptp(b.signal("plant.p_x")) > 0.1
    diff = max(np.abs(a.signal(f"plant.p_{c}") - b.signal(f"plant.p_{c}")).max() for c in "xyz")
    assert diff < 1e-12


# --------------------------------------------------------------------------- quadfmu slot


def _fmu_of_class(cls, folder: Path) -> Path:
    """A zip holding only the model description of a slave class: what `quadfmu slot` reads."""
    path = folder / f"{cls.__name__}.fmu"
    xml = tostring(cls(instance_name="md").to_xml(), encoding="UTF-8")
    with zipfile.ZipFile(path, "w") as zf:
        zf.writestr("modelDescription.xml", xml)
    return path


def _foreign(folder: Path, name: str, variables, version="2.0", cosim=True, dependencies=True) -> Path:
    """A zip with a hand-written model description: variables are (name, causality, description, unit)."""
    rows = []
    for i, (n, causality, desc, unit) in enumerate(variables):
        u = f' unit="{unit}"' if unit else ""
        var = ' variability="fixed"' if causality == "parameter" else ""
        start = ' start="0"' if causality != "output" else ""
        rows.append(f'<ScalarVariable name="{n}" valueReference="{i}" causality="{causality}"{var} '
                    f'description="{desc}"><Real{start}{u}/></ScalarVariable>')
    outputs = [i + 1 for i, v in enumerate(variables) if v[1] == "output"]
    cs = f'<CoSimulation modelIdentifier="{name}"/>' if cosim else f'<ModelExchange modelIdentifier="{name}"/>'
    xml = (f'<?xml version="1.0"?><fmiModelDescription fmiVersion="{version}" modelName="{name}" guid="x">{cs}'
           f'<ModelVariables>{"".join(rows)}</ModelVariables><ModelStructure><Outputs>'
           + "".join(f'<Unknown index="{i}"' + (' dependencies=""' if dependencies else "") + "/>"
                     for i in outputs)
           + '</Outputs></ModelStructure></fmiModelDescription>')
    path = folder / f"{name}.fmu"
    with zipfile.ZipFile(path, "w") as zf:
        zf.writestr("modelDescription.xml", xml)
    return path


@pytest.mark.parametrize("slot", [s for s in SLOT_NAMES if s != "controller"])
def test_each_of_quadfmus_fmus_matches_its_slot_by_name_with_nothing_to_convert(slot, quad_classes, tmp_path):
    for model in slots()[slot].ours:
        m = slotmatch.match(slot, _fmu_of_class(quad_classes[model], tmp_path))
        assert m.ok and not m.adapters and not m.linear, slotmatch.report(m)
        assert all(p.status == "matched" for p in m.ports), slotmatch.report(m)
        port = slots()[slot].ports[0]
        assert m.endpoints[port.variables[0]] == (slotmatch.FOREIGN, port.variables[0])


def test_a_simulink_style_plant_is_matched_through_the_adapter(tmp_path):
    """Aliases and bus paths (x y z under a bus, pos-like names, Euler angles only, world-frame
    velocity, FLU rates, motor speeds in rad/s): every required port is matched, the state through
    the adapter from Euler angles in ENU/FLU, the command as rotor speeds; the endpoints and the
    connections between the FMU and the adapters cover every signal."""
    V = [("plant_out.x", "output", "east position, ENU world frame", "m"),
         ("plant_out.y", "output", "north position, ENU world frame", "m"),
         ("plant_out.z", "output", "altitude, ENU world frame (z up)", "m"),
         ("V_e[1]", "output", "velocity in the earth frame ENU", "m/s"),
         ("V_e[2]", "output", "velocity in the earth frame ENU", "m/s"),
         ("V_e[3]", "output", "velocity in the earth frame ENU", "m/s"),
         ("attitude.phi", "output", "roll, ENU/FLU", "rad"), ("attitude.theta", "output", "pitch, ENU/FLU", "rad"),
         ("attitude.psi", "output", "yaw from east, ENU/FLU", "deg"),
         ("omega_b[1]", "output", "body rate, FLU", "rad/s"), ("omega_b[2]", "output", "body rate, FLU", "rad/s"),
         ("omega_b[3]", "output", "body rate, FLU", "rad/s")]
    V += [(f"motor_speed[{i}]", "input", "rotor speed", "rad/s") for i in (1, 2, 3, 4)]
    V += [("mass", "parameter", "mass", "kg"), ("gust", "input", "a wind input", "m/s")]
    m = slotmatch.match("plant", _foreign(tmp_path, "SimPlant", V))
    assert m.ok, slotmatch.report(m)
    status = {p.port: p.status for p in m.ports}
    assert status["p"] == status["v"] == status["q"] == status["w"] == status["T"] == status["tau"] == "adapter"
    assert status["roll_pitch_yaw"] == "adapter" and status["on_ground"] == "missing"
    assert m.adapters["conventions_state"] == {"state": "to_quadfmu", "attitude": "euler", "world": "ENU",
                                               "body": "FLU", "velocity": "inertial"}
    assert m.adapters["conventions_command"] == {"command": "from_quadfmu", "actuation": "rotor_speed"}
    internal = {(a[1], b[1]) for a, b in m.internal}
    assert ("plant_out.x", "in_p_x") in internal and ("attitude.phi", "in_phi") in internal
    assert ("out_omega_1", "motor_speed[1]") in internal and ("omega_b[3]", "in_w_z") in internal
    assert m.endpoints["p_z"] == ("conventions_state", "out_p_z")
    assert m.endpoints["T"] == ("conventions_command", "in_T") and m.endpoints["tau_y"] == ("conventions_command", "in_tau_y")
    assert m.endpoints["psi"] == ("conventions_state", "out_psi")
    assert m.unfed == ["gust"]
    q = next(p for p in m.ports if p.port == "q")
    assert q.representation == "euler"
    assert any("attitude.psi is in deg" in n and "pi/180" in n for n in q.notes), q.notes


def test_quaternion_order_and_frame_changes_outside_the_adapter_become_signed_permutations(tmp_path):
    """A position controller in ENU with a scalar-first desired quaternion: p and v through the state
    adapter; q_d through an adapter of its own; a_d (world) a signed permutation (y, x, -z)."""
    V = [(f"pos[{i}]", "input", "position, ENU", "m") for i in (1, 2, 3)]
    V += [(f"vel[{i}]", "input", "velocity, ENU world frame", "m/s") for i in (1, 2, 3)]
    V += [(f"ref.p_d[{i}]", "input", "desired position, ENU", "m") for i in (1, 2, 3)]
    V += [(f"ref.a_d[{i}]", "input", "desired acceleration, ENU", "m/s2") for i in (1, 2, 3)]
    V += [("ref.yaw_d", "input", "desired yaw", "rad"), ("ref.yaw_rate_d", "input", "desired yaw rate", "rad/s")]
    V += [("cmd.T", "output", "thrust", "N")]
    V += [(f"cmd.q_d[{i}]", "output", f"desired quaternion, world ENU, body FLU, scalar first", "1") for i in (1, 2, 3, 4)]
    m = slotmatch.match("position", _foreign(tmp_path, "SimPos", V))
    assert m.ok, slotmatch.report(m)
    # (body FLU: what the FMU's other variables state, the adapter's body frame for all its state path)
    assert m.adapters["conventions_state"] == {"state": "from_quadfmu", "world": "ENU", "body": "FLU",
                                               "velocity": "inertial"}
    assert m.adapters["conventions_desired"] == {"state": "to_quadfmu", "world": "ENU", "body": "FLU",
                                                 "quaternion": "scalar_first"}
    linear = {(ours, theirs): f for ours, theirs, f, o, c in m.linear}
    assert linear[("a_d_y", "ref.a_d[1]")] == 1.0 and linear[("a_d_x", "ref.a_d[2]")] == 1.0
    assert linear[("a_d_z", "ref.a_d[3]")] == -1.0
    assert linear[("p_d_z", "ref.p_d[3]")] == -1.0
    assert m.endpoints["T"] == (slotmatch.FOREIGN, "cmd.T")
    yaw = {ours: (f, o) for ours, theirs, f, o, c in m.linear if ours.startswith("psi")}
    assert yaw == {"psi_d": (-1.0, math.pi / 2), "psi_d_dot": (-1.0, 0.0)}


def test_a_plant_that_declares_no_output_dependencies_is_told_so(tmp_path):
    """FMI 2.0: an output without a dependencies attribute depends on every input, so a plant that
    declares none has direct feedthrough, which the plant slot does not expect."""
    V = [(f"p_{a}", "output", "", "m") for a in "xyz"] + [("T", "input", "", "N")]
    loose = slotmatch.match("plant", _foreign(tmp_path, "Loose", V, dependencies=False))
    assert any("no dependencies declared" in n for n in loose.notes), loose.notes
    tight = slotmatch.match("plant", _foreign(tmp_path, "Tight", V))
    assert not any("feedthrough" in n for n in tight.notes), tight.notes


def test_a_missing_required_port_is_a_verdict_exit_1(tmp_path, capsys):
    V = [("thrust", "input", "", "N")] + [(f"moment[{i}]", "input", "", "N.m") for i in (1, 2, 3)]
    V += [(f"quat[{i}]", "output", "", "") for i in (1, 2, 3, 4)]
    path = _foreign(tmp_path, "NoPosition", V)
    m = slotmatch.match("plant", path)
    assert not m.ok and m.missing == ["p", "v", "w"]
    r = subprocess.run([sys.executable, "-m", "quadfmu", "slot", "plant", str(path)], capture_output=True,
                       text=True, timeout=120)
    assert r.returncode == 1, r.stdout + r.stderr
    assert "missing: p, v, w" in r.stdout and "quadfmu's (scalar last)" in r.stdout
    from quadfmu.cli import main
    assert main(["slot", "plant", str(path), "--json"]) == 1
    data = json.loads(capsys.readouterr().out)
    assert data["ok"] is False and data["missing"] == ["p", "v", "w"]
    assert data["endpoints"]["T"] == ["slot", "thrust"] and data["endpoints"]["tau_z"] == ["slot", "moment[3]"]


@pytest.mark.parametrize("case, expect", [
    ("nofile", "no such file"), ("text", "not a zip archive"), ("nomd", "no modelDescription.xml"),
    ("fmi1", "FMI 1.0"), ("fmi3", "FMI 3.0"), ("me", "a Model Exchange FMU only"), ("xml", "does not parse"),
    ("slot", "unknown slot 'plnt'")])
def test_bad_input_is_one_line_and_exit_2(case, expect, tmp_path, capsys):
    fmu, slot = tmp_path / "x.fmu", "plant"
    V = [("T", "input", "", "N")]
    if case == "text":
        fmu.write_text("not a zip")
    elif case == "nomd":
        with zipfile.ZipFile(fmu, "w") as zf:
            zf.writestr("binaries/readme.txt", "")
    elif case == "fmi1":
        fmu = _foreign(tmp_path, "x", V, version="1.0")
    elif case == "fmi3":
        fmu = _foreign(tmp_path, "x", V, version="3.0")
    elif case == "me":
        fmu = _foreign(tmp_path, "x", V, cosim=False)
    elif case == "xml":
        with zipfile.ZipFile(fmu, "w") as zf:
            zf.writestr("modelDescription.xml", "<fmiModelDescription")
    elif case == "slot":
        fmu, slot = _foreign(tmp_path, "x", V), "plnt"
    from quadfmu.cli import main
    assert main(["slot", slot, str(fmu)]) == 2
    out, err = capsys.readouterr()
    assert expect in err and len(err.strip().splitlines()) == 1 and out == ""


def test_bad_input_from_the_command_line_is_one_line_without_a_traceback(tmp_path):
    (tmp_path / "x.fmu").write_text("not a zip")
    r = subprocess.run([sys.executable, "-m", "quadfmu", "slot", "plant", str(tmp_path / "x.fmu")],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1 and "Traceback" not in r.stderr
    assert "not a zip archive" in r.stderr and r.stdout == ""


def test_name_readings():
    N = slotmatch.Name
    assert slotmatch.parse_names("attitude_cmd.tau[1]") == [N(("attitude_cmd",), "tau", (1,))]
    assert N((), "R", (1, 2)) in slotmatch.parse_names("R_12") and N((), "R", (12,)) in slotmatch.parse_names("R_12")
    assert slotmatch.parse_names("J[1,3]") == [N((), "J", (1, 3))]
    assert N((), "p", ("x",)) in slotmatch.parse_names("p_x")
    assert N((), "q", (0,)) in slotmatch.parse_names("q0")
    assert slotmatch.parse_names("bus.sub.pos(2)") == [N(("bus", "sub"), "pos", (2,))]


def test_the_command_line_loads_no_model_until_a_command_asks_for_one():
    """`quadfmu` imports the slot contracts' module at start; it must not import the models (an
    in-process run chooses the compiled or the pure ones only while none is imported)."""
    code = ("import sys, quadfmu.cli; print(sorted(m for m in sys.modules if m.startswith(('quadfmu.plant', "
            "'quadfmu.controllers', 'quadfmu.fmus.quadfmu_'))))")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0 and r.stdout.strip() == "[]", r.stdout + r.stderr
