"""The summary of a sweep: DIR/summary.json, DIR/summary.md and DIR/*.png.

* the runs by status, and the pass rate: runs that completed with every criterion
  passed, over all runs of the design (per variant too, with a variant axis);
* per criterion: the runs it applies to, how many passed, and the worst run with its
  parameters. A run's value for a criterion is its metric's worst component (the
  largest for <= and <, the smallest for >= and >), as in the run's own verdict;
  runs without a value (NaN, e.g. a run that never reached the window) are counted
  apart and are not candidates for the worst run;
* per metric column: the count of finite values, the percentiles 0, 5, 25, 50, 75,
  95 and 100 of the finite values (linear interpolation) and the count of non-finite
  ones;
* plots (matplotlib, Agg): ``map.png`` (``map_<variant>.png`` per variant), the pass/fail
  map over two axes (the design's ``map`` axes, else its first two numeric axes) with
  a metric as colour (the design's ``color``, else the metric of the first criterion),
  a filled cell or dot for a run that passed and a cross for one that did not; and
  ``hist_<axis>.png`` for every numeric random axis, the drawn values stacked by
  passed and not passed.
"""
from __future__ import annotations

import json
import math
import re
from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np

from quadfmu.orchestrator import ScenarioSpec

from .design import VARIANT_AXIS, Design
from .rows import Layout, metric_labels

__all__ = ["summarize", "PERCENTILES", "criterion_value"]

PERCENTILES = (0, 5, 25, 50, 75, 95, 100)


def _num(x: Any) -> Any:
    if isinstance(x, float) and not math.isfinite(x):
        return "nan" if math.isnan(x) else ("+inf" if x > 0 else "-inf")
    return x


def _show(x: Any) -> str:
    if x is None:
        return ""
    if isinstance(x, bool):
        return "true" if x else "false"
    if isinstance(x, float):
        return f"{x:.6g}"
    return str(x)


def _components(layout: Layout, row: Mapping[str, Any], metric: str) -> list[float]:
    return [row[c.name] for c in layout.metric_columns if c.key == metric
            and row.get(c.name) is not None]


def criterion_value(layout: Layout, row: Mapping[str, Any], metric: str, op: str) -> float:
    """The run's value for a criterion: the worst component of its metric (NaN if any is)."""
    comps = _components(layout, row, metric)
    if not comps or any(math.isnan(c) for c in comps):
        return math.nan
    return max(comps) if op in ("<=", "<") else min(comps)


def _numeric_axes(design: Design) -> list[str]:
    out = []
    for a in design.axes:
        if a.is_variant:
            continue
        sup = a.support()
        if not sup or all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in sup):
            out.append(a.name)
    return out


def _safe(name: str) -> str:
    return re.sub(r"[^A-Za-z0-9_.-]+", "_", name)


def summarize(scenario: ScenarioSpec, design: Design, layout: Layout,
              rows: Sequence[Mapping[str, Any]], out_dir: Path, plots: bool = True,
              run_info: Mapping[str, Any] | None = None) -> dict[str, Any]:
    out_dir = Path(out_dir)
    rows = sorted(rows, key=lambda r: r["run_id"])
    n = len(rows)
    by_status = {s: sum(1 for r in rows if r["status"] == s) for s in ("completed", "failed", "diverged")}
    not_executed = sum(1 for r in rows if not r["executed"])
    passed = sum(1 for r in rows if r["passed"])
    summary: dict[str, Any] = {
        "scenario": scenario.name, "file": scenario.file, "design": design.as_dict(),
        "runs": n, "runs_in_design": design.n_points, "status": by_status,
        "not_executed": not_executed, "passed": passed,
        "pass_rate": passed / n if n else None}
    if design.axis(VARIANT_AXIS) is not None:
        per = {}
        for v in design.axis(VARIANT_AXIS).support():
            rs = [r for r in rows if r.get(VARIANT_AXIS) == v]
            ok = sum(1 for r in rs if r["passed"])
            per[v] = {"runs": len(rs), "passed": ok, "pass_rate": ok / len(rs) if rs else None}
        summary["variants"] = per

    crits = []
    for c in scenario.criteria:
        col = f"criterion:{c.name}"
        applies = [r for r in rows if r.get(col) is not None or
                   (not r["executed"] and (c.variants is None or r.get(VARIANT_AXIS) in c.variants))]
        ok = sum(1 for r in applies if r.get(col))
        valued = [(criterion_value(layout, r, c.metric, c.op), r) for r in applies]
        finite_or_inf = [(v, r) for v, r in valued if not math.isnan(v)]
        entry: dict[str, Any] = {"name": c.name, "metric": c.metric, "op": c.op,
                                 "limit": _num(float(c.limit)), "runs": len(applies),
                                 "passed": ok, "no_value": len(valued) - len(finite_or_inf)}
        if finite_or_inf:
            pick = max if c.op in ("<=", "<") else min
            v, r = pick(finite_or_inf, key=lambda vr: vr[0])
            entry["worst"] = {"value": _num(v), "run_id": r["run_id"], "status": r["status"],
                              "passed": bool(r.get(col)),
                              "parameters": {k: r.get(k) for k in layout.design_columns}}
        crits.append(entry)
    summary["criteria"] = crits

    mets = []
    for c in layout.metric_columns:
        vals = np.array([r[c.name] for r in rows if r.get(c.name) is not None], dtype=float)
        fin = vals[np.isfinite(vals)]
        entry = {"column": c.name, "metric": c.key, "finite": int(fin.size),
                 "nan": int(np.isnan(vals).sum()), "+inf": int(np.isposinf(vals).sum()),
                 "-inf": int(np.isneginf(vals).sum())}
        if fin.size:
            entry["percentiles"] = {str(p): float(np.percentile(fin, p)) for p in PERCENTILES}
        mets.append(entry)
    summary["metrics"] = mets
    if run_info:
        summary["run"] = dict(run_info)

    figures: list[str] = []
    notes: list[str] = []
    if plots and rows:
        figures, notes = _plots(scenario, design, layout, rows, out_dir)
    summary["figures"] = figures
    summary["plot_notes"] = notes

    (out_dir / "summary.json").write_text(json.dumps(summary, indent=2, default=_num) + "\n",
                                          encoding="utf-8")
    (out_dir / "summary.md").write_text(_markdown(summary, layout), encoding="utf-8")
    return summary


def _cell(x: Any) -> str:
    return _show(x).replace("|", "\\|")


def _markdown(s: Mapping[str, Any], layout: Layout) -> str:
    lines = [f"# Sweep of {s['scenario']} ({s['file']})", ""]
    d = s["design"]
    lines.append(f"{s['runs']} runs of the {s['runs_in_design']} of the design:")
    lines.append("")
    for a in d["grid"]:
        vals = a["values"]
        shown = ", ".join(_show(v) for v in vals[:8]) + (", ..." if len(vals) > 8 else "")
        lines.append(f"- grid `{a['name']}`: {len(vals)} values [{shown}]")
    for a in d["random"]:
        lines.append(f"- random `{a['name']}`: {a['distribution']}({', '.join(_show(x) for x in a['args'])})")
    if d["random"]:
        lines.append(f"- {d['samples']} samples, seed {d['seed']}")
    for t in d["ties"]:
        lines.append(f"- tie `{t['target']}` = `{t['source']}`")
    lines.append("")
    st = s["status"]
    rate = f"{100.0 * s['pass_rate']:.1f}%" if s["pass_rate"] is not None else "-"
    lines.append(f"**Pass rate: {s['passed']}/{s['runs']} ({rate})**; completed {st['completed']}, "
                 f"failed {st['failed']}, diverged {st['diverged']}"
                 + (f", not executed {s['not_executed']}" if s["not_executed"] else "") + ".")
    if "run" in s:
        r = s["run"]
        parts = [f"{k}: {_show(v)}" for k, v in r.items()]
        lines += ["", "Run: " + ", ".join(parts) + "."]
    if "variants" in s:
        lines += ["", "| variant | runs | passed | pass rate |", "|---|---:|---:|---:|"]
        for v, e in s["variants"].items():
            pr = f"{100.0 * e['pass_rate']:.1f}%" if e["pass_rate"] is not None else "-"
            lines.append(f"| {_cell(v)} | {e['runs']} | {e['passed']} | {pr} |")
    lines += ["", "## Criteria", "",
              "| criterion | passed | worst value | limit | worst run | its parameters |",
              "|---|---:|---:|---|---|---|"]
    for c in s["criteria"]:
        w = c.get("worst")
        nv = f" ({c['no_value']} without a value)" if c["no_value"] else ""
        if w:
            params = ", ".join(f"{k} = {_cell(v)}" for k, v in w["parameters"].items())
            lines.append(f"| {_cell(c['name'])} | {c['passed']}/{c['runs']}{nv} | {_show(w['value'])} | "
                         f"{c['op']} {_show(c['limit'])} | `{w['run_id']}` ({w['status']}) | {params} |")
        else:
            lines.append(f"| {_cell(c['name'])} | {c['passed']}/{c['runs']}{nv} | | {c['op']} "
                         f"{_show(c['limit'])} | | |")
    lines += ["", "## Metrics", "",
              "| metric | finite | " + " | ".join(f"p{p}" for p in PERCENTILES) + " | non-finite |",
              "|---|---:|" + "---:|" * len(PERCENTILES) + "---|"]
    for m in s["metrics"]:
        pc = m.get("percentiles", {})
        cells = " | ".join(_show(pc.get(str(p))) for p in PERCENTILES)
        nf = ", ".join(f"{m[k]} {k}" for k in ("nan", "+inf", "-inf") if m[k])
        lines.append(f"| {_cell(m['column'][len('metric:'):])} | {m['finite']} | {cells} | {nf} |")
    if s["figures"] or s["plot_notes"]:
        lines += ["", "## Plots", ""]
        lines += [f"![{f}]({f})" for f in s["figures"]]
        lines += [f"- {n}" for n in s["plot_notes"]]
    return "\n".join(lines) + "\n"


# --------------------------------------------------------------------------- plots


def _colour_metric(scenario: ScenarioSpec, design: Design) -> str | None:
    if design.color is not None:
        return design.color
    if scenario.criteria:
        return scenario.criteria[0].metric
    return next(iter(scenario.metrics), None)


def _colour_value(scenario: ScenarioSpec, layout: Layout, row: Mapping[str, Any], metric: str) -> float:
    op = next((c.op for c in scenario.criteria if c.metric == metric), "<=")
    comps = _components(layout, row, metric)
    if not comps:
        return math.nan
    if metric_labels(scenario, metric) is None:
        return comps[0]
    return criterion_value(layout, row, metric, op)


def _plots(scenario: ScenarioSpec, design: Design, layout: Layout,
           rows: Sequence[Mapping[str, Any]], out_dir: Path) -> tuple[list[str], list[str]]:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib import colors

    figures, notes = [], []
    numeric = _numeric_axes(design)
    axes = design.map_axes or (tuple(numeric[:2]) if len(numeric) >= 2 else None)
    metric = _colour_metric(scenario, design)
    if axes is None:
        notes.append("no pass/fail map: the design has fewer than two numeric axes")
    elif metric is None:
        notes.append("no pass/fail map: the scenario has no metrics")
    else:
        xa, ya = axes
        variant_axis = design.axis(VARIANT_AXIS)
        groups = [(None, rows)] if variant_axis is None or VARIANT_AXIS in axes else \
            [(v, [r for r in rows if r.get(VARIANT_AXIS) == v]) for v in variant_axis.support()]
        for variant, rs in groups:
            if not rs:
                continue
            name = "map.png" if variant is None else f"map_{_safe(str(variant))}.png"
            _map(plt, colors, scenario, design, layout, rs, xa, ya, metric, variant,
                 out_dir / name)
            figures.append(name)
    for a in design.random:
        if a.name not in numeric:
            continue
        name = f"hist_{_safe(a.name)}.png"
        _hist(plt, rows, a.name, out_dir / name)
        figures.append(name)
    return figures, notes


def _map(plt, colors, scenario, design, layout, rows, xa, ya, metric, variant, path: Path) -> None:
    op = next((c.op for c in scenario.criteria if c.metric == metric), "<=")
    x, xticks = _coordinates(rows, xa)
    y, yticks = _coordinates(rows, ya)
    c = np.array([_colour_value(scenario, layout, r, metric) for r in rows])
    ok = np.array([bool(r["passed"]) for r in rows])
    fig, ax = plt.subplots(figsize=(7.2, 5.6), dpi=110)
    gx, gy = design.axis(xa), design.axis(ya)
    cmap = plt.get_cmap("viridis").with_extremes(bad="0.75")
    worst = np.nanmax if op in ("<=", "<") else np.nanmin
    handles = []
    if gx is not None and gy is not None and gx.kind == "grid" and gy.kind == "grid":
        # one cell per pair of grid values: the worst colour value of the cell's runs,
        # and how many of them passed
        xs, ys = sorted(set(x)), sorted(set(y))
        ix = {v: i for i, v in enumerate(xs)}
        iy = {v: i for i, v in enumerate(ys)}
        value = np.full((len(ys), len(xs)), np.nan)
        runs = np.zeros((len(ys), len(xs)), dtype=int)
        good = np.zeros((len(ys), len(xs)), dtype=int)
        cellvals: dict[tuple[int, int], list[float]] = {}
        for a, b, v, p in zip(x, y, c, ok):
            j, i = iy[b], ix[a]
            runs[j, i] += 1
            good[j, i] += int(p)
            cellvals.setdefault((j, i), []).append(v)
        for (j, i), vs in cellvals.items():
            arr = np.array(vs)
            fin = arr[~np.isnan(arr)]
            if fin.size:
                value[j, i] = worst(fin)
        shown = np.where(np.isfinite(value), value, np.nan)
        norm = _norm(colors, shown)
        mesh = ax.pcolormesh(_edges(xs), _edges(ys), np.ma.masked_invalid(shown), cmap=cmap,
                             norm=norm, shading="flat", edgecolors="white", linewidth=0.3)
        many = runs.max() > 1
        small = len(xs) * len(ys) > 150
        for (j, i) in cellvals:
            if many and not small:
                ax.text(xs[i], ys[j], f"{good[j, i]}/{runs[j, i]}", ha="center", va="center",
                        fontsize=8, fontweight="bold",
                        color="red" if good[j, i] < runs[j, i] else "black",
                        bbox=dict(boxstyle="round,pad=0.15", fc="white", ec="none", alpha=0.7))
            elif good[j, i] < runs[j, i]:
                ax.plot(xs[i], ys[j], marker="x", color="red", ms=6, mew=1.5, ls="none")
        if np.isfinite(value).any():
            cb = fig.colorbar(mesh, ax=ax)
            what = "worst over the cell's runs" if many else ""
            comp = "worst component" if metric_labels(scenario, metric) is not None else ""
            extra = ", ".join(w for w in (comp, what) if w)
            cb.set_label(f"{metric}" + (f" ({extra})" if extra else ""))
        note = ("cell text: runs passed / runs; red: not all passed" if many and not small else
                "red x: not passed")
        if (~np.isfinite(value)).any():
            note += "; grey: no finite value"
        ax.set_xlabel(f"{xa}\n{note}")
    else:
        fin = np.isfinite(c)
        norm = _norm(colors, c)
        if (fin & ok).any():
            handles.append(ax.scatter(x[ok & fin], y[ok & fin], c=c[ok & fin], cmap=cmap, norm=norm,
                                      marker="o", s=28, label="passed"))
        if (fin & ~ok).any():
            handles.append(ax.scatter(x[~ok & fin], y[~ok & fin], c=c[~ok & fin], cmap=cmap,
                                      norm=norm, marker="x", s=36, label="not passed"))
        if (~fin).any():
            ax.scatter(x[~fin], y[~fin], marker="x", color="0.5", s=36, label="no finite value")
        if handles:
            cb = fig.colorbar(handles[0], ax=ax)
            cb.set_label(metric if metric_labels(scenario, metric) is None else
                         f"{metric} (worst component)")
        ax.set_xlabel(xa)
        ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.12), ncol=3, fontsize=8)
    ax.set_ylabel(ya)
    if xticks:
        ax.set_xticks(range(len(xticks)), xticks)
    if yticks:
        ax.set_yticks(range(len(yticks)), yticks)
    ax.set_title(f"{scenario.name}{' / ' + str(variant) if variant else ''}: "
                 f"{int(ok.sum())}/{len(rows)} runs passed")
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def _coordinates(rows, axis: str) -> tuple[np.ndarray, list[str] | None]:
    """A map axis's values as numbers; the values of an axis of words (true/false, names) as
    the positions 0, 1, ... of their sorted list, which is returned for the tick labels."""
    values = [r[axis] for r in rows]
    try:
        return np.array([float(v) for v in values]), None
    except (TypeError, ValueError):
        words = sorted({str(v) for v in values})
        return np.array([float(words.index(str(v))) for v in values]), words


def _edges(v) -> np.ndarray:
    v = np.asarray(v, dtype=float)
    if v.size == 1:
        return np.array([v[0] - 0.5, v[0] + 0.5])
    mid = (v[1:] + v[:-1]) / 2
    return np.concatenate([[v[0] - (mid[0] - v[0])], mid, [v[-1] + (v[-1] - mid[-1])]])


def _norm(colors, c: np.ndarray):
    fin = c[np.isfinite(c)]
    if not fin.size:
        return None
    lo, hi = float(np.min(fin)), float(np.max(fin))
    if lo > 0 and hi / lo > 100:
        return colors.LogNorm(lo, hi)
    if hi > lo:
        return colors.Normalize(lo, hi)
    return colors.Normalize(lo - 1, hi + 1)


def _hist(plt, rows, axis: str, path: Path) -> None:
    v = np.array([float(r[axis]) for r in rows])
    ok = np.array([bool(r["passed"]) for r in rows])
    fig, ax = plt.subplots(figsize=(6.0, 4.0), dpi=110)
    bins = np.histogram_bin_edges(v, bins=min(30, max(5, int(math.sqrt(len(v))))))
    ax.hist([v[ok], v[~ok]], bins=bins, stacked=True, color=["tab:green", "tab:red"],
            label=["passed", "not passed"])
    ax.set_xlabel(axis)
    ax.set_ylabel("runs")
    draws = len({r.get("sample") for r in rows})
    ax.set_title(f"{axis}: {draws} draws, {len(v)} runs")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
