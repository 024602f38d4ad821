"""The rotors, sensors and wind FMUs and the AR.Drone experiment (Section 6 in simulation).

Through the built FMUs (fmpy): the rotors are the identity with no lag, no quantisation and
no upper limit; the pseudo-random FMUs repeat a run bit for bit with the same seed, give
uncorrelated streams with different seeds and do not disturb each other in one process; a
saved FMU state (also serialized, also into a second instance) repeats the run bit for bit.
Bad parameters get one line naming the parameter and exit code 2. The ideal chain of the
experiment reproduces the paper's exact-model flight, and the experiment's metrics.json
holds its RMSE beside Table 2.
"""
from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave

from quadfmu import cli
from quadfmu.orchestrator import read_scenario, run_scenario
from quadfmu.report import sim_to_real

ROOT = Path(__file__).resolve().parent.parent
ARDRONE = ROOT / "scenarios" / "ardrone-experiment.toml"
H = 0.01


class Instance:
    """One fmpy instance of a built FMU, initialized with the given start values."""

    def __init__(self, path, tmp_path, name, params=(), stop=10.0):
        md = read_model_description(str(path))
        self.vr = {v.name: v.valueReference for v in md.modelVariables}
        self.type = {v.name: v.type for v in md.modelVariables}
        self.fmu = FMU2Slave(guid=md.guid, unzipDirectory=extract(str(path), str(tmp_path / name)),
                             modelIdentifier=md.coSimulation.modelIdentifier, instanceName=name)
        self.fmu.instantiate()
        self.fmu.setupExperiment(startTime=0.0, stopTime=stop)
        for k, v in dict(params).items():
            self.set(k, v)
        self.fmu.enterInitializationMode()
        self.fmu.exitInitializationMode()
        self.t = 0.0

    def set(self, name, value):
        kind = self.type[name]
        if kind == "Real":
            self.fmu.setReal([self.vr[name]], [float(value)])
        elif kind == "Integer":
            self.fmu.setInteger([self.vr[name]], [int(value)])
        elif kind == "String":
            self.fmu.setString([self.vr[name]], [value])
        else:
            self.fmu.setBoolean([self.vr[name]], [bool(value)])

    def step(self, inputs=None):
        for k, v in (inputs or {}).items():
            self.fmu.setReal([self.vr[k]], [float(v)])
        status = self.fmu.doStep(currentCommunicationPoint=self.t, communicationStepSize=H)
        self.t += H
        return status

    def get(self, names):
        return self.fmu.getReal([self.vr[n] for n in names])

    def close(self):
        self.fmu.terminate()
        self.fmu.freeInstance()


def _x_mixer(arm, kappa):
    """The X mixer written out independently (plant/rotors.py's docstring): rows T, tau."""
    d = arm / math.sqrt(2.0)
    return np.array([[1, 1, 1, 1], [d, -d, -d, d], [d, d, -d, -d], [-kappa, kappa, -kappa, kappa]])


def test_rotors_fmu_is_the_identity_without_lag_quantisation_or_upper_limit(quad_fmus, tmp_path):
    arm, kappa = 0.18, 0.013
    r = Instance(quad_fmus["QuadRotors"], tmp_path, "rotors",
                 {"t_motor": 0.0, "pwm_levels": 0, "f_max": 0.0, "arm": arm, "kappa": kappa})
    M = _x_mixer(arm, kappa)
    rng = np.random.default_rng(9)
    worst = 0.0
    for _ in range(300):
        f = rng.uniform(0.0, 3.0, 4)                 # admissible: every rotor thrust >= 0
        cmd = M @ f
        r.step({"T": cmd[0], "tau_x": cmd[1], "tau_y": cmd[2], "tau_z": cmd[3]})   # fmpy raises unless OK
        out = np.array(r.get(["applied_T", "applied_tau_x", "applied_tau_y", "applied_tau_z"]))
        rotors = np.array(r.get(["f_1", "f_2", "f_3", "f_4"]))
        worst = max(worst, np.max(np.abs(out - cmd)), np.max(np.abs(rotors - f)))
    assert worst <= 1e-12
    assert r.get(["clipped"]) == [0.0]
    r.close()


def _sensor_run(path, tmp_path, name, seed, n=400):
    s = Instance(path, tmp_path, name, {"seed": seed, "dropout": 0.05, "latency": 2})
    rows = []
    for k in range(n):
        s.step({"p_x": 0.01 * k, "q_4": 1.0})
        rows.append(s.get(["meas_p_x", "meas_p_y", "meas_q_1", "meas_w_x", "meas_v_x"]))
    s.close()
    return np.array(rows)


def test_sensors_fmu_seed_repeats_bit_for_bit_and_seeds_are_independent(quad_fmus, tmp_path):
    path = quad_fmus["QuadSensors"]
    a = _sensor_run(path, tmp_path, "a", 7)
    b = _sensor_run(path, tmp_path, "b", 7)
    c = _sensor_run(path, tmp_path, "c", 8)
    assert a.tobytes() == b.tobytes()
    # different seeds: the noise of meas_p_y (true p_y = 0) is uncorrelated, |r| < 4/sqrt(n)
    ya, yc = a[10:, 1], c[10:, 1]
    assert np.std(ya) > 0 and not np.array_equal(ya, yc)
    assert abs(np.corrcoef(ya, yc)[0, 1]) < 4.0 / math.sqrt(ya.size)


def test_two_sensor_instances_in_one_process_do_not_disturb_each_other(quad_fmus, tmp_path):
    path = quad_fmus["QuadSensors"]
    alone = _sensor_run(path, tmp_path, "alone", 3, n=200)
    s1 = Instance(path, tmp_path, "s1", {"seed": 3, "dropout": 0.05, "latency": 2})
    s2 = Instance(path, tmp_path, "s2", {"seed": 4, "dropout": 0.05, "latency": 2})
    rows = []
    for k in range(200):
        s2.step({"p_x": -0.02 * k, "q_4": 1.0})
        s1.step({"p_x": 0.01 * k, "q_4": 1.0})
        rows.append(s1.get(["meas_p_x", "meas_p_y", "meas_q_1", "meas_w_x", "meas_v_x"]))
    s1.close()
    s2.close()
    assert np.array(rows).tobytes() == alone.tobytes()


def test_wind_fmu_seed_repeats_and_seeds_differ(quad_fmus, tmp_path):
    def run(name, seed):
        w = Instance(quad_fmus["QuadWind"], tmp_path, name,
                     {"seed": seed, "sigma_gust_x": 0.5, "sigma_gust_y": 0.5, "airspeed": 2.0})
        rows = []
        for _ in range(300):
            w.step()
            rows.append(w.get(["b_x", "b_y", "u_x"]))
        w.close()
        return np.array(rows)
    a, b, c = run("w1", 11), run("w2", 11), run("w3", 12)
    assert a.tobytes() == b.tobytes()
    assert not np.array_equal(a[:, 0], c[:, 0])
    # with k_drag_x = 0.3 1/s (the default) the bias is the drag times the wind
    assert np.allclose(a[:, 0], 0.3 * a[:, 2], rtol=0, atol=1e-15)


CASES = {
    "QuadSensors": ({"seed": 5, "dropout": 0.1, "latency": 3, "gyro_latency": 1},
                    lambda k: {"p_x": 0.01 * k, "p_z": -0.5, "v_x": 1.0, "q_4": 1.0, "w_z": 0.1}),
    "QuadWind": ({"seed": 5, "sigma_gust_x": 0.4, "sigma_gust_z": 0.1, "airspeed": 1.0,
                  "steps": "0.5 0.1 0 0; 1.5 0 -0.2 0"}, lambda k: {}),
    "QuadRotors": ({}, lambda k: {"T": 4.0 + math.sin(0.1 * k), "tau_x": 0.02 * math.cos(0.3 * k),
                                  "tau_z": 0.01}),
}


@pytest.mark.parametrize("model", sorted(CASES))
def test_fmu_state_get_set_and_serialize_repeat_the_run(quad_fmus, tmp_path, model):
    params, inputs = CASES[model]
    outs = [v.name for v in read_model_description(str(quad_fmus[model])).modelVariables
            if v.causality == "output"]
    a = Instance(quad_fmus[model], tmp_path, "a", params)
    for k in range(60):
        a.step(inputs(k))
    state = a.fmu.getFMUstate()
    blob = a.fmu.serializeFMUstate(state)

    def rest(inst):
        t0 = inst.t
        rows = []
        for k in range(60, 260):
            inst.step(inputs(k))
            rows.append(inst.get(outs))
        inst.t = t0
        return np.array(rows)

    first = rest(a)
    a.fmu.setFMUstate(state)
    again = rest(a)
    a.fmu.setFMUstate(a.fmu.deSerializeFMUstate(blob))
    third = rest(a)
    b = Instance(quad_fmus[model], tmp_path, "b", params)
    b.fmu.setFMUstate(b.fmu.deSerializeFMUstate(blob))
    b.t = 60 * H
    other = rest(b)
    a.fmu.freeFMUstate(state)
    a.close()
    b.close()
    assert first.tobytes() == again.tobytes() == third.tobytes() == other.tobytes()
    assert np.ptp(first, axis=0).max() > 0                   # the run does move


def _bad(tmp_path, fmu, params):
    text = (f"extends = {str(ARDRONE)!r}\n\n[scenario]\nname = \"bad\"\n\n"
            f"[fmus.{fmu}]\nparameters = {{ {params} }}\n")
    path = tmp_path / "bad.toml"
    path.write_text(text)
    return path


@pytest.mark.parametrize("fmu, params, message", [
    ("sensors", "sigma_p = -0.001", "invalid parameter 'sigma_p': must be >= 0"),
    ("sensors", "latency = 6000", "invalid parameter 'latency': 6000 samples is not shorter than the run"),
    ("sensors", "seed = nan", "invalid parameter 'seed': must be an integer"),
    ("sensors", "sigma_w = -1.0", "invalid parameter 'sigma_w': must be >= 0"),
    ("rotors", "t_motor = -0.05", "invalid parameter 't_motor': must be >= 0"),
    ("rotors", "f_max = -1.0", "invalid parameter 'f_max': must be >= 0"),
    ("wind", "sigma_gust_y = -0.1", "invalid parameter 'sigma_gust' (sigma_gust_x, sigma_gust_y, sigma_gust_z)"),
    ("wind", "seed = nan", "invalid parameter 'seed': must be an integer"),
    ("plant", "drag_x = -0.3", "invalid parameter 'drag' (drag_x, drag_y, drag_z): must be >= 0"),
])
def test_bad_parameters_get_one_line_naming_the_parameter_and_exit_code_2(tmp_path, capsys, fmu,
                                                                          params, message):
    path = _bad(tmp_path, fmu, params)
    code = cli.main(["run", str(path), "--in-process", "--out", str(tmp_path / "out"), "--no-plots"])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1, err
    assert err[0].startswith(f"{path}: fmus.{fmu}: ") and message in err[0], err[0]


def test_a_bad_parameter_is_refused_by_the_built_fmu_too(tmp_path, capsys):
    path = _bad(tmp_path, "sensors", "latency = -1")
    code = cli.main(["run", str(path), "--out", str(tmp_path / "out"), "--no-plots"])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1
    assert "invalid parameter 'latency'" in err[0]


def test_the_effects_switch_exactly_their_parameters():
    """Each row of the sim-to-real table differs from the ideal chain only in the parameters
    of its effect, which keep the scenario's values."""
    base = read_scenario(ARDRONE)
    ideal_values, _, effects = sim_to_real._tables()
    for label, keep, *factor in effects:
        sc = sim_to_real._with(read_scenario(ARDRONE), keep, *factor)
        for key, ideal in ideal_values.items():
            fmu, var = key.split(".", 1)
            got = sc.fmus[fmu].parameters.get(var)
            if key not in keep:
                assert got == ideal, (label, key)
            elif not factor or key not in sim_to_real.SCALED:
                assert got == base.fmus[fmu].parameters.get(var), (label, key)
        assert keep, label


@pytest.mark.slow
def test_the_ideal_chain_is_the_papers_exact_model_flight(quad_classes):
    """Every effect off, the experiment's chain (sensors, rotors, wind, drag in the loop)
    flies the lemniscate of Section 5 as lemniscate-split.toml does: the same RMSE to 1e-9 m (the
    rotors' mixer and its inverse differ from the identity by rounding only)."""
    ideal = run_scenario(sim_to_real._with(read_scenario(ARDRONE), ()), resolver=quad_classes,
                         in_process=True, plots=False)
    paper = run_scenario(ROOT / "scenarios" / "lemniscate-split.toml", resolver=quad_classes, in_process=True,
                         plots=False)
    assert ideal.status.value == "completed"
    assert np.allclose(ideal.metrics["rmse_m"].components, paper.metrics["rmse_m"].components,
                       rtol=0, atol=1e-9)
    assert np.allclose(ideal.signal("plant.p_x"), paper.signal("plant.p_x"), rtol=0, atol=1e-8)


@pytest.mark.slow
def test_the_experiment_runs_and_writes_its_rmse_beside_table_2(tmp_path, capsys):
    code = cli.main(["run", str(ARDRONE), "--in-process", "--out", str(tmp_path / "out"), "--no-plots"])
    capsys.readouterr()
    doc = json.loads((tmp_path / "out" / "metrics.json").read_text())
    assert doc["status"] == "completed" and code in (0, 1)
    assert code == (0 if doc["passed"] else 1)
    assert doc["rmse_table2_m"] == list(sim_to_real.TABLE2)
    assert len(doc["rmse_m"]) == 3 and all(x > 0 for x in doc["rmse_m"])
    # the criteria on the commanded values hold whatever the effects do
    passed = {c["name"]: c["passed"] for c in doc["criteria"]}
    assert passed["bounds: ||u_sat|| <= k_min at every step"]
    assert passed["bounds: T >= 0"]
    # the paper's statements about the hardware are claims, paper against simulation, and do
    # not decide the exit code; the x/y RMSE are the calibration targets
    claims = {c["name"]: c for c in doc["claims"]}
    for name, axis in (("Table 2: RMSE x (calibration target)", 0), ("Table 2: RMSE y (calibration target)", 1),
                       ("Table 2: RMSE z", 2)):
        c = claims[name]
        assert c["paper"] == sim_to_real.TABLE2[axis] and c["simulation"] == doc["rmse_m"][axis]
        assert c["ratio"] == pytest.approx(c["simulation"] / c["paper"], rel=1e-12)
        assert c["verdict"] == ("agrees" if abs(c["ratio"] - 1) <= 0.25 else "differs")
    assert {c["role"] for c in doc["claims"] if "calibration target" in c["name"]} == {"calibration"}


def test_the_plants_drag_parameter_reaches_the_model(quad_fmus, tmp_path):
    """QuadPlant's drag_x, drag_y, drag_z are the model's drag: the FMU coasting with T = m g
    follows QuadrotorPlant(drag=...) bit for bit, and the velocity decays."""
    from quadfmu.plant.dynamics import QuadrotorPlant
    d, v0 = (0.5, 0.3, 0.2), (2.0, -1.0, 0.5)
    params = {"ground": False, "p0_z": -10.0, "v0_x": v0[0], "v0_y": v0[1], "v0_z": v0[2],
              "drag_x": d[0], "drag_y": d[1], "drag_z": d[2]}
    fmu = Instance(quad_fmus["QuadPlant"], tmp_path, "plant", params)
    model = QuadrotorPlant(ground=False, p0=(0.0, 0.0, -10.0), v0=v0, drag=d)
    T = 0.55 * 9.81
    for _ in range(100):
        fmu.step({"T": T})
        model.step(H, T)
    got = fmu.get(["p_x", "p_y", "p_z", "v_x", "v_y", "v_z"])
    fmu.close()
    assert got == [*model.p, *model.v]
    assert all(abs(v) < abs(v0_i) for v, v0_i in zip(model.v, v0))
