"""The flight sequence (controllers/sequence.py, fmus/quadfmu_sequencer.py) against the
master's [[events]] it replaces, and its refusal of bad input."""
from __future__ import annotations

import random

import numpy as np
import pytest

from quadfmu.controllers.position import MODES
from quadfmu.controllers.sequence import SLOTS, FlightSequence
from quadfmu.fmus.quadfmu_sequencer import QuadSequencer
from quadfmu.fmus.quadfmu_attitude import QuadAttitudeController
from quadfmu.fmus.quadfmu_position import QuadPositionController
from quadfmu.orchestrator import ScenarioError, parse_scenario, prepare_system, run_scenario

CLASSES = {"QuadSequencer": QuadSequencer, "QuadPositionController": QuadPositionController,
           "QuadAttitudeController": QuadAttitudeController}


def first_point(t_switch: float, t0: float, h: float, n: int) -> int:
    """The master's event rule (orchestrator/README.md): the first communication point
    t_k = t0 + k h with t_k >= t_switch - h/1000 (0 before the start), found by walking
    the grid."""
    k = 0
    while k <= n and t0 + k * h < t_switch - h / 1000:
        k += 1
    return k


def random_channel(rng: random.Random, t0: float, h: float, n: int, values):
    """Increasing switch times: on the grid (as k h, or as a sum of steps), near a grid
    point within the h/1000 tolerance either way, or anywhere; not in (t0, t0 + h/1000]."""
    count = rng.randint(0, SLOTS)
    times = set()
    while len(times) < count:
        k = rng.randint(-3, n + 2)
        kind = rng.random()
        if kind < 0.3:
            t = t0 + k * h
        elif kind < 0.45:
            t = t0 + sum([h] * max(k, 0))
        elif kind < 0.7:
            t = t0 + k * h + rng.choice([-1, 1]) * rng.uniform(0.1, 2.0) * h / 1000
        else:
            t = t0 + rng.uniform(-3, n + 2) * h
        if not t0 < t <= t0 + h / 1000:
            times.add(t)
    times = sorted(times)
    return rng.choice(values), times, [rng.choice(values) for _ in times]


def slots(times, fill):
    return tuple(times) + (fill,) * (SLOTS - len(times))


@pytest.mark.parametrize("seed", range(200))
def test_the_output_at_each_point_is_the_last_switch_the_master_would_have_applied(seed):
    """For random increasing sequences, the model driven as a host drives a source
    (reset at t0, then step(t_k, h) gives the value at t_{k+1}) outputs at every point
    the value of the last switch whose first point (the master's event rule) is <= k."""
    rng = random.Random(seed)
    h = rng.choice([0.01, 0.005, 0.001, 0.1, 1 / 3])
    t0 = rng.choice([0.0, 0.25, -1.0, 100.0])
    n = rng.randint(1, 300)
    m0, mt, mv = random_channel(rng, t0, h, n, MODES)
    e0, et, ev = random_channel(rng, t0, h, n, (False, True))
    model = FlightSequence(mode0=m0, mode_count=len(mt), mode_t=slots(mt, 0.0), mode_values=slots(mv, 2),
                           enable0=e0, enable_count=len(et), enable_t=slots(et, 0.0),
                           enable_values=slots(ev, True))
    model.reset(t0)
    got = [(model.mode, model.enable)]
    for k in range(n):
        model.step(t0 + k * h, h)
        got.append((model.mode, model.enable))
    for initial, times, values, col in ((m0, mt, mv, 0), (e0, et, ev, 1)):
        points = [first_point(t, t0, h, n) for t in times]
        want = []
        for k in range(n + 1):
            applied = [v for p, v in zip(points, values) if p <= k]
            want.append(applied[-1] if applied else initial)
        assert [g[col] for g in got] == want


@pytest.mark.parametrize("seed", range(40))
def test_with_a_lead_the_output_at_each_point_is_the_value_lead_steps_later(seed):
    """lead = n: from the first step on, the output at t_k is what the sequence without lead
    gives at t_(k+n) (the point where a controller that computes ahead applies its command);
    at t0 it is the value at t0."""
    rng = random.Random(1000 + seed)
    h = rng.choice([0.01, 0.005, 0.1])
    t0 = rng.choice([0.0, 0.25])
    n = rng.randint(5, 200)
    lead = rng.randint(1, 8)
    m0, mt, mv = random_channel(rng, t0, h, n + lead, MODES)
    e0, et, ev = random_channel(rng, t0, h, n + lead, (False, True))
    kw = dict(mode0=m0, mode_count=len(mt), mode_t=slots(mt, 0.0), mode_values=slots(mv, 2), enable0=e0,
              enable_count=len(et), enable_t=slots(et, 0.0), enable_values=slots(ev, True))
    plain, ahead = FlightSequence(**kw), FlightSequence(**kw, lead=lead)
    plain.reset(t0)
    ahead.reset(t0)
    assert (ahead.mode, ahead.enable) == (plain.mode, plain.enable)
    want = []
    for k in range(n + lead):
        plain.step(t0 + k * h, h)
        want.append((plain.mode, plain.enable))
    for k in range(n):
        ahead.step(t0 + k * h, h)
        assert (ahead.mode, ahead.enable) == want[k + lead], k


@pytest.mark.parametrize("lead", [-1, 9, 1.5, True])
def test_a_lead_out_of_range_is_refused_naming_it(lead):
    from quadfmu.plant.validation import ParameterError
    with pytest.raises(ParameterError) as e:
        FlightSequence(lead=lead)
    assert e.value.name == "lead"


def _flight(sequencer: bool, mode_switches, enable_switches, h=0.01, stop=1.0):
    """The position and attitude controllers alone (inputs at their start values), their
    discrete inputs driven by [[events]] or by the sequencer."""
    fmus = {"position": {"fmu": "QuadPositionController"}, "attitude": {"fmu": "QuadAttitudeController"}}
    data = {"scenario": {"name": "seq", "step_size": h, "stop_time": stop},
            "record": {"signals": ["position.*", "attitude.*", "position.mode", "attitude.enable"]}}
    if sequencer:
        params = {"mode0": 0, "mode_count": len(mode_switches), "enable0": False,
                  "enable_count": len(enable_switches)}
        for i, (t, v) in enumerate(mode_switches, 1):
            params.update({f"mode_t_{i}": t, f"mode_{i}": v})
        for i, (t, v) in enumerate(enable_switches, 1):
            params.update({f"enable_t_{i}": t, f"enable_{i}": v})
        fmus["sequencer"] = {"fmu": "QuadSequencer", "parameters": params}
        data["connections"] = [{"from": "sequencer", "to": "position", "match": "name"},
                               {"from": "sequencer", "to": "attitude", "match": "name"}]
    else:
        fmus["position"]["parameters"] = {"mode": 0}
        fmus["attitude"]["parameters"] = {"enable": False}
        data["events"] = ([{"time": t, "set": {"position.mode": v}} for t, v in mode_switches]
                          + [{"time": t, "set": {"attitude.enable": v}} for t, v in enable_switches])
    data["fmus"] = fmus
    r = run_scenario(parse_scenario(data, file="seq.toml"), resolver=CLASSES, in_process=True, plots=False)
    assert r.status == "completed", r.message
    return r


@pytest.mark.parametrize("seed", range(3))
def test_a_flight_with_the_sequencer_records_what_the_same_events_give(seed):
    """The controllers see, and compute from, the same discrete inputs at every row: every
    column the two runs share is bit-identical. (A switch that first shows at the stop
    time is left out: the master applies no event there, the sequencer shows it in the
    last row.)"""
    rng = random.Random(seed)
    mode = sorted(rng.sample([0.0, 0.1, 0.25, 0.2999, 0.31, 0.5, 0.65, 0.9, 0.985], 4))
    enable = sorted(rng.sample([0.0, 0.05, 0.3, 0.42, 0.7], 3))
    # every switch changes the mode (from mode0 = 0 on): a flight where nothing switches
    # would pass the comparison with its events trivially
    values = [0]
    for _ in mode:
        values.append(rng.choice([m for m in MODES if m != values[-1]]))
    mode_switches = list(zip(mode, values[1:]))
    enable_switches = [(t, not (i % 2)) for i, t in enumerate(enable)]
    a = _flight(False, mode_switches, enable_switches)
    b = _flight(True, mode_switches, enable_switches)
    assert set(b.names) - set(a.names) == {"sequencer.mode", "sequencer.enable"}
    for name in a.names:
        assert np.array_equal(a.signal(name), b.signal(name)), name
    assert np.array_equal(b.signal("sequencer.mode"), b.signal("position.mode"))
    # the recorded inputs are the switches, at the points the master's event rule gives
    n = len(b.time) - 1
    for signal, initial, switches in (("position.mode", 0, mode_switches),
                                      ("attitude.enable", False, enable_switches)):
        points = [first_point(t, 0.0, 0.01, n) for t, _ in switches]
        want = []
        for k in range(n + 1):
            applied = [v for p, (_, v) in zip(points, switches) if p <= k]
            want.append(float(applied[-1] if applied else initial))
        assert list(b.signal(signal)) == want, signal
    assert len(set(b.signal("position.mode"))) > 1


def _init(**values):
    s = QuadSequencer(instance_name="seq")
    for name, value in values.items():
        typ = type(s.vars[s.vr[name]]).__name__
        getattr(s, f"set_{typ.lower()}")([s.vr[name]], [value])
    s.setup_experiment(0.0)
    s.enter_initialization_mode()
    s.exit_initialization_mode()
    return s


#: bad sequences: parameter values, the parameter named, what the message says
BAD_SEQUENCES = [
    ({"mode_count": 2, "mode_t_1": 4.5, "mode_t_2": 4.5}, "'mode_t_2'", "switch times must increase"),
    ({"mode_count": 2, "mode_t_1": 6.0, "mode_t_2": 4.5}, "'mode_t_2'", "switch times must increase"),
    ({"enable_count": 1, "enable_t_1": float("nan")}, "'enable_t_1'", "must be finite"),
    ({"mode_count": 1, "mode_1": 3}, "'mode_1'", "must be a mode (0, 1, 2)"),
    ({"mode0": -1}, "'mode0'", "must be a mode"),
    ({"mode_count": 9}, "'mode_count'", "must be an integer in [0, 8]"),
    ({"mode_t_1": 4.5}, "'mode_t_1'", "switch 1 is set (mode_t_1 = 4.5) but mode_count = 0"),
    ({"enable_count": 1, "enable_t_2": 0.0, "enable_2": False}, "'enable_2'", "but enable_count = 1"),
]


@pytest.mark.parametrize("values, name, reason", BAD_SEQUENCES)
def test_bad_sequences_are_refused_at_initialization_naming_the_parameter(values, name, reason):
    s = _init(**values)
    assert s.error is not None and f"invalid parameter {name}" in s.error and reason in s.error, s.error
    assert "\n" not in s.error
    assert s.do_step(0.0, 0.01) is False            # every step refused (fmi2Discard), no exception


@pytest.mark.parametrize("values, name, reason", BAD_SEQUENCES)
def test_bad_sequences_are_refused_by_the_built_fmu_naming_the_parameter(quad_fmus, values, name, reason,
                                                                         tmp_path):
    """The same refusals through the FMU a host loads: under our master the run is bad input,
    at initialization, in one line naming the instance and the parameter; a plain fmpy host
    that ignores the log and steps anyway gets fmi2Discard, and frees the instance."""
    from fmpy import extract, read_model_description
    from fmpy.fmi1 import FMICallException
    from fmpy.fmi2 import FMU2Slave

    sc = parse_scenario({"scenario": {"name": "s", "step_size": 0.01, "stop_time": 0.1},
                         "fmus": {"sequencer": {"fmu": "QuadSequencer", "parameters": values}}}, file="s.toml")
    r = run_scenario(sc, resolver=quad_fmus, plots=False)
    assert r.status == "failed" and r.bad_input, r.message
    assert r.failure["phase"] == "initialization" and r.failure["fmu"] == "sequencer", r.failure
    assert f"sequencer: invalid parameter {name}" in r.message and reason in r.message, r.message
    assert "\n" not in r.message

    path = str(quad_fmus["QuadSequencer"])
    md = read_model_description(path)
    var = {v.name: v for v in md.modelVariables}
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=extract(path, str(tmp_path / "seq")),
                    modelIdentifier=md.coSimulation.modelIdentifier, instanceName="sequencer")
    fmu.instantiate()
    try:
        for key, value in values.items():
            getattr(fmu, f"set{var[key].type}")([var[key].valueReference], [value])
        fmu.setupExperiment(startTime=0.0)
        fmu.enterInitializationMode()
        fmu.exitInitializationMode()
        with pytest.raises(FMICallException) as e:
            fmu.doStep(currentCommunicationPoint=0.0, communicationStepSize=0.01)
        assert e.value.status == 2, e.value          # fmi2Discard
        fmu.terminate()
    finally:
        fmu.freeInstance()


@pytest.mark.parametrize("parameters, needle", [
    ({"mode_9": 1}, "unknown variable 'sequencer.mode_9'"),
    ({"modes_t_1": 1.0}, "unknown variable 'sequencer.modes_t_1' (did you mean 'mode_t_1'"),
    ({"mode_1": 1.5}, "'sequencer.mode_1' is Integer: expected an integer, got a number"),
    ({"enable_1": 1}, "'sequencer.enable_1' is Boolean: expected true or false"),
    ({"mode_t_1": "4.5"}, "'sequencer.mode_t_1' is Real: expected a number"),
])
def test_a_name_the_sequencer_lacks_or_a_value_of_the_wrong_type_is_a_scenario_error(parameters, needle):
    sc = parse_scenario({"scenario": {"name": "s", "step_size": 0.01, "stop_time": 1.0},
                         "fmus": {"sequencer": {"fmu": "QuadSequencer", "parameters": parameters}}},
                        file="s.toml")
    with pytest.raises(ScenarioError) as e:
        prepare_system(sc, CLASSES, in_process=True)
    assert needle in str(e.value) and str(e.value).startswith("s.toml: fmus.sequencer.parameters.")


def test_without_switches_it_holds_its_initial_values():
    s = _init()
    assert s.error is None
    outs = []
    for k in range(50):
        s.do_step(k * 0.01, 0.01)
        outs.append((s.get_integer([s.vr["mode"]])[0], s.get_boolean([s.vr["enable"]])[0]))
    assert set(outs) == {(2, True)}           # the controllers' own defaults


def test_outputs_read_in_initialization_mode_follow_parameters_set_there():
    """FMI 2.0 allows setting a fixed parameter in initialization mode (Ecos 0.7.2 sets the
    archive's start values after fmi2EnterInitializationMode): the outputs a host reads
    there follow it, for a source (the sequencer) and for a controller (its parameters
    and inputs), as they do after fmi2ExitInitializationMode."""
    s = QuadSequencer(instance_name="seq")
    s.setup_experiment(0.0)
    s.enter_initialization_mode()
    assert s.get_integer([s.vr["mode"]]) == [2]
    s.set_integer([s.vr["mode0"]], [0])
    s.set_boolean([s.vr["enable0"]], [False])
    assert s.get_integer([s.vr["mode"]]) == [0] and s.get_boolean([s.vr["enable"]]) == [False]
    s.exit_initialization_mode()
    assert s.get_integer([s.vr["mode"]]) == [0] and s.error is None

    def thrust(m_late: bool) -> float:
        c = QuadPositionController(instance_name="pos")
        c.setup_experiment(0.0)
        if not m_late:
            c.set_real([c.vr["m"]], [0.6])
        c.enter_initialization_mode()
        if m_late:
            c.set_real([c.vr["m"]], [0.6])
        c.set_integer([c.vr["mode"]], [1])             # take-off: T = m (g + a_takeoff)
        return c.get_real([c.vr["T"]])[0]
    assert thrust(True) == thrust(False) == 0.6 * (9.81 + 0.5)
