"""Metrics, criteria and comparisons computed from recorded signals.

A metric takes one or more signals s_i(t) and forms, per time sample,

    v_i = wrap((s_i - minus_i) / divide)

where ``minus_i`` is a signal or a number (optional), ``divide`` a signal or a number
(optional) and ``wrap`` maps to (-pi, pi] (optional, for angles). With
``reduce = "norm"`` the components are replaced by their Euclidean norm per sample; with
``reduce = "angle"`` (two signals) by the angle atan2(v_1, v_0) of the vector (v_0, v_1),
unwrapped along the samples of the window (radians). Only samples inside
``window = [t0, t1]`` count (default: the whole run; "end" is the stop time). Then, per
component:

    rmse         sqrt(mean(v^2))
    max / min    largest / smallest value
    max_abs      largest |v|
    mean         mean value
    final        the last sample in the window (the value at t1)
    change       the last sample minus the first: v(t1) - v(t0)
    ratio        the last sample over the first: v(t1) / v(t0)
    slope        least-squares slope dv/dt of the samples over time (e.g. an angular
                 rate, from reduce = "angle")
    integral     trapezoidal integral over time
    value        no signal: the numbers the scenario gives in ``values`` (a published
                 figure, say), written into metrics.json beside the computed metrics
    settle_time  the time from the window start until |v| enters and stays below
                 ``threshold`` up to the end of the window: t_j - t0 where t_j is the
                 first sample after the last one with |v| >= threshold; 0 when |v|
                 is below it throughout; +inf when it is not below it at the end

A metric over several signals without ``reduce`` is a list, one value per component.

Division: samples where the divisor signal is exactly zero or not finite are left
out of the metric (their count is noted); a constant divisor of zero is refused when
the scenario is read.

JSON: values that are +inf, -inf or NaN are written as null, and the metric's entry
in "notes" says which and why (e.g. a settle_time that never settled).

Criteria compare a metric with a limit (<=, <, >=, >); a list passes when every
component passes, and the reported value is the worst component (the largest for
<= and <, the smallest for >= and >); a NaN never passes. Comparisons check
``variant_value op other_value`` for each variant in ``against`` (component-wise).

Claims (:func:`evaluate_claims`) set a published result about the hardware against a metric:
the ratio simulation / paper and "agrees" or "differs". They are reported beside the
criteria and never change whether a run passed.
"""
from __future__ import annotations

import math
import operator
from typing import Callable, Mapping, Sequence

import numpy as np

from .results import (ClaimResult, ComparisonResult, CriterionResult, MetricValue, RunResult,
                      _describe, json_number)
from .schema import ClaimSpec, CriterionSpec, MetricSpec, ScenarioSpec

__all__ = ["MetricValue", "CriterionResult", "ComparisonResult", "compute_metric",
           "evaluate_metrics", "evaluate_criteria", "evaluate_claims", "evaluate_run",
           "evaluate_comparisons", "ClaimResult",
           "json_number", "wrap_angle"]

OPS: dict[str, Callable[[float, float], bool]] = {
    "<=": operator.le, "<": operator.lt, ">=": operator.ge, ">": operator.gt}


def wrap_angle(x: np.ndarray) -> np.ndarray:
    """Wrap to (-pi, pi]."""
    return np.pi - np.remainder(np.pi - x, 2.0 * np.pi)


# --------------------------------------------------------------------------- computation


def _kind_value(kind: str, v: np.ndarray, t: np.ndarray, t0: float, threshold: float | None) -> tuple[float, str]:
    if v.size == 0:
        return math.nan, "no samples in the window"
    if kind == "rmse":
        return float(np.sqrt(np.mean(v * v))), ""
    if kind == "max":
        return float(np.max(v)), ""
    if kind == "min":
        return float(np.min(v)), ""
    if kind == "max_abs":
        return float(np.max(np.abs(v))), ""
    if kind == "mean":
        return float(np.mean(v)), ""
    if kind == "final":
        return float(v[-1]), ""
    if kind == "change":
        return float(v[-1] - v[0]), ""
    if kind == "ratio":
        if v[0] == 0.0:
            return math.nan, f"the first sample (t = {t[0]:.6g} s) is zero"
        return float(v[-1] / v[0]), ""
    if kind == "slope":
        if v.size < 2:
            return math.nan, "needs two or more samples"
        tc = t - np.mean(t)
        return float(np.dot(tc, v - np.mean(v)) / np.dot(tc, tc)), ""
    if kind == "integral":
        if v.size < 2:
            return 0.0, ""
        return float(np.trapezoid(v, t)), ""
    if kind == "settle_time":
        with np.errstate(invalid="ignore"):
            above = ~(np.abs(v) < threshold)      # NaN counts as not settled
        if not above.any():
            return float(t[0] - t0), ""
        last = int(np.flatnonzero(above)[-1])
        if last == v.size - 1:
            return math.inf, f"never stayed below the threshold {threshold:g} up to the window end"
        return float(t[last + 1] - t0), ""
    raise ValueError(f"unknown metric kind {kind!r}")


def compute_metric(spec: MetricSpec, time: np.ndarray, signal: Callable[[str], np.ndarray],
                   start: float, stop: float, step: float) -> MetricValue:
    """Compute one metric from the recorded time axis and a signal accessor."""
    if spec.kind == "value":
        vals = [float(x) for x in spec.values or ()]
        return MetricValue(name=spec.name, kind=spec.kind, components=vals, vector=len(vals) > 1,
                           labels=[str(i) for i in range(len(vals))])
    t0 = start if spec.window[0] is None else spec.window[0]
    t1 = stop if spec.window[1] is None else spec.window[1]
    tol = step * 1e-3
    notes: list[str] = []
    mask = (time >= t0 - tol) & (time <= t1 + tol)
    if len(time) and time[-1] < t1 - tol:
        notes.append(f"the run ended at t = {time[-1]:.6g} s, before the window end {t1:.6g} s")
    t = time[mask]
    rows = []
    for i, name in enumerate(spec.signals):
        x = np.asarray(signal(name), dtype=float)[mask]
        if spec.minus is not None:
            m = spec.minus[i]
            x = x - (m if isinstance(m, float) else np.asarray(signal(m), dtype=float)[mask])
        rows.append(x)
    X = np.vstack(rows) if rows else np.empty((0, t.size))
    if spec.divide is not None:
        if isinstance(spec.divide, float):
            X = X / spec.divide
        else:
            d = np.asarray(signal(spec.divide), dtype=float)[mask]
            keep = np.isfinite(d) & (d != 0.0)
            dropped = int(keep.size - np.count_nonzero(keep))
            if dropped:
                notes.append(f"{dropped} samples where {spec.divide} is zero or not finite were left out")
            X = X[:, keep] / d[keep]
            t = t[keep]
    if spec.wrap:
        X = wrap_angle(X)
    if spec.reduce == "norm":
        with np.errstate(over="ignore"):     # a diverged flight's norm is +inf, as it should be
            X = np.sqrt(np.sum(X * X, axis=0))[None, :]
    elif spec.reduce == "angle":
        X = np.unwrap(np.arctan2(X[1], X[0]))[None, :]
    vector = X.shape[0] > 1
    labels = list(spec.signals) if vector else [spec.name]
    comps = []
    for i in range(X.shape[0]):
        val, note = _kind_value(spec.kind, X[i], t, t0, spec.threshold)
        comps.append(val)
        if note:
            notes.append((f"component {i} ({labels[i]}): " if vector else "") + note)
    return MetricValue(name=spec.name, kind=spec.kind, components=comps, vector=vector,
                       labels=labels, notes=notes)


def evaluate_metrics(scenario: ScenarioSpec, time: np.ndarray, names: Sequence[str],
                     values: np.ndarray, not_applicable: Mapping[str, str] | None = None
                     ) -> dict[str, MetricValue]:
    """Every metric of the scenario; those in ``not_applicable`` (metric -> why) are n/a: NaN
    with that note."""
    col = {n: i for i, n in enumerate(names)}
    not_applicable = not_applicable or {}

    def signal(name: str) -> np.ndarray:
        return values[:, col[name]]

    return {name: (MetricValue(name, m.kind, [math.nan], False, na=not_applicable[name])
                   if name in not_applicable else
                   compute_metric(m, time, signal, scenario.start_time, scenario.stop_time, scenario.step_size))
            for name, m in scenario.metrics.items()}


def _worst(values: Sequence[float], op: str) -> float:
    if any(math.isnan(v) for v in values):
        return math.nan
    return max(values) if op in ("<=", "<") else min(values)


def evaluate_criteria(criteria: Sequence[CriterionSpec], metrics: Mapping[str, MetricValue],
                      variant: str | None = None) -> list[CriterionResult]:
    out = []
    for c in criteria:
        if variant is not None and c.variants is not None and variant not in c.variants:
            continue
        m = metrics[c.metric]
        if m.na:           # the metric does not apply: neither does the criterion (it passes)
            out.append(CriterionResult(c.name, c.metric, c.op, c.limit, math.nan, True, na=m.na))
            continue
        comps = m.components
        passed = bool(comps) and all((not math.isnan(v)) and OPS[c.op](v, c.limit) for v in comps)
        value = _worst(comps, c.op) if comps else math.nan
        note = ""
        if not math.isfinite(value):
            note = f"value is {_describe(value)}"
        out.append(CriterionResult(c.name, c.metric, c.op, c.limit, value, passed, note))
    return out


def evaluate_claims(claims: Sequence[ClaimSpec], metrics: Mapping[str, MetricValue],
                    variant: str | None = None) -> list[ClaimResult]:
    """Each claim's published value against the simulated metric: the ratio simulation / paper
    per component, and whether they agree (a bound claim: ``value op paper``; a value claim:
    ``|ratio - 1| <= rtol``). A NaN value or a missing component differs."""
    out = []
    for c in claims:
        if variant is not None and c.variants is not None and variant not in c.variants:
            continue
        if metrics[c.metric].na:
            out.append(ClaimResult(c.name, c.metric, c.paper, math.nan, math.nan, False, c.op, c.rtol,
                                   c.source, c.role, c.note, na=metrics[c.metric].na))
            continue
        comps = list(metrics[c.metric].components)
        if c.component is not None:
            comps = [comps[c.component]] if c.component < len(comps) else [math.nan]
        paper = c.paper if isinstance(c.paper, list) else [c.paper] * len(comps)
        note = c.note
        if len(paper) != len(comps):
            note = "; ".join(x for x in (note, f"{len(paper)} published values for {len(comps)} "
                                               "simulated components") if x)
            comps = (comps + [math.nan] * len(paper))[:len(paper)]
        ratios = [v / p if p != 0.0 else math.nan for v, p in zip(comps, paper)]
        if c.op is not None:
            agrees = bool(comps) and all(not math.isnan(v) and OPS[c.op](v, p) for v, p in zip(comps, paper))
        else:
            agrees = bool(comps) and all(not math.isnan(r) and abs(r - 1.0) <= c.rtol for r in ratios)

        def one(xs: list[float]) -> float | list[float]:
            return xs if isinstance(c.paper, list) else xs[0]
        out.append(ClaimResult(c.name, c.metric, c.paper, one(comps), one(ratios), agrees, c.op,
                               c.rtol, c.source, c.role, note))
    return out


def evaluate_run(scenario: ScenarioSpec, result: RunResult) -> None:
    """Fill a RunResult's metrics, criteria, claims and passed flag (the claims never enter it)."""
    result.metrics = evaluate_metrics(scenario, result.time, result.names, result.values,
                                      result.not_applicable)
    result.criteria = evaluate_criteria(scenario.criteria, result.metrics, result.variant)
    result.claims = evaluate_claims(scenario.claims, result.metrics, result.variant)
    result.passed = result.status == "completed" and all(c.passed for c in result.criteria)


def evaluate_comparisons(scenario: ScenarioSpec, runs: Mapping[str, RunResult]) -> list[ComparisonResult]:
    out = []
    for c in scenario.comparisons:
        if c.variant not in runs or any(a not in runs for a in c.against):
            continue
        mine = runs[c.variant].metrics[c.metric]
        na = next((runs[v].metrics[c.metric].na for v in [c.variant, *c.against] if runs[v].metrics[c.metric].na), "")
        if na:             # a metric that does not apply to one of the systems compared
            out.append(ComparisonResult(c.name, c.metric, c.variant, c.op, mine.value,
                                        {a: runs[a].metrics[c.metric].value for a in c.against}, True,
                                        f"{na} (not compared)"))
            continue
        passed = True
        notes = []
        against = {}
        for a in c.against:
            other = runs[a].metrics[c.metric]
            against[a] = other.value
            if len(other.components) != len(mine.components):
                passed = False
                notes.append(f"{a} has {len(other.components)} components, {c.variant} has "
                             f"{len(mine.components)}")
                continue
            for x, y in zip(mine.components, other.components):
                if math.isnan(x) or math.isnan(y) or not OPS[c.op](x, y):
                    passed = False
        for name in [c.variant] + list(c.against):
            if runs[name].status != "completed":
                notes.append(f"variant {name!r} did not complete ({runs[name].status})")
                passed = False
        out.append(ComparisonResult(c.name, c.metric, c.variant, c.op, mine.value, against,
                                    passed, "; ".join(notes)))
    return out
