"""Co-simulation semantics of the master, checked with tiny fixture FMUs."""
from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np
import pytest

from quadfmu.orchestrator import ScenarioError, parse_scenario, run_scenario
from quadfmu.orchestrator import prepare_system

H = 0.01


def scenario(fmu_table, connections=(), stop=1.0, step=H, algorithm="gauss-seidel", **extra):
    """A scenario that records every output of every FMU (unless `record` is given)."""
    extra.setdefault("record", {"signals": [f"{k}.*" for k in fmu_table]})
    data = {
        "scenario": {"name": "t", "step_size": step, "stop_time": stop, "algorithm": algorithm},
        "fmus": {k: ({"fmu": v} if isinstance(v, str) else v) for k, v in fmu_table.items()},
        "connections": [{"from": a, "to": b} for a, b in connections],
    }
    data.update(extra)
    return parse_scenario(data, file="t.toml")


def discrete_integral(u, x0, h):
    """x[k+1] = x[k] + h * u[k], with the same float operations as the fixture."""
    x = [x0]
    for k in range(len(u) - 1):
        x.append(x[-1] + h * u[k])
    return np.array(x)


# --------------------------------------------------------------------------- exchange


def test_source_to_integrator_reproduces_the_discrete_integral(fx_fmus):
    sc = scenario({"src": {"fmu": "OrchFxSource", "parameters": {"amp": 2.0, "omega": 3.0}},
                   "int": {"fmu": "OrchFxIntegrator", "parameters": {"x0": 0.25}}},
                  [("src.y", "int.u")])
    r = run_scenario(sc, resolver=fx_fmus)
    assert r.status == "completed", r.message
    assert r.steps == 100 and len(r.time) == 101
    y, x = r.signal("src.y"), r.signal("int.x")
    # the source holds sin at the communication points
    assert np.array_equal(y, 2.0 * np.sin(3.0 * r.time)) or np.allclose(y, 2.0 * np.sin(3.0 * r.time), rtol=0, atol=1e-15)
    assert np.array_equal(x, discrete_integral(y, 0.25, H))
    # neither output has direct feedthrough: the integrator samples the source at t
    # before the source advances, so it steps first
    assert r.order == ["int", "src"]


def test_jacobi_equals_gauss_seidel_without_feedthrough_edges(fx_fmus):
    conns = [("src.y", "int.u")]
    fm = {"src": "OrchFxSource", "int": "OrchFxIntegrator"}
    gs = run_scenario(scenario(fm, conns), resolver=fx_fmus)
    ja = run_scenario(scenario(fm, conns, algorithm="jacobi"), resolver=fx_fmus)
    assert np.array_equal(gs.values, ja.values)


def test_jacobi_delays_a_feedthrough_edge_by_one_step(fx_fmus):
    fm = {"src": "OrchFxSource",
          "g1": {"fmu": "OrchFxGain", "parameters": {"k": 3.0}},
          "g2": {"fmu": "OrchFxGain", "parameters": {"k": -0.5}}}
    conns = [("src.y", "g1.u"), ("g1.y", "g2.u")]
    gs = run_scenario(scenario(fm, conns), resolver=fx_fmus)
    ja = run_scenario(scenario(fm, conns, algorithm="jacobi"), resolver=fx_fmus)
    # g1 samples src before src advances; g2 reads g1's fresh output; ties keep file order
    assert gs.order == ["g1", "src", "g2"]
    for r in (gs, ja):
        # src -> g1 starts from a state output: g1 samples it at t_k in both schemes, and the
        # row of t_k holds the source's value and the gain's output computed from it
        # (the last row included: the gains take one more step from the last point)
        assert np.array_equal(r.signal("g1.y"), 3.0 * r.signal("src.y"))
    # Gauss-Seidel: g2 uses g1's fresh output of the same step
    assert np.array_equal(gs.signal("g2.y"), -0.5 * gs.signal("g1.y"))
    # Jacobi: g2 uses g1's output of the previous communication point
    assert np.array_equal(ja.signal("g2.y")[1:], -0.5 * ja.signal("g1.y")[:-1])
    assert not np.array_equal(gs.signal("g2.y"), ja.signal("g2.y"))


def test_feedback_through_a_state_output_is_ordered(fx_fmus):
    fm = {"g": {"fmu": "OrchFxGain", "parameters": {"k": -2.0}},
          "int": {"fmu": "OrchFxIntegrator", "parameters": {"x0": 1.0}}}
    r = run_scenario(scenario(fm, [("int.x", "g.u"), ("g.y", "int.u")]), resolver=fx_fmus)
    assert r.status == "completed"
    assert r.order == ["g", "int"]
    x = [1.0]
    for _ in range(100):
        x.append(x[-1] + H * (-2.0 * x[-1]))
    assert np.array_equal(r.signal("int.x"), np.array(x))


def test_algebraic_loop_of_two_feedthrough_gains_is_refused(fx_fmus):
    fm = {"a": "OrchFxGain", "b": "OrchFxGain"}
    sc = scenario(fm, [("a.y", "b.u"), ("b.y", "a.u")])
    with pytest.raises(ScenarioError) as e:
        prepare_system(sc, fx_fmus)
    msg = str(e.value)
    assert msg.startswith("t.toml: connections: algebraic loop a -> b -> a")
    assert "direct feedthrough" in msg and "\n" not in msg
    # Jacobi delays every connection by one step and can run the loop
    r = run_scenario(sc, resolver=fx_fmus, algorithm="jacobi")
    assert r.status == "completed"


@pytest.mark.parametrize("n", [2, 3])
@pytest.mark.parametrize("in_process", [False, True], ids=["fmi", "in-process"])
def test_a_loop_without_feedthrough_is_exchanged_at_the_communication_points(fx_fmus, fx_classes, n,
                                                                              in_process):
    """A ring of integrators, each output without direct feedthrough: no stepping order lets
    every unit sample its source before the source steps, so under Gauss-Seidel every such
    connection carries the value at t_k, as Jacobi's do: the two give the same record, which is
    the forward-Euler recurrence x_i[k+1] = x_i[k] + h x_(i-1)[k]."""
    fm = {f"i{j}": {"fmu": "OrchFxIntegrator", "parameters": {"x0": 0.5 + j}} for j in range(n)}
    conns = [(f"i{j}.x", f"i{(j + 1) % n}.u") for j in range(n)]
    resolver = fx_classes if in_process else fx_fmus
    gs = run_scenario(scenario(fm, conns), resolver=resolver, in_process=in_process)
    ja = run_scenario(scenario(fm, conns, algorithm="jacobi"), resolver=resolver, in_process=in_process)
    assert gs.status == ja.status == "completed", (gs.message, ja.message)
    assert np.array_equal(gs.values, ja.values)
    x = [[0.5 + j] for j in range(n)]
    for _ in range(100):
        last = [xi[-1] for xi in x]
        for j in range(n):
            x[j].append(last[j] + H * last[(j - 1) % n])
    for j in range(n):
        assert np.array_equal(gs.signal(f"i{j}.x"), np.array(x[j]))


def test_a_loop_through_a_gain_keeps_the_gains_fresh_output(fx_fmus):
    """A loop of integrators through a feedthrough gain: the gain steps before the unit it
    feeds, which reads its fresh output; the integrators' connections carry the values at t_k."""
    fm = {"a": {"fmu": "OrchFxIntegrator", "parameters": {"x0": 1.0}},
          "b": {"fmu": "OrchFxIntegrator", "parameters": {"x0": 0.0}},
          "g": {"fmu": "OrchFxGain", "parameters": {"k": -2.0}}}
    conns = [("a.x", "b.u"), ("b.x", "g.u"), ("g.y", "a.u")]
    r = run_scenario(scenario(fm, conns), resolver=fx_fmus)
    assert r.status == "completed", r.message
    a, b = [1.0], [0.0]
    for _ in range(100):
        a_k, b_k = a[-1], b[-1]
        a.append(a_k + H * (-2.0 * b_k))
        b.append(b_k + H * a_k)
    assert np.array_equal(r.signal("a.x"), np.array(a)) and np.array_equal(r.signal("b.x"), np.array(b))


def test_feedthrough_self_loop_is_refused(fx_fmus):
    sc = scenario({"a": "OrchFxGain"}, [("a.y", "a.u")])
    with pytest.raises(ScenarioError, match=r"algebraic loop a -> a"):
        prepare_system(sc, fx_fmus)


# --------------------------------------------------------------------------- events and parameters


def test_event_takes_effect_in_the_step_starting_at_its_time(fx_fmus):
    fm = {"src": {"fmu": "OrchFxSource", "parameters": {"offset": 1.0}},
          "g": {"fmu": "OrchFxGain", "parameters": {"k": 0.5}}}
    ev = [{"time": 0.5, "set": {"g.k": 2.0}},
          {"time": 0.703, "set": {"g": {"negate": True}}}]      # off grid: applies at 0.71
    r = run_scenario(scenario(fm, [("src.y", "g.u")], events=ev), resolver=fx_fmus)
    assert r.status == "completed"
    t, u, y = r.time, r.signal("src.y"), r.signal("g.y")
    k_of_step = np.where(t[:-1] < 0.5 - 1e-9, 0.5, 2.0)
    sign = np.where(t[:-1] < 0.71 - 1e-9, 1.0, -1.0)
    assert np.array_equal(y[:-1], sign * k_of_step * u[:-1])
    # the first output computed with the new gain is recorded at the event's time, 0.5 s
    i = int(round(0.5 / H))
    assert y[i - 1] == 0.5 * u[i - 1] and y[i] == 2.0 * u[i]


def test_typed_parameters_reach_the_fmu(fx_fmus):
    fm = {"src": {"fmu": "OrchFxSource", "parameters": {"offset": 2.0, "amp": 0.0}},
          "g": {"fmu": "OrchFxGain", "parameters": {"k": 1.5, "scale_exp": 2, "label": "x"}}}
    r = run_scenario(scenario(fm, [("src.y", "g.u")]), resolver=fx_fmus)
    assert np.all(r.signal("g.y")[1:] == 1.5 * 100.0 * 2.0)


@pytest.mark.parametrize("params, needle", [
    ({"k": "fast"}, "fmus.g.parameters.k: 'g.k' is Real: expected a number, got a string"),
    ({"scale_exp": 1.5}, "fmus.g.parameters.scale_exp: 'g.scale_exp' is Integer: expected an integer"),
    ({"negate": 1}, "fmus.g.parameters.negate: 'g.negate' is Boolean: expected true or false"),
    ({"y": 1.0}, "fmus.g.parameters.y: 'g.y' is an output"),
    ({"kk": 1.0}, "fmus.g.parameters.kk: unknown variable 'g.kk' (did you mean 'k'?)"),
])
def test_bad_parameters_are_reported_with_their_key(fx_fmus, params, needle):
    sc = scenario({"g": {"fmu": "OrchFxGain", "parameters": params}})
    with pytest.raises(ScenarioError) as e:
        prepare_system(sc, fx_fmus)
    assert needle in str(e.value)


@pytest.mark.parametrize("sets, needle", [
    ({"g.scale_exp": 2}, "parameter 'g.scale_exp' is fixed"),
    ({"g.u": 1.0}, "input 'g.u' is connected from 'src.y' (connections[0])"),
    ({"g.y": 1.0}, "'g.y' is an output"),
    ({"g.k": True}, "'g.k' is Real: expected a number, got a boolean"),
])
def test_bad_events_are_refused(fx_fmus, sets, needle):
    sc = scenario({"src": "OrchFxSource", "g": "OrchFxGain"}, [("src.y", "g.u")],
                  events=[{"time": 0.1, "set": sets}])
    with pytest.raises(ScenarioError) as e:
        prepare_system(sc, fx_fmus)
    assert needle in str(e.value) and str(e.value).startswith("t.toml: events[0].set.")


@pytest.mark.parametrize("conn, needle", [
    (("src.y", "g.y"), "connections[0].to: 'g.y' is an output"),
    (("g.u", "src.y"), "connections[0].from: 'g.u' is an input; connections go from an output"),
    (("g.w", "src.y"), "connections[0].from: unknown variable 'g.w' (FMU 'g' has outputs: y)"),
    (("src.count", "g.u"), "connections[0]: 'src.count' is Integer and 'g.u' is Real; a connection "
                           "joins two variables of one type"),
    (("src.yy", "g.u"), "connections[0].from: unknown variable 'src.yy' (did you mean 'y'?)"),
])
def test_bad_connections_are_refused(fx_fmus, conn, needle):
    sc = scenario({"src": "OrchFxSource", "g": "OrchFxGain"}, [conn])
    with pytest.raises(ScenarioError) as e:
        prepare_system(sc, fx_fmus)
    assert needle in str(e.value)


def test_two_connections_into_one_input_are_refused(fx_fmus):
    sc = scenario({"src": "OrchFxSource", "g": "OrchFxGain"}, [("src.y", "g.u"), ("src.t", "g.u")])
    with pytest.raises(ScenarioError, match=r"connections\[1\]\.to: input 'g.u' is already "
                                            r"connected from 'src.y' \(connections\[0\]\)"):
        prepare_system(sc, fx_fmus)


def test_match_by_name_with_prefixes(fx_fmus):
    data = {"scenario": {"step_size": H, "stop_time": 0.1},
            "fmus": {"g": {"fmu": "OrchFxGain", "parameters": {"k": 2.0}}, "st": {"fmu": "OrchFxStopper"},
                     "src": {"fmu": "OrchFxSource"}},
            "connections": [{"from": "src.y", "to": "g.u"},
                            {"from": "g", "to": "st", "match": "name", "prefix_from": "y", "prefix_to": "u"}]}
    refs, system, plan = prepare_system(parse_scenario(data, file="m.toml"), fx_fmus)
    assert [(l.src_fmu, l.src.name, l.dst_fmu, l.dst.name) for l in system.links][1] == ("g", "y", "st", "u")
    data["connections"][1] = {"from": "g", "to": "st", "match": "name"}
    with pytest.raises(ScenarioError, match=r"connections\[1\]: no output of 'g' matches an input of 'st'"):
        prepare_system(parse_scenario(data, file="m.toml"), fx_fmus)


def test_unknown_model_name_lists_known_models(fx_fmus):
    sc = scenario({"g": "OrchFxGian"})
    with pytest.raises(ScenarioError, match=r"fmus\.g\.fmu: unknown FMU model 'OrchFxGian' \(known models: "):
        prepare_system(sc, fx_fmus)
    with pytest.raises(ScenarioError, match=r"no FMU resolver was given"):
        prepare_system(sc, None)


# --------------------------------------------------------------------------- failures


def test_discard_mid_run_keeps_the_results_up_to_the_failure(fx_fmus):
    fm = {"src": "OrchFxSource", "st": {"fmu": "OrchFxStopper", "parameters": {"t_fail": 0.3}}}
    conns = [("src.y", "st.u")]
    r = run_scenario(scenario(fm, conns), resolver=fx_fmus)
    assert r.status == "failed" and not r.passed and not r.bad_input
    assert r.message == "st: doStep at t=0.3s returned fmi2Discard: cannot step past t=0.3"
    assert r.steps == 30 and r.time[-1] == pytest.approx(0.3) and r.sim_s == pytest.approx(0.3)
    full = run_scenario(scenario({"src": "OrchFxSource", "st": "OrchFxStopper"}, conns), resolver=fx_fmus)
    assert np.array_equal(r.values[:-1], full.values[:30])
    # at t = 0.3 s the source's state is known; the stopper's input and output that hold
    # at 0.3 s were never computed (its step from 0.3 s failed)
    state = ~r.sampled_at_start
    assert np.array_equal(r.values[-1, state], full.values[30, state])
    assert np.isnan(r.values[-1, ~state]).all()
    assert any("cannot step past" in e.message for e in r.logs["st"])


def test_fatal_mid_run_is_reported_and_later_runs_still_work(fx_fmus):
    fm = {"src": "OrchFxSource",
          "st": {"fmu": "OrchFxStopper", "parameters": {"t_fail": 0.2, "mode": 1}}}
    r = run_scenario(scenario(fm, [("src.y", "st.u")]), resolver=fx_fmus)
    assert r.status == "failed"
    assert r.message.startswith("st: doStep at t=0.2s returned fmi2Fatal: ")
    assert "model blew up at t=0.2" in r.message
    assert r.steps == 20
    again = run_scenario(scenario({"src": "OrchFxSource", "st": "OrchFxStopper"}, [("src.y", "st.u")]),
                         resolver=fx_fmus)
    assert again.status == "completed"


def test_fmu_refusing_a_parameter_at_initialization(fx_fmus):
    r = run_scenario(scenario({"p": {"fmu": "OrchFxPicky", "parameters": {"limit": -1.0}}}), resolver=fx_fmus)
    assert r.status == "failed" and r.bad_input
    assert r.failure["phase"] == "initialization"
    assert "p: fmi2ExitInitializationMode returned fmi2Fatal" in r.message
    # the first message of severity Error logged during the call, not the wrapper's summary
    assert r.message.endswith("invalid parameter 'limit': must be > 0, got -1.0")
    assert len(r.time) == 0


def test_fmu_refusing_a_parameter_by_logging_an_error(fx_fmus, fx_classes):
    sc = scenario({"src": "OrchFxSource",
                   "p": {"fmu": "OrchFxPicky", "parameters": {"limit": 0.0, "refuse_by": 1}}})
    for r in (run_scenario(sc, resolver=fx_fmus), run_scenario(sc, resolver=fx_classes, in_process=True)):
        assert r.status == "failed" and r.bad_input and r.failure["phase"] == "initialization"
        assert r.message == ("p: fmi2ExitInitializationMode logged fmi2Error: "
                             "invalid parameter 'limit': must be > 0, got 0.0")
        assert r.steps == 0


def test_divergence_guard_stops_at_the_first_bad_point(fx_fmus):
    fm = {"g": {"fmu": "OrchFxGain", "parameters": {"k": 50.0}},
          "int": {"fmu": "OrchFxIntegrator", "parameters": {"x0": 1.0}}}
    r = run_scenario(scenario(fm, [("int.x", "g.u"), ("g.y", "int.u")], stop=2.0,
                              abort={"signals": ["int.x"], "max_abs": 1000.0}), resolver=fx_fmus)
    assert r.status == "diverged" and not r.passed
    x = r.signal("int.x")
    assert abs(x[-1]) > 1000.0 and np.all(np.abs(x[:-1]) <= 1000.0)
    assert np.array_equal(x, 1.5 ** np.arange(len(x)))     # x[k+1] = x[k] + 0.01 * 50 * x[k]
    k = len(x) - 1
    assert r.message.startswith(f"diverged at t = {k * H:.6g} s: int.x = {x[-1]:.6g}")


def test_divergence_guard_catches_nan(fx_fmus):
    fm = {"src": {"fmu": "OrchFxSource", "parameters": {"offset": 1.0}}, "g": "OrchFxGain",
          "int": "OrchFxIntegrator"}
    r = run_scenario(scenario(fm, [("src.y", "g.u"), ("g.y", "int.u")], stop=1.0,
                              events=[{"time": 0.25, "set": {"g.k": math.nan}}],
                              abort={"signals": ["int.x"]}), resolver=fx_fmus)
    assert r.status == "diverged"
    # g computes nan in the step from 0.25 and int, stepped after g, integrates it at once
    assert r.order == ["g", "src", "int"]
    assert r.time[-1] == pytest.approx(0.26)
    assert np.all(np.isfinite(r.signal("int.x")[:-1]))
    assert r.message == "diverged at t = 0.26 s: int.x = nan"


# --------------------------------------------------------------------------- in-process unit


def test_in_process_unit_is_bit_identical_to_the_fmu(fx_fmus, fx_classes):
    fm = {"src": {"fmu": "OrchFxSource", "parameters": {"amp": 1.3, "omega": 7.0}},
          "g": {"fmu": "OrchFxGain", "parameters": {"k": 0.7, "scale_exp": 1}},
          "g2": {"fmu": "OrchFxGain", "parameters": {"k": -3.0}},
          "int": {"fmu": "OrchFxIntegrator", "parameters": {"x0": 0.1}}}
    conns = [("src.y", "g.u"), ("g.y", "int.u"), ("int.x", "g2.u")]
    ev = [{"time": 0.3, "set": {"g.k": 1.9, "g.negate": True}}, {"time": 0.6, "set": {"src.offset": 0.5}}]
    for alg in ("gauss-seidel", "jacobi"):
        sc = scenario(fm, conns, algorithm=alg, events=ev, record={"signals": ["src.*", "g2.y"]})
        a = run_scenario(sc, resolver=fx_fmus)
        b = run_scenario(sc, resolver=fx_classes, in_process=True)
        assert a.status == b.status == "completed"
        assert a.names == b.names and a.order == b.order
        assert np.array_equal(a.values, b.values)


def test_in_process_failures_match_the_fmu(fx_fmus, fx_classes):
    for params, status in (({"t_fail": 0.3}, "fmi2Discard"), ({"t_fail": 0.3, "mode": 1}, "fmi2Fatal")):
        sc = scenario({"src": "OrchFxSource", "st": {"fmu": "OrchFxStopper", "parameters": params}},
                      [("src.y", "st.u")])
        a = run_scenario(sc, resolver=fx_fmus)
        b = run_scenario(sc, resolver=fx_classes, in_process=True)
        assert a.failure["status"] == b.failure["status"] == status
        assert np.array_equal(a.values, b.values, equal_nan=True)
    sc = scenario({"p": {"fmu": "OrchFxPicky", "parameters": {"limit": 0.0}}})
    b = run_scenario(sc, resolver=fx_classes, in_process=True)
    assert b.bad_input and "must be > 0, got 0.0" in b.message


def test_in_process_needs_classes(fx_fmus):
    sc = scenario({"g": "OrchFxGain"})
    with pytest.raises(ScenarioError, match=r"in-process runs need a pythonfmu Fmi2Slave subclass"):
        prepare_system(sc, fx_fmus, in_process=True)


# --------------------------------------------------------------------------- Integer, Boolean


@pytest.mark.parametrize("algorithm", ["gauss-seidel", "jacobi"])
@pytest.mark.parametrize("in_process", [False, True], ids=["fmi", "in-process"])
def test_integer_and_boolean_signals_are_connected_like_real_ones(fx_fmus, fx_classes, algorithm, in_process):
    """src.count (Integer, no feedthrough) -> sw.n; sw.off (Boolean, feedthrough) -> g.negate;
    an event switches sw.on off at 0.5 s. The discrete signals follow the same sampling
    rules as Real ones: the switch samples the source at t_k; Gauss-Seidel hands sw.off to
    the gain in the same step, Jacobi one step later."""
    sc = scenario({"src": "OrchFxSource", "sw": "OrchFxSwitch", "g": "OrchFxGain"},
                  [("src.count", "sw.n"), ("sw.off", "g.negate"), ("src.y", "g.u")], algorithm=algorithm,
                  events=[{"time": 0.5, "set": {"sw.on": False}}],
                  record={"signals": ["src.*", "sw.*", "g.*", "sw.n", "g.negate"]})
    r = run_scenario(sc, resolver=fx_classes if in_process else fx_fmus, in_process=in_process)
    assert r.status == "completed", r.message
    k = np.arange(len(r.time))
    count, n, twice = r.signal("src.count"), r.signal("sw.n"), r.signal("sw.twice")
    assert np.array_equal(count, k)                       # one doStep per point
    assert np.array_equal(n, count) and np.array_equal(twice, 2 * count)
    on = k < 50
    assert np.array_equal(r.signal("sw.off"), (~on).astype(float))
    assert np.array_equal(r.signal("sw.y"), np.where(on, count, -count).astype(float))
    negate = r.signal("g.negate")
    lag = 0 if algorithm == "gauss-seidel" else 1
    want = np.concatenate([[0.0] * (50 + lag), [1.0] * (len(k) - 50 - lag)])
    assert np.array_equal(negate, want)
    # src.y -> g.u starts from a state output: sampled at t_k in both schemes
    assert np.array_equal(r.signal("g.y"), np.where(want > 0, -1.0, 1.0) * r.signal("src.y"))
    # Real variables first in the buffer, then Integer, then Boolean, per FMU
    sw = [n for n in r.names if n.startswith("sw.")]
    assert sw[0] == "sw.y" and set(sw[1:3]) == {"sw.n", "sw.twice"} and sw[3] == "sw.off"


@pytest.mark.parametrize("conn, needle", [
    (("src.y", "sw.n"), "connections[0]: 'src.y' is Real and 'sw.n' is Integer"),
    (("sw.twice", "g.negate"), "connections[0]: 'sw.twice' is Integer and 'g.negate' is Boolean"),
])
def test_a_connection_between_two_types_is_refused(fx_fmus, conn, needle):
    sc = scenario({"src": "OrchFxSource", "sw": "OrchFxSwitch", "g": "OrchFxGain"}, [conn])
    with pytest.raises(ScenarioError) as e:
        prepare_system(sc, fx_fmus)
    assert needle in str(e.value)
