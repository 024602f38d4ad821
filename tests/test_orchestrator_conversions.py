"""Conversions on connections (factor and offset, as SSP's LinearTransformation) and an FMU's
feedthrough given in the scenario, checked with the fixture FMUs against the recurrences they
implement, in both algorithms, through FMI and in-process."""
from __future__ import annotations

import numpy as np
import pytest

from quadfmu.orchestrator import ScenarioError, parse_scenario, prepare_system, run_scenario
from quadfmu.orchestrator.resolve import ModelInfo, Variable, with_feedthrough

H = 0.01
BOTH = pytest.mark.parametrize("algorithm", ["gauss-seidel", "jacobi"])
HOSTS = pytest.mark.parametrize("in_process", [False, True], ids=["fmi", "in-process"])


def scenario(fmus, connections, stop=1.0, algorithm="gauss-seidel", **extra):
    data = {"scenario": {"name": "t", "step_size": H, "stop_time": stop, "algorithm": algorithm},
            "fmus": fmus, "connections": connections,
            "record": {"signals": [f"{k}.*" for k in fmus]}}
    data.update(extra)
    return parse_scenario(data, file="t.toml")


def resolver(fx_fmus, fx_classes, in_process):
    return fx_classes if in_process else fx_fmus


@BOTH
@HOSTS
def test_a_factor_and_an_offset_give_the_input_factor_times_the_output_plus_offset(fx_fmus, fx_classes,
                                                                                   algorithm, in_process):
    """source y = sin t -> integrator u with factor -2.5 and offset 0.75: x[k+1] = x[k] + h (f y[k] + o),
    the same float operations, bit for bit; the integrator's input reads f y + o at every point."""
    f, o = -2.5, 0.75
    sc = scenario({"src": {"fmu": "OrchFxSource"}, "int": {"fmu": "OrchFxIntegrator", "parameters": {"x0": 0.5}}},
                  [{"from": "src.y", "to": "int.u", "factor": f, "offset": o}], algorithm=algorithm)
    sc.record.append("int.u")
    r = run_scenario(sc, resolver=resolver(fx_fmus, fx_classes, in_process), in_process=in_process)
    assert r.status == "completed", r.message
    y = r.signal("src.y")
    x = [0.5]
    for k in range(len(y) - 1):
        x.append(x[-1] + H * (y[k] * f + o))
    assert np.array_equal(r.signal("int.x"), np.array(x))
    assert np.array_equal(r.signal("int.u"), y * f + o)


@BOTH
def test_a_conversion_into_a_feedthrough_unit_and_on_a_connection_by_name(fx_fmus, algorithm):
    """source -> gain (feedthrough, k = 3) with factor 2 and offset -1, connected by name with
    prefixes: y_gain = 3 (2 y + (-1)) at every point (the source has no feedthrough, so Jacobi
    carries its value at the same point)."""
    sc = scenario({"src": {"fmu": "OrchFxSource"}, "g": {"fmu": "OrchFxGain", "parameters": {"k": 3.0}}},
                  [{"from": "src", "to": "g", "match": "name", "prefix_from": "y", "prefix_to": "u",
                    "factor": 2.0, "offset": -1.0}], algorithm=algorithm)
    r = run_scenario(sc, resolver=fx_fmus)
    assert r.status == "completed", r.message
    y = r.signal("src.y")
    want = 3.0 * (y * 2.0 + -1.0)
    assert np.array_equal(r.signal("g.y"), want)


@HOSTS
def test_a_loop_exchanged_at_the_communication_points_converts_the_value_it_carries(fx_fmus, fx_classes,
                                                                                      in_process):
    """A ring of two integrators with factor -1 and offset 0.1 on one connection (the loop without
    feedthrough that Gauss-Seidel exchanges at the points): both algorithms give
    x0[k+1] = x0[k] + h (-x1[k] + 0.1), x1[k+1] = x1[k] + h x0[k], the same record bit for bit."""
    fm = {"a": {"fmu": "OrchFxIntegrator", "parameters": {"x0": 1.0}},
          "b": {"fmu": "OrchFxIntegrator", "parameters": {"x0": 0.0}}}
    conns = [{"from": "b.x", "to": "a.u", "factor": -1.0, "offset": 0.1}, {"from": "a.x", "to": "b.u"}]
    res = resolver(fx_fmus, fx_classes, in_process)
    gs = run_scenario(scenario(fm, conns), resolver=res, in_process=in_process)
    ja = run_scenario(scenario(fm, conns, algorithm="jacobi"), resolver=res, in_process=in_process)
    assert gs.status == ja.status == "completed"
    assert np.array_equal(gs.values, ja.values)
    a, b = [1.0], [0.0]
    for _ in range(100):
        a_k, b_k = a[-1], b[-1]
        a.append(a_k + H * (b_k * -1.0 + 0.1))
        b.append(b_k + H * a_k)
    assert np.array_equal(gs.signal("a.x"), np.array(a)) and np.array_equal(gs.signal("b.x"), np.array(b))


def test_a_factor_on_an_integer_connection_is_refused_naming_it(fx_fmus):
    sc = scenario({"src": {"fmu": "OrchFxSource"}, "sw": {"fmu": "OrchFxSwitch"}},
                  [{"from": "src.count", "to": "sw.n", "factor": 2.0}])
    with pytest.raises(ScenarioError) as e:
        prepare_system(sc, fx_fmus)
    assert str(e.value).startswith("t.toml: connections[0].factor: 'src.count' is Integer") and \
        "Real connections only" in str(e.value)


@pytest.mark.parametrize("bad, needle", [({"factor": "2"}, "connections[0].factor: expected a number"),
                                         ({"offset": float("inf")}, "connections[0].offset: must be finite")])
def test_a_factor_or_offset_that_is_no_number_is_one_line(bad, needle):
    with pytest.raises(ScenarioError, match=needle.replace("[", r"\[").replace("]", r"\]")):
        scenario({"src": {"fmu": "OrchFxSource"}, "int": {"fmu": "OrchFxIntegrator"}},
                 [{"from": "src.y", "to": "int.u", **bad}])


# --------------------------------------------------------------------------- feedthrough = false


def _ring(lag_fmu: str, feedthrough=None):
    lag = {"fmu": lag_fmu, "parameters": {"x0": 1.0}}
    if feedthrough is not None:
        lag["feedthrough"] = feedthrough
    return scenario({"g": {"fmu": "OrchFxGain", "parameters": {"k": -2.0}}, "int": lag},
                    [{"from": "int.x", "to": "g.u"}, {"from": "g.y", "to": "int.u"}])


@HOSTS
def test_feedthrough_false_lets_gauss_seidel_order_a_loop_through_an_fmu_that_declares_no_dependencies(
        fx_fmus, fx_classes, in_process):
    """An integrator that declares no output dependencies counts as all feedthrough: the loop with
    a gain is an algebraic loop, refused under Gauss-Seidel. Given ``feedthrough = false`` it is
    ordered as the integrator that declares dependencies="" is, and flies the same record bit for
    bit: x[k+1] = x[k] + h (-2 x[k])."""
    res = resolver(fx_fmus, fx_classes, in_process)
    with pytest.raises(ScenarioError, match=r"algebraic loop"):
        prepare_system(_ring("OrchFxLag"), res, in_process)
    told = run_scenario(_ring("OrchFxLag", False), resolver=res, in_process=in_process)
    declared = run_scenario(_ring("OrchFxIntegrator"), resolver=res, in_process=in_process)
    assert told.status == declared.status == "completed"
    assert told.order == declared.order == ["g", "int"]
    assert np.array_equal(told.values, declared.values)
    x = [1.0]
    for _ in range(100):
        x.append(x[-1] + H * (-2.0 * x[-1]))
    assert np.array_equal(told.signal("int.x"), np.array(x))


def test_feedthrough_true_makes_every_output_depend_on_every_input(fx_fmus):
    with pytest.raises(ScenarioError, match=r"algebraic loop g -> int -> g"):
        prepare_system(_ring("OrchFxIntegrator", True), fx_fmus)


def test_feedthrough_false_does_not_override_a_declared_dependency():
    """A model description that declares an output's dependency on an input is not contradicted:
    one line names the output and the input."""
    v = {"u": Variable("u", 1, "Real", "input", "continuous", 1),
         "y": Variable("y", 2, "Real", "output", "continuous", 2),
         "z": Variable("z", 3, "Real", "output", "continuous", 3)}
    info = ModelInfo("M", "g", "M", v, {"y": ("u",), "z": None})
    sc = scenario({"m": {"fmu": "M", "feedthrough": False}}, [])
    with pytest.raises(ScenarioError) as e:
        with_feedthrough(sc, sc.fmus["m"], info)
    assert str(e.value) == ("t.toml: fmus.m.feedthrough: 'm.y' depends on the input(s) u by its model "
                            "description (ModelStructure/Outputs): feedthrough = false contradicts it")
    undeclared = ModelInfo("M", "g", "M", v, {"y": None, "z": ()})
    assert not with_feedthrough(sc, sc.fmus["m"], undeclared).has_feedthrough("y")


def test_feedthrough_must_be_true_or_false():
    with pytest.raises(ScenarioError, match=r"fmus.int.feedthrough: expected true or false"):
        scenario({"int": {"fmu": "OrchFxLag", "feedthrough": "no"}}, [])
