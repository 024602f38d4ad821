"""Metric kinds on synthetic signals with closed-form answers."""
from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from quadfmu.orchestrator.metrics import (compute_metric, evaluate_criteria, json_number,
                                          wrap_angle)
from quadfmu.orchestrator.schema import CriterionSpec, MetricSpec

H = 0.001
T = np.arange(0, 10001) * H          # 0 .. 10 s


def metric(kind, signals, **kw):
    return MetricSpec(name="m", kind=kind, signals=list(signals), **kw)


def compute(spec, sigs, time=T, start=0.0, stop=10.0, step=H):
    return compute_metric(spec, time, lambda n: sigs[n], start, stop, step)


def test_rmse_of_a_sine_over_whole_periods():
    A, N = 3.0, 10000
    y = A * np.sin(2 * np.pi * T)            # 10 periods, samples at both ends
    m = compute(metric("rmse", ["y"]), {"y": y})
    # sum of sin^2 over N + 1 samples of whole periods is N / 2
    assert m.value == pytest.approx(A * math.sqrt(N / (2 * (N + 1))), rel=1e-12)
    # without the duplicated end sample it is exactly A / sqrt(2)
    m = compute(metric("rmse", ["y"], window=(None, 10.0 - H)), {"y": y})
    assert m.value == pytest.approx(A / math.sqrt(2), rel=1e-12)


def test_max_min_maxabs_mean_final():
    y = 2.0 * np.cos(2 * np.pi * T) - 0.5     # samples hit the extremes exactly
    sig = {"y": y}
    assert compute(metric("max", ["y"]), sig).value == pytest.approx(1.5, abs=1e-12)
    assert compute(metric("min", ["y"]), sig).value == pytest.approx(-2.5, abs=1e-12)
    assert compute(metric("max_abs", ["y"]), sig).value == pytest.approx(2.5, abs=1e-12)
    assert compute(metric("mean", ["y"], window=(None, 10.0 - H)), sig).value == pytest.approx(-0.5, abs=1e-12)
    assert compute(metric("final", ["y"]), sig).value == y[-1]
    assert compute(metric("final", ["y"], window=(0.0, 2.25)), sig).value == y[2250]


def test_integral_of_a_linear_signal_is_exact():
    y = 3.0 * T + 1.0
    m = compute(metric("integral", ["y"], window=(2.0, 6.0)), {"y": y})
    assert m.value == pytest.approx(1.5 * (36 - 4) + 4.0, rel=1e-12)


def test_settle_time_of_an_exponential_decay():
    tau, thr = 0.8, 0.05
    y = np.exp(-T / tau)
    m = compute(metric("settle_time", ["y"], threshold=thr), {"y": y})
    t_cross = tau * math.log(1 / thr)
    # the first sample below the threshold
    assert m.value == pytest.approx(math.ceil(t_cross / H) * H, abs=1e-9)
    assert t_cross <= m.value < t_cross + H
    # counted from the window start
    m = compute(metric("settle_time", ["y"], threshold=thr, window=(1.0, None)), {"y": y})
    assert m.value == pytest.approx(math.ceil(t_cross / H) * H - 1.0, abs=1e-9)


def test_settle_time_requires_staying_below():
    y = np.where((T > 4.0) & (T < 4.5), 1.0, 0.0)     # a bump after an early calm
    m = compute(metric("settle_time", ["y"], threshold=0.1), {"y": y})
    assert m.value == pytest.approx(4.5, abs=1e-9)
    never = compute(metric("settle_time", ["y"], threshold=0.1), {"y": np.ones_like(T)})
    assert never.value == math.inf and never.json_value() is None
    assert never.json_flags() == "+inf"
    assert any("never stayed below" in n for n in never.json_notes())
    assert compute(metric("settle_time", ["y"], threshold=0.1), {"y": np.zeros_like(T)}).value == 0.0


def test_vector_metric_and_norm_reduction():
    x, y = 3.0 * np.cos(T), 3.0 * np.sin(T)
    sig = {"x": x, "y": y, "rx": np.zeros_like(T), "ry": np.ones_like(T)}
    m = compute(metric("max_abs", ["x", "y"]), sig)
    assert m.vector and len(m.value) == 2
    norm = compute(metric("mean", ["x", "y"], reduce="norm"), sig)
    assert not norm.vector and norm.value == pytest.approx(3.0, rel=1e-12)
    diff = compute(metric("final", ["x", "y"], minus=["rx", "ry"]), sig)
    assert diff.value == [x[-1], y[-1] - 1.0]
    const = compute(metric("final", ["x", "y"], minus=[1.0, "ry"]), sig)
    assert const.value == [x[-1] - 1.0, y[-1] - 1.0]


def test_wrap_maps_angle_differences_to_minus_pi_pi():
    assert wrap_angle(np.array([np.pi]))[0] == pytest.approx(np.pi)
    assert wrap_angle(np.array([-np.pi]))[0] == pytest.approx(np.pi)
    sig = {"a": np.full_like(T, 3.0), "b": np.full_like(T, -3.0)}
    m = compute(metric("final", ["a"], minus=["b"], wrap=True), sig)
    assert m.value == pytest.approx(6.0 - 2 * np.pi, abs=1e-12)


def test_divide_leaves_out_zero_divisors():
    num = np.full_like(T, 2.0)
    den = np.where(T < 5.0, 0.0, 4.0)
    m = compute(metric("max", ["n"], divide="d"), {"n": num, "d": den})
    assert m.value == 0.5
    assert any("5000 samples where d is zero" in n for n in m.notes)
    m = compute(metric("mean", ["n"], divide=4.0), {"n": num})
    assert m.value == 0.5


def test_partial_run_is_noted():
    short = T[:500]
    m = compute(metric("max", ["y"]), {"y": np.ones_like(short)}, time=short)
    assert m.value == 1.0 and any("before the window end" in n for n in m.notes)
    empty = compute(metric("max", ["y"], window=(8.0, None)), {"y": np.ones_like(short)}, time=short)
    assert math.isnan(empty.value) and empty.json_value() is None


def test_criteria_on_vector_metrics_use_the_worst_component():
    x = np.linspace(0, 1, 11)
    mv = compute(metric("max", ["a", "b"]), {"a": 0.5 * x, "b": 2.0 * x}, time=x, stop=1.0, step=0.1)
    crit = [CriterionSpec(0, "le", "m", "<=", 1.0), CriterionSpec(1, "ge", "m", ">=", 0.4),
            CriterionSpec(2, "lt", "m", "<", 3.0)]
    res = {c.name: c for c in evaluate_criteria(crit, {"m": mv})}
    assert not res["le"].passed and res["le"].value == 2.0
    assert res["ge"].passed and res["ge"].value == 0.5
    assert res["lt"].passed


def test_nan_never_passes():
    x = np.linspace(0, 1, 11)
    mv = compute(metric("max", ["a"]), {"a": np.full(11, np.nan)}, time=x, stop=1.0, step=0.1)
    (c,) = evaluate_criteria([CriterionSpec(0, "c", "m", "<=", 1.0)], {"m": mv})
    assert not c.passed and c.as_dict()["value"] is None
    assert json_number(float("inf")) is None and json_number(1.5) == 1.5


@settings(max_examples=40, deadline=None)
@given(scale=st.floats(-1e3, 1e3, allow_nan=False), offset=st.floats(-10, 10))
def test_rmse_scales_with_the_signal(scale, offset):
    y = np.sin(7 * T) + offset
    base = compute(metric("rmse", ["y"]), {"y": y}).value
    scaled = compute(metric("rmse", ["y"]), {"y": scale * y}).value
    assert scaled == pytest.approx(abs(scale) * base, rel=1e-9, abs=1e-12)
    # the rmse of a difference with itself is zero
    assert compute(metric("rmse", ["y"], minus=["y"]), {"y": y}).value == 0.0
