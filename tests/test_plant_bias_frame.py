"""The frame of the plant's bias input b (plant/dynamics.py, ``bias_frame``).

Remark 2 of the paper speaks of a constant bias "in the position acceleration dynamics",
which (2) writes in the body frame: v_dot = -w x v - (T/m) e3 + R^T g e3 + b. The default
(inertial) bias enters as R^T b instead, i.e. an inertial push constant in the world."""
import math

import numpy as np
import pytest

from quadfmu.plant import kinematics as kin
from quadfmu.plant.dynamics import QuadrotorPlant
from quadfmu.plant.validation import ParameterError

M, G = 0.55, 9.81
J_FULL = ((2.2e-3, 1.5e-4, -8e-5), (1.5e-4, 2.9e-3, 1.2e-4), (-8e-5, 1.2e-4, 5.3e-3))


def random_state(rng):
    q = rng.normal(size=4)
    return ((0.0, 0.0, -5.0), tuple(rng.normal(size=3) * 2), tuple(q / np.linalg.norm(q)),
            tuple(rng.normal(size=3)))


def test_a_body_frame_bias_enters_the_body_acceleration_2_as_a_constant():
    """v_dot(b) - v_dot(0) = b for a body-frame bias, whatever the attitude and rates; the other
    rates do not depend on b."""
    rng = np.random.default_rng(21)
    plant = QuadrotorPlant(J=J_FULL, ground=False, bias_frame="body", drag=(0.3, 0.2, 0.1))
    for _ in range(300):
        x = random_state(rng)
        T, tau, b = float(rng.uniform(0, 10)), tuple(rng.normal(size=3) * 1e-2), tuple(rng.normal(size=3))
        a = plant.derivative(*x, T, tau, b)
        c = plant.derivative(*x, T, tau, (0.0, 0.0, 0.0))
        assert a[0] == c[0] and a[2] == c[2] and a[3] == c[3]
        assert np.allclose(np.subtract(a[1], c[1]), b, rtol=0, atol=1e-13)


def test_an_inertial_bias_is_R_transpose_b_in_the_body_dynamics():
    """The same bias given in the inertial frame gives the rates of the body-frame bias R^T b
    (a physics identity: the frame only changes the coordinates of one acceleration)."""
    rng = np.random.default_rng(22)
    inertial = QuadrotorPlant(J=J_FULL, ground=False, bias_frame="inertial")
    body = QuadrotorPlant(J=J_FULL, ground=False, bias_frame="body")
    for _ in range(300):
        x = random_state(rng)
        T, tau, b = float(rng.uniform(0, 10)), tuple(rng.normal(size=3) * 1e-2), tuple(rng.normal(size=3))
        Rt_b = tuple(np.array(kin.rotation(x[2])).T @ np.array(b))
        a = inertial.derivative(*x, T, tau, b)
        c = body.derivative(*x, T, tau, Rt_b)
        for u, w in zip(a, c):
            assert np.allclose(u, w, rtol=0, atol=1e-12)


def test_a_body_frame_bias_is_R_b_in_the_inertial_acceleration():
    """p_ddot = R (v_dot + w x v) = g e3 - (T/m) R e3 + R b: checked on the inertial
    acceleration the model's rates imply, for random attitudes and rates."""
    rng = np.random.default_rng(23)
    plant = QuadrotorPlant(J=J_FULL, ground=False, bias_frame="body")
    for _ in range(300):
        x = random_state(rng)
        T, b = float(rng.uniform(0, 10)), np.array(rng.normal(size=3))
        R = np.array(kin.rotation(x[2]))
        v, w = np.array(x[1]), np.array(x[3])
        v_dot = np.array(plant.derivative(*x, T, (0.0, 0.0, 0.0), tuple(b))[1])
        p_ddot = R @ (v_dot + np.cross(w, v))
        expected = np.array([0.0, 0.0, G]) - T / M * R[:, 2] + R @ b
        assert np.allclose(p_ddot, expected, rtol=0, atol=1e-12)


def test_a_yawing_vehicle_sees_an_inertial_bias_turn_and_a_body_bias_stay():
    """Spinning about e3 at rate r with T = m g: a body-frame bias b = (c, 0, 0) turns with the
    vehicle in the inertial frame, so the inertial velocity is (c / r) (sin rt, 1 - cos rt, 0) and
    stays bounded; an inertial bias makes it grow as c t."""
    r, c = 1.0, 0.2
    runs = {}
    for frame in ("body", "inertial"):
        plant = QuadrotorPlant(ground=False, p0=(0.0, 0.0, -50.0), w0=(0.0, 0.0, r), bias_frame=frame)
        for _ in range(500):
            plant.step(0.01, M * G, (0.0, 0.0, 0.0), (c, 0.0, 0.0))
        runs[frame] = np.array(kin.rotation(plant.q)) @ np.array(plant.v)
    t = 5.0
    assert np.allclose(runs["body"], [c / r * np.sin(r * t), c / r * (1 - np.cos(r * t)), 0.0],
                       rtol=0, atol=1e-9)
    assert np.allclose(runs["inertial"], [c * t, 0.0, 0.0], rtol=0, atol=1e-9)


def test_a_body_frame_bias_lifts_a_resting_vehicle_as_R_b_says():
    """Landed and tilted by 0.3 rad about x, T = 0: the inertial vertical force is
    g + (R b)_z. A body-frame b = (0, 0, -h) has (R b)_z = -h cos 0.3: it lifts off when
    h cos 0.3 > g, not before."""
    q = kin.q_axis_angle((1.0, 0.0, 0.0), 0.3)
    for h, lifts in ((G / np.cos(0.3) * 0.999, False), (G / np.cos(0.3) * 1.001, True)):
        plant = QuadrotorPlant(q0=q, bias_frame="body")
        plant.step(0.01, 0.0, (0.0, 0.0, 0.0), (0.0, 0.0, -h))
        assert plant.landed is (not lifts)


def test_invalid_bias_frame_is_refused_naming_the_parameter():
    with pytest.raises(ParameterError) as info:
        QuadrotorPlant(bias_frame="world")
    assert info.value.name == "bias_frame"


def _fly_plant_fmu(path, tmp_path, bias_frame, b, steps=10, h=0.01):
    """The built QuadPlant FMU in a plain fmpy host: yawed 90 deg at rest off the ground,
    no thrust, torque or drag, bias b; the body velocity after ``steps`` steps."""
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave

    md = read_model_description(str(path))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=extract(str(path), str(tmp_path / bias_frame)),
                    modelIdentifier=md.coSimulation.modelIdentifier, instanceName="plant")
    fmu.instantiate()
    try:
        s = math.sqrt(0.5)
        fmu.setString([vr["bias_frame"]], [bias_frame])
        fmu.setBoolean([vr["ground"]], [False])
        fmu.setReal([vr[n] for n in ("p0_z", "q0_1", "q0_2", "q0_3", "q0_4")], [-5.0, 0.0, 0.0, s, s])
        fmu.setupExperiment(startTime=0.0)
        fmu.enterInitializationMode()
        fmu.exitInitializationMode()
        fmu.setReal([vr[n] for n in ("b_x", "b_y", "b_z")], list(b))
        for k in range(steps):
            fmu.doStep(currentCommunicationPoint=k * h, communicationStepSize=h)
        v = fmu.getReal([vr[n] for n in ("v_x", "v_y", "v_z")])
        fmu.terminate()
    finally:
        fmu.freeInstance()
    return np.array(v)


def test_the_bias_frame_parameter_reaches_the_model_through_the_fmu(quad_fmus, tmp_path):
    """The String parameter bias_frame as a host sets it (fmi2SetString): at rest, yawed
    90 deg (R = Rz(90 deg), so R^T b = (b_y, -b_x, b_z)), with no thrust, the body velocity
    grows at g e3 + b for a body-frame bias and at g e3 + R^T b for an inertial one."""
    b, t = (0.3, -0.2, 0.1), 0.1
    body = _fly_plant_fmu(quad_fmus["QuadPlant"], tmp_path, "body", b)
    inertial = _fly_plant_fmu(quad_fmus["QuadPlant"], tmp_path, "inertial", b)
    assert np.allclose(body, t * np.array([b[0], b[1], G + b[2]]), rtol=0, atol=1e-12), body
    assert np.allclose(inertial, t * np.array([b[1], -b[0], G + b[2]]), rtol=0, atol=1e-12), inertial


def test_an_unknown_bias_frame_is_refused_by_the_fmu_naming_the_parameter(quad_fmus):
    from quadfmu.orchestrator import parse_scenario, run_scenario

    sc = parse_scenario({"scenario": {"name": "s", "step_size": 0.01, "stop_time": 0.1},
                         "fmus": {"plant": {"fmu": "QuadPlant", "parameters": {"bias_frame": "world"}}}},
                        file="s.toml")
    r = run_scenario(sc, resolver=quad_fmus, plots=False)
    assert r.status == "failed" and r.bad_input and r.failure["phase"] == "initialization", r.message
    assert "invalid parameter 'bias_frame'" in r.message and "'world'" in r.message, r.message
    assert "\n" not in r.message
