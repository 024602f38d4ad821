"""The comparison scenarios of Section 5 (Figures 10-12), flown in process through the
orchestrator: every criterion and comparison of the scenario files, and the physics
behind the bias-xz criteria (see scenarios/bias-xz.toml and docs/results.md)."""
import math
from pathlib import Path

import numpy as np
import pytest

from quadfmu.controllers.gains import position_gains
from quadfmu.fmus.build import slave_classes
from quadfmu.orchestrator import read_scenario, run_scenario

pytestmark = pytest.mark.slow

SCENARIOS = Path(__file__).resolve().parent.parent / "scenarios"
NAMES = ("step-2-2-2", "step-5-0-0", "step-0-5-5", "bias-diagonal", "bias-xz")

# Criteria that the measurements contradict (none: the bias-xz criteria now state what the
# paper claims, see scenarios/bias-xz.toml and docs/results.md).
KNOWN_FAILURES = {}

_CACHE = {}


def _result(name):
    if name not in _CACHE:
        _CACHE[name] = run_scenario(SCENARIOS / f"{name}.toml", resolver=slave_classes(), in_process=True,
                                    plots=False)
    return _CACHE[name]


def _checks():
    out = []
    for name in NAMES:
        sc = read_scenario(SCENARIOS / f"{name}.toml")
        for v in sc.variants:
            for c in sc.criteria:
                if c.variants is None or v in c.variants:
                    key = (name, v, c.name)
                    marks = [pytest.mark.xfail(reason=KNOWN_FAILURES[key], strict=True)] \
                        if key in KNOWN_FAILURES else []
                    out.append(pytest.param(name, "criterion", v, c.name, marks=marks,
                                            id=f"{name}:{v}:{c.name}"))
        for c in sc.comparisons:
            out.append(pytest.param(name, "comparison", c.variant, c.name, id=f"{name}:{c.name}"))
    return out


@pytest.mark.parametrize("scenario, kind, variant, name", _checks())
def test_scenario_criteria_and_comparisons(scenario, kind, variant, name):
    res = _result(scenario)
    assert set(res.variants) == set(read_scenario(SCENARIOS / f"{scenario}.toml").variants)
    for run in res.variants.values():
        assert run.status == "completed", run.message
    if kind == "criterion":
        (c,) = [c for c in res.variants[variant].criteria if c.name == name]
    else:
        (c,) = [c for c in res.comparisons if c.name == name]
    assert c.passed, (c.value, c.op, getattr(c, "limit", None) or getattr(c, "against", None))


def _start_values(spec):
    """The start values the scenario gives the FMU of ``spec`` (its model's and its own)."""
    return {name: value for name, (value, _) in spec.parameters_for(spec.fmu, None).items()}


def test_componentwise_robust_steady_error_is_set_by_the_per_axis_integral_bound():
    """At the equilibrium u_sl = -b; the integral supplies at most k_2 = eps2 k_min/sqrt(3) per
    axis, the proportional term the rest: |e_i| ~ (|b_i| - k_2)/k_p (sigma is linear there)."""
    sc = read_scenario(SCENARIOS / "bias-xz.toml")
    P, B = _start_values(sc.fmus["controller"]), _start_values(sc.fmus["plant"])
    k_min = P["T_max"] / P["m"] - P["g"]
    k2 = (1.0 - P["eps1"]) * k_min / math.sqrt(3.0)
    assert k2 == pytest.approx(1.0 / math.sqrt(3.0))
    b = (B["b_x"], B["b_y"], B["b_z"])
    k_p = position_gains(P["q1"], P["q2"], P["q3"]).k_p
    predicted = math.sqrt(sum(max(abs(x) - k2, 0.0) ** 2 for x in b)) / k_p
    run = _result("bias-xz").variants["componentwise_robust"]
    assert run.metrics["final_error_m"].value == pytest.approx(predicted, rel=0.05)
    # the per-axis integral stays pinned at its bound, its state keeps growing
    assert run.metrics["final_eta_norm"].value * position_gains(P["q1"], P["q2"], P["q3"]).k_eta > 2 * k2


def test_ours_needs_the_80_s_because_its_integrator_winds_up_in_the_raw_step():
    """||b|| = 0.92 < eps2 k_min = 1: the normed integral cancels the bias (the paper's claim),
    but only once it has unwound from the saturated transient of the raw 1.6 m step: at
    40 s k_eta ||eta|| still exceeds eps2 k_min, the saturated integral then supplies the norm
    eps2 k_min > ||b||, and the error is above 1 cm; at 80 s it is below 1 mm and the
    saturated integral s(k_eta eta, eps2 k_min) of (45), (44) cancels the bias: at rest
    u_sl = -b, so its norm x (1 + (x / (eps2 k_min))^p)^(-1/p), x = k_eta ||eta||, differs
    from ||b|| by at most the proportional term's share, about k_p ||e_p||."""
    sc = read_scenario(SCENARIOS / "bias-xz.toml")
    P, B = _start_values(sc.fmus["controller"]), _start_values(sc.fmus["plant"])
    k_eta = position_gains(P["q1"], P["q2"], P["q3"]).k_eta
    eps2_kmin = (1.0 - P["eps1"]) * (P["T_max"] / P["m"] - P["g"])
    b = math.sqrt(B["b_x"] ** 2 + B["b_y"] ** 2 + B["b_z"] ** 2)
    assert eps2_kmin == pytest.approx(1.0, abs=1e-4) and b < eps2_kmin
    run = _result("bias-xz").variants["ours"]
    i40 = int(round(40.0 / sc.step_size))
    eta = np.sqrt(sum(run.signal(f"controller.eta_{a}") ** 2 for a in "xyz"))
    err = np.sqrt(sum((run.signal(f"plant.p_{a}") - run.signal(f"reference.p_d_{a}")) ** 2
                      for a in "xyz"))
    assert run.time[i40] == pytest.approx(40.0)
    assert k_eta * eta[i40] > eps2_kmin and err[i40] > 0.01
    x = k_eta * eta[-1]
    assert err[-1] < 1e-3
    k_p = position_gains(P["q1"], P["q2"], P["q3"]).k_p
    s2 = x * (1.0 + (x / eps2_kmin) ** P["p"]) ** (-1.0 / P["p"])
    assert abs(s2 - b) <= 1.5 * k_p * err[-1] + 1e-6
