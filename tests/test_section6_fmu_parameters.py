"""Every parameter of the Section 6 FMUs (QuadRotors, QuadSensors, QuadWind) reaches its model
through the built FMU: for each parameter set away from its default, the FMU driven by a fixed
input sequence gives, sample for sample, the outputs of the plain model built with that value
(plant/rotors.py, plant/sensors.py, plant/wind.py), and those outputs differ from the ones of
the default value. An FMU that ignored the parameter would fail the first check; a parameter
that did not matter to the outputs exercised here would fail the second."""
from __future__ import annotations

import math

import numpy as np
import pytest

from quadfmu.fmus.quadfmu_rotors import QuadRotors
from quadfmu.fmus.quadfmu_sensors import QuadSensors
from quadfmu.fmus.quadfmu_wind import QuadWind
from quadfmu.plant import kinematics as kin
from quadfmu.plant.rotors import RotorSet
from quadfmu.plant.sensors import QuadSensors as SensorModel
from quadfmu.plant.wind import Wind, low_altitude_dryden, parse_steps

from tests.test_sim_to_real import H, Instance

N = 40                                           # samples per run


def model_kwargs(slave, params):
    """The model's keyword arguments for FMU start values ``params`` (defaults elsewhere),
    vectors gathered from their _x/_y/_z variables, as the port tables declare them."""
    out = {}
    for port in slave.PARAMETERS:
        values = [params.get(n, start) for n, start, _ in port.variables] if hasattr(port, "variables") \
            else None
        if values is None:
            raise AssertionError("port table layout changed")
        out[port.name] = tuple(values) if len(values) > 1 else values[0]
    return out


def _rotor_inputs(rng):
    return [{"T": 5.4 + rng.normal(0, 0.6), "tau_x": rng.normal(0, 0.05), "tau_y": rng.normal(0, 0.05),
             "tau_z": rng.normal(0, 0.01)} for _ in range(N)]


def _state_inputs(rng):
    rows = []
    for k in range(N):
        q = kin.q_axis_angle((0.3, -0.2, 0.9), 0.4 + 0.05 * k)
        rows.append({"p_x": 0.1 * k, "p_y": -0.02 * k * k * H, "p_z": -1.0 - 0.3 * math.sin(k * H),
                     "v_x": 1.0, "v_y": 0.2, "v_z": -0.1, "q_1": q[0], "q_2": q[1], "q_3": q[2],
                     "q_4": q[3], "w_x": 0.3, "w_y": -0.1, "w_z": 0.5 + 0.01 * k})
    return rows


ROTOR_OUT = ["applied_T", "applied_tau_x", "applied_tau_y", "applied_tau_z", "f_1", "f_2", "f_3", "f_4"]
SENSOR_OUT = ["meas_p_x", "meas_p_y", "meas_p_z", "meas_v_x", "meas_v_y", "meas_v_z", "meas_q_1",
              "meas_q_2", "meas_q_3", "meas_q_4", "meas_w_x", "meas_w_y", "meas_w_z", "dropped"]
WIND_OUT = ["b_x", "b_y", "b_z", "u_x", "u_y", "u_z"]


def run_rotors_model(kw, inputs):
    m = RotorSet(**kw)
    out = []
    for u in inputs:
        T, tau, f = m.compute(u["T"], (u["tau_x"], u["tau_y"], u["tau_z"]))   # held over the parameter h
        m.advance(H)                                                         # the lag moves by the step
        out.append([T, *tau, *f])
    return out


def run_sensors_model(kw, inputs):
    kw = dict(kw)
    kw.pop("h")
    m = SensorModel(**kw)
    out = []
    for u in inputs:
        p, v, q, w = m.compute((u["p_x"], u["p_y"], u["p_z"]), (u["v_x"], u["v_y"], u["v_z"]),
                               (u["q_1"], u["q_2"], u["q_3"], u["q_4"]), (u["w_x"], u["w_y"], u["w_z"]))
        out.append([*p, *v, *q, *w, float(m.dropped)])     # the count of the samples committed so far
        m.advance(H)
    return out


def run_wind_model(kw, inputs):
    kw = dict(kw)
    times, values = parse_steps(kw.pop("steps"), "steps")
    m = Wind(**kw, step_times=times, step_values=values, t0=0.0)
    out = []
    for _ in inputs:
        m.step(H)
        out.append([*m.b, *m.u])
    return out


CASES = {
    "rotors": (QuadRotors, "QuadRotors", ROTOR_OUT, _rotor_inputs, run_rotors_model, {}, [
        ("config", "plus"), ("arm", 0.25), ("kappa", 0.02), ("t_motor", 0.02), ("f_min", 1.3),
        ("f_max", 1.45), ("f0_2", 0.8), ("h", 0.005), ("pwm_levels", 16), ("pwm_law", "linear")]),
    "sensors": (QuadSensors, "QuadSensors", SENSOR_OUT, _state_inputs, run_sensors_model, {}, [
        ("sigma_p", 0.01), ("sigma_att", 0.02), ("latency", 3), ("dropout", 0.4), ("sigma_w", 0.05),
        ("gyro_bias_y", 0.1), ("gyro_latency", 2), ("velocity", "true"), ("v_cutoff", 0.0),
        ("v_cutoff", 2.0), ("seed", 7)]),
    "wind": (QuadWind, "QuadWind", WIND_OUT, lambda rng: [None] * N, run_wind_model,
             {"sigma_gust_x": 0.3, "sigma_gust_z": 0.1, "airspeed": 1.0}, [
        ("b0_y", 0.2), ("steps", "0.1 0.1 0 -0.2; 0.25 0 0.3 0"), ("u_mean_x", 1.5),
        ("sigma_gust_y", 0.4), ("L_gust_x", 3.0), ("airspeed", 4.0), ("k_drag_x", 0.7), ("seed", 5)]),
}


def fmu_run(path, tmp_path, name, params, inputs, outputs):
    fmu = Instance(path, tmp_path, name, params, stop=N * H)
    rows = []
    for u in inputs:
        fmu.step(u)
        rows.append(fmu.get(outputs))
    fmu.close()
    return rows


@pytest.mark.parametrize("fmu_key, param, value", [
    (k, p, v) for k, case in CASES.items() for p, v in case[6]])
def test_each_parameter_reaches_the_model_through_the_fmu(quad_fmus, tmp_path, fmu_key, param, value):
    slave, model_name, outputs, make_inputs, run_model, base, _ = CASES[fmu_key]
    inputs = make_inputs(np.random.default_rng(5))
    params = {**base, param: value}
    if param == "f_min":                    # the initial thrusts must lie within the limits
        params.update({f"f0_{i}": value for i in range(1, 5)})
    got = fmu_run(quad_fmus[model_name], tmp_path, f"{fmu_key}-{param}", params, inputs, outputs)
    want = run_model(model_kwargs(slave, params), inputs)
    default = run_model(model_kwargs(slave, base), inputs)
    assert np.allclose(got, want, rtol=0, atol=1e-12), f"{model_name}: {param} = {value!r}"
    assert not np.allclose(want, default, rtol=0, atol=1e-9), f"{param} = {value!r} changes nothing here"


@pytest.mark.parametrize("altitude_ft", [20.0, 100.0, 400.0])
def test_the_dryden_altitude_laws_of_mil_f_8785c_away_from_1000_ft(altitude_ft):
    """MIL-F-8785C low altitude: L_u = L_v = h / (0.177 + 0.000823 h)^1.2, L_w = h (ft), and
    sigma_u / sigma_w = sigma_v / sigma_w = 1 / (0.177 + 0.000823 h)^0.4, sigma_w = 0.1 w20: at
    1000 ft the bracket is 1 and the exponents cancel, so they are checked below it, where an
    exponent of 1.0 or 0.5 gives other values."""
    ft = 0.3048
    (su, sv, sw), (Lu, Lv, Lw) = low_altitude_dryden(altitude_ft * ft, 10.0)
    c = 0.177 + 0.000823 * altitude_ft
    assert sw == pytest.approx(1.0, rel=1e-12)
    assert su == sv == pytest.approx(sw / c ** 0.4, rel=1e-12)
    assert Lu == Lv == pytest.approx(altitude_ft / c ** 1.2 * ft, rel=1e-12)
    assert Lw == pytest.approx(altitude_ft * ft, rel=1e-12)
    # the exponents, from two altitudes: log(L_u / h) = -1.2 log c, log(sigma_u / sigma_w) = -0.4 log c
    assert math.log(Lu / (altitude_ft * ft)) / math.log(c) == pytest.approx(-1.2, rel=1e-12)
    assert math.log(su / sw) / math.log(c) == pytest.approx(-0.4, rel=1e-12)
