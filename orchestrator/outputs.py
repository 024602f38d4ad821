"""Outputs of a run: time series CSV, metrics.json, PNG plots and a summary table.

Single run, in DIR:
    timeseries.csv    header ``time,fmu.var,...``; values with 17 significant digits
    metrics.json      scenario, passed, status, message, criteria, every metric under
                      its own name, notes, wall_s, total_s, sim_s, steps, algorithm, ...;
                      claims (paper, simulation, ratio, verdict) when the scenario has any
    scenario.json     the scenario as run: its TOML with what it extends merged in
    <plots>.png       one per [[plots]] entry

Variant run, in DIR:
    metrics.json      scenario, passed, status, message, "variants": {name: <the keys of
                      a single run>}, "comparisons": [...]
    scenario.json     as for a single run
    <variant>/timeseries.csv
    <plots>.png       one per [[plots]] entry, the variants overlaid (one colour each)
"""
from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any, Sequence

import numpy as np

from .results import ClaimResult, CriterionResult, RunResult, VariantsResult, json_number
from .schema import PlotSpec, ScenarioSpec

__all__ = ["write_outputs", "write_timeseries", "run_dict", "metrics_document",
           "format_summary", "plot_single", "plot_variants"]

MAX_MESSAGES_IN_JSON = 20


def write_timeseries(path: Path, result: RunResult) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    data = np.column_stack([result.time, result.values]) if len(result.time) else \
        np.empty((0, 1 + len(result.names)))
    header = ",".join(["time"] + list(result.names))
    np.savetxt(path, data, fmt="%.17g", delimiter=",", header=header, comments="")


def _messages(result: RunResult) -> dict[str, list[dict[str, Any]]]:
    out = {}
    for fmu, entries in result.logs.items():
        severe = [e for e in entries if e.status >= 1]
        if severe:
            out[fmu] = [e.as_dict() for e in severe[-MAX_MESSAGES_IN_JSON:]]
    return out


def run_dict(scenario: ScenarioSpec, result: RunResult) -> dict[str, Any]:
    """The metrics.json content of one run."""
    d: dict[str, Any] = {
        "scenario": scenario.name,
        "description": scenario.description,
    }
    if result.variant is not None:
        d["variant"] = result.variant
    d.update({
        "passed": bool(result.passed),
        "status": result.status,
        "message": result.message,
        "failure": result.failure,
        "algorithm": result.algorithm,
        "in_process": result.in_process,
        "step_size": result.step_size,
        "start_time": result.start_time,
        "stop_time": result.stop_time,
        "steps": int(result.steps),
        "sim_s": json_number(result.sim_s),
        "wall_s": result.wall_s,
        "total_s": result.total_s,
        "order": list(result.order),
        "criteria": [c.as_dict() for c in result.criteria],
    })
    if scenario.claims:
        d["claims"] = [c.as_dict() for c in result.claims]
    notes: dict[str, list[str]] = {}
    nonfinite: dict[str, Any] = {}
    for name, m in result.metrics.items():
        d[name] = m.json_value()
        n = m.json_notes()
        if n:
            notes[name] = n
        f = m.json_flags()
        if f is not None:
            nonfinite[name] = f
    d["notes"] = notes
    d["nonfinite"] = nonfinite
    d["scenario_notes"] = list(getattr(result, "notes", []))
    d["fmu_messages"] = _messages(result)
    return d


def metrics_document(scenario: ScenarioSpec, out: RunResult | VariantsResult) -> dict[str, Any]:
    if isinstance(out, VariantsResult):
        return {
            "scenario": scenario.name,
            "description": scenario.description,
            "passed": bool(out.passed),
            "status": out.status,
            "message": out.message,
            "algorithm": next(iter(out.variants.values())).algorithm if out.variants else scenario.algorithm,
            "variants": {name: run_dict(scenario, r) for name, r in out.variants.items()},
            "comparisons": [c.as_dict() for c in out.comparisons],
        }
    return run_dict(scenario, out)


def write_outputs(scenario: ScenarioSpec, out: RunResult | VariantsResult, out_dir: Path, plots: bool = True) -> list[Path]:
    """Write CSV, JSON and plots; returns the files written."""
    out_dir.mkdir(parents=True, exist_ok=True)
    written: list[Path] = []
    if isinstance(out, VariantsResult):
        for name, r in out.variants.items():
            p = out_dir / name / "timeseries.csv"
            write_timeseries(p, r)
            written.append(p)
    else:
        p = out_dir / "timeseries.csv"
        write_timeseries(p, out)
        written.append(p)
    p = out_dir / "metrics.json"
    p.write_text(json.dumps(metrics_document(scenario, out), indent=2, allow_nan=False) + "\n")
    written.append(p)
    if scenario.source is not None:
        p = out_dir / "scenario.json"
        p.write_text(json.dumps(scenario.source, indent=2, default=str) + "\n")
        written.append(p)
    if plots and scenario.plots:
        for spec in scenario.plots:
            target = out_dir / spec.file
            target.parent.mkdir(parents=True, exist_ok=True)
            if isinstance(out, VariantsResult):
                labels = {n: scenario.variants[n].label for n in out.variants}
                plot_variants(spec, out.variants, labels, target)
            else:
                plot_single(spec, out, target)
            written.append(target)
    return written


# --------------------------------------------------------------------------- summary


def _fmt(x: Any) -> str:
    if isinstance(x, list):
        return "[" + ", ".join(_fmt(v) for v in x) + "]"
    if x is None:
        return "-"
    x = float(x)
    if math.isnan(x):
        return "nan"
    if math.isinf(x):
        return "+inf" if x > 0 else "-inf"
    return f"{x:.6g}"


def _criteria_table(criteria: Sequence[CriterionResult], indent: str = "") -> list[str]:
    if not criteria:
        return []
    w = max(len(c.name) for c in criteria)
    lines = []
    for c in criteria:
        if c.na:
            lines.append(f"{indent}{c.name:<{w}}  {'n/a':>12} {c.op:>2} {_fmt(c.limit):<12} {c.na}")
            continue
        lines.append(f"{indent}{c.name:<{w}}  {_fmt(c.value):>12} {c.op:>2} {_fmt(c.limit):<12} "
                     f"{'PASS' if c.passed else 'FAIL'}")
    return lines


def _claims_table(claims: Sequence[ClaimResult], indent: str = "") -> list[str]:
    """Paper against simulation, the ratio and "agrees" or "differs", one line per claim."""
    if not claims:
        return []

    def fmt(v: float | list[float], ratio: bool = False) -> str:
        def one(x: float) -> str:
            return "-" if ratio and not math.isfinite(x) else (f"{x:.3g}" if ratio else _fmt(x))
        return "[" + ", ".join(one(x) for x in v) + "]" if isinstance(v, list) else one(v)

    rows = []
    for c in claims:
        test = f"sim {c.op} paper" if c.op else f"ratio within 1 +- {c.rtol:g}"
        role = " (calibrated on it)" if c.role == "calibration" else ""
        rows.append((c.name, fmt(c.paper), fmt(c.value), fmt(c.ratio, True), test, c.verdict + role))
    header = ("claim", "paper", "simulation", "ratio", "test", "verdict")
    widths = [max(len(r[i]) for r in rows + [header]) for i in range(len(header))]
    lines = [f"{indent}claims (published results about the hardware; they do not decide the exit code):"]
    for r in [header] + rows:
        lines.append(indent + "  " + "  ".join(x.ljust(w) for x, w in zip(r, widths)).rstrip())
    return lines


MAX_WARNINGS_IN_SUMMARY = 5


def _warnings(result: RunResult) -> list[str]:
    """The fmi2Warning messages the FMUs logged, each once, at most a few per FMU."""
    out = []
    for fmu, entries in result.logs.items():
        seen: list[str] = []
        for e in entries:
            if e.status == 1 and e.message not in seen:
                seen.append(e.message)
        for m in seen[:MAX_WARNINGS_IN_SUMMARY]:
            m = m[len(fmu) + 2:] if m.startswith(f"{fmu}: ") else m
            out.append(f"warning: {fmu}: {m}")
        if len(seen) > MAX_WARNINGS_IN_SUMMARY:
            out.append(f"warning: {fmu}: ({len(seen) - MAX_WARNINGS_IN_SUMMARY} more in metrics.json)")
    return out


def _notes_and_warnings(result: RunResult) -> list[str]:
    return [f"note: {n}" for n in getattr(result, "notes", [])] + _warnings(result)


def format_summary(scenario: ScenarioSpec, out: RunResult | VariantsResult) -> str:
    """A short human-readable summary of a run or a variant comparison: the criteria,
    the notes of the scenario's [[agree]] entries whose values differ, and the warnings
    the FMUs logged."""
    lines: list[str] = []
    if not isinstance(out, VariantsResult):
        head = f"{scenario.name}: {out.status}, {out.steps} steps to t = {_fmt(out.sim_s)} s " \
               f"({out.algorithm}, {out.wall_s:.3f} s stepping)"
        lines.append(head)
        if out.message:
            lines.append(f"  {out.message}")
        lines += [f"  {x}" for x in _notes_and_warnings(out)]
        lines += _criteria_table(out.criteria, "  ")
        if not out.criteria:
            for name, m in out.metrics.items():
                lines.append(f"  {name} = {'n/a' if m.na else _fmt(m.value)}")
        lines += _claims_table(getattr(out, "claims", []), "  ")
        lines.append("PASSED" if out.passed else "FAILED")
        return "\n".join(lines)

    runs = out.variants
    metric_names = scenario.summary_metrics
    if metric_names is None:
        first = next(iter(runs.values()), None)
        metric_names = [n for n, m in (first.metrics.items() if first else []) if not m.vector]
    header = ["variant", "status"] + list(metric_names) + ["criteria"]
    rows = []
    for name, r in runs.items():
        crit = "PASS" if all(c.passed for c in r.criteria) else "FAIL"
        if not r.criteria:
            crit = "-"
        rows.append([name, r.status] + ["n/a" if r.metrics[m].na else _fmt(r.metrics[m].value)
                                         for m in metric_names] + [crit])
    widths = [max(len(str(x)) for x in col) for col in zip(header, *rows)]
    lines.append(f"{scenario.name}: {len(runs)} variants")
    lines.append("  " + "  ".join(str(h).ljust(w) for h, w in zip(header, widths)))
    for row in rows:
        lines.append("  " + "  ".join(str(x).ljust(w) for x, w in zip(row, widths)))
    shared = None
    for r in runs.values():
        mine = _notes_and_warnings(r)
        shared = mine if shared is None else [x for x in shared if x in mine]
    shared = shared or []
    lines += [f"  {x}" for x in shared]
    for name, r in runs.items():
        if r.message:
            lines.append(f"  {name}: {r.message}")
        lines += [f"  {name}: {x}" for x in _notes_and_warnings(r) if x not in shared]
        failed = [c for c in r.criteria if not c.passed]
        for line in _criteria_table(failed, f"  {name}: "):
            lines.append(line)
        lines += _claims_table(getattr(r, "claims", []), f"  {name}: ")
    for c in out.comparisons:
        vals = ", ".join(f"{k} {_fmt(v)}" for k, v in c.against.items())
        lines.append(f"  {c.name}: {c.variant} {_fmt(c.value)} {c.op} {vals}  "
                     f"{'PASS' if c.passed else 'FAIL'}")
    lines.append("PASSED" if out.passed else "FAILED")
    return "\n".join(lines)


# --------------------------------------------------------------------------- plots


def _figure(figsize=(8.0, 4.5)):
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=figsize, dpi=120)
    FigureCanvasAgg(fig)
    return fig


def _series(result: RunResult, name_or_value: str | float) -> np.ndarray:
    if isinstance(name_or_value, str):
        return result.signal(name_or_value)
    return np.full(len(result.time), float(name_or_value))


def unwrap_on_branch(y: np.ndarray, ref: np.ndarray | None = None) -> np.ndarray:
    """An angle drawn without its 2 pi jumps: ``y`` unwrapped along its finite samples
    (a change of more than pi between samples is taken as a wrap), then shifted by the
    multiple of 2 pi that puts its first finite sample within pi of ``ref`` there (the
    overlay it is compared with), so that both are drawn on one branch."""
    y = np.array(y, dtype=float)
    ok = np.isfinite(y)
    if not ok.any():
        return y
    y[ok] = np.unwrap(y[ok])
    if ref is not None:
        both = np.flatnonzero(ok & np.isfinite(ref))
        if both.size:
            i = int(both[0])
            y[ok] += 2.0 * np.pi * np.round((ref[i] - y[i]) / (2.0 * np.pi))
    return y


def _curve(result: RunResult, spec: PlotSpec, i: int) -> np.ndarray:
    y = result.signal(spec.signals[i])
    if spec.minus is not None:
        y = y - _series(result, spec.minus[i])
    if spec.unwrap:
        y = unwrap_on_branch(y, result.signal(spec.overlay[i]) if spec.overlay else None)
    return y


def _label(spec: PlotSpec, i: int) -> str:
    if spec.labels and i < len(spec.labels):
        return spec.labels[i]
    s = spec.signals[i]
    if spec.minus is not None:
        m = spec.minus[i]
        s += f" - {m}" if isinstance(m, str) else (f" - {m:g}" if m else "")
    return s


def _hlines(ax, result: RunResult, spec: PlotSpec) -> None:
    for j, hl in enumerate(spec.hline or []):
        if isinstance(hl, str):
            ax.plot(result.time, result.signal(hl), color="0.3", lw=1.0, ls=":",
                    label=hl)
        else:
            ax.axhline(hl, color="0.3", lw=1.0, ls=":", label=f"{hl:g}" if j == 0 else None)


def _finish(fig, ax, spec: PlotSpec, xlabel: str, ylabel: str | None, legend: bool = True) -> None:
    if spec.title:
        fig.suptitle(spec.title)
    if xlabel:
        ax.set_xlabel(xlabel)
    if ylabel:
        ax.set_ylabel(ylabel)
    ax.grid(True, alpha=0.3)
    if legend and ax.get_legend_handles_labels()[0]:
        ax.legend(fontsize="small", loc="best")


def _path_axes(fig, spec: PlotSpec):
    return fig.add_subplot(projection="3d") if spec.kind == "xyz" else fig.add_subplot()


def _finish_path(fig, ax, spec: PlotSpec, curves: list[np.ndarray]) -> None:
    """Axis labels (``labels`` name the axes of xy/xyz plots), aspect, inversion, legend."""
    names = spec.labels if spec.labels and len(spec.labels) >= len(spec.signals) else spec.signals
    ax.set_xlabel(spec.xlabel or names[0])
    ax.set_ylabel(spec.ylabel or names[1])
    if spec.kind == "xyz":
        ax.set_zlabel(names[2])
        ranges = []
        for c in curves:
            c = c[np.isfinite(c)]
            ranges.append(float(np.ptp(c)) if c.size else 1.0)
        top = max(ranges) or 1.0
        ax.set_box_aspect([max(r, 0.05 * top) for r in ranges])
    else:
        ax.set_aspect("equal", adjustable="datalim")
        ax.grid(True, alpha=0.3)
    for axis in spec.invert or []:
        getattr(ax, f"invert_{axis}axis")()
    if spec.title:
        fig.suptitle(spec.title)
    if ax.get_legend_handles_labels()[0]:
        ax.legend(fontsize="small", loc="best")


def plot_single(spec: PlotSpec, result: RunResult, path: Path) -> None:
    """One run: all signals of the entry on one axes (dashed: overlay references)."""
    fig = _figure((7.0, 6.0) if spec.kind != "time" else (8.0, 4.5))
    if spec.kind in ("xy", "xyz"):
        ax = _path_axes(fig, spec)
        curves = [_curve(result, spec, i) for i in range(len(spec.signals))]
        if spec.overlay:
            ax.plot(*(result.signal(s) for s in spec.overlay), ls="--", color="k", lw=0.9,
                    label="reference")
        ax.plot(*curves, lw=1.3, color="C0", label="path")
        _finish_path(fig, ax, spec, curves)
    else:
        ax = fig.add_subplot()
        for i in range(len(spec.signals)):
            line, = ax.plot(result.time, _curve(result, spec, i), lw=1.2, label=_label(spec, i))
            if spec.overlay:
                ax.plot(result.time, result.signal(spec.overlay[i]), ls="--", lw=0.9,
                        color=line.get_color(), label=f"{spec.overlay[i]} (dashed)")
        _hlines(ax, result, spec)
        for axis in spec.invert or []:
            getattr(ax, f"invert_{axis}axis")()
        _finish(fig, ax, spec, spec.xlabel or "time [s]", spec.ylabel)
    fig.tight_layout()
    fig.savefig(path)


def plot_variants(spec: PlotSpec, runs: dict[str, RunResult], labels: dict[str, str], path: Path) -> None:
    """Variants overlaid, one colour per variant; one panel per signal for time plots."""
    colors = [f"C{i}" for i in range(10)]
    names = list(runs)
    if spec.kind in ("xy", "xyz"):
        fig = _figure((7.0, 6.0))
        ax = _path_axes(fig, spec)
        ref = next((r for r in runs.values() if len(r.time)), None)
        if spec.overlay and ref is not None:
            ax.plot(*(ref.signal(s) for s in spec.overlay), ls="--", color="k", lw=0.9,
                    label="reference")
        all_curves: list[np.ndarray] = []
        for j, name in enumerate(names):
            r = runs[name]
            curves = [_curve(r, spec, i) for i in range(len(spec.signals))]
            all_curves = [np.concatenate([a, c]) for a, c in zip(all_curves, curves)] if all_curves else curves
            ax.plot(*curves, lw=1.2, color=colors[j % 10], label=labels.get(name, name))
        _finish_path(fig, ax, spec, all_curves)
    else:
        n = len(spec.signals)
        fig = _figure((8.0, 2.2 + 1.8 * n))
        axes = [fig.add_subplot(n, 1, i + 1) for i in range(n)]
        for i, ax in enumerate(axes):
            for j, name in enumerate(names):
                r = runs[name]
                ax.plot(r.time, _curve(r, spec, i), lw=1.2, color=colors[j % 10],
                        label=labels.get(name, name) if i == 0 else None)
            if spec.overlay:
                r = runs[names[0]]
                ax.plot(r.time, r.signal(spec.overlay[i]), ls="--", color="k", lw=0.9,
                        label="reference" if i == 0 else None)
            if spec.hline:
                _hlines(ax, runs[names[0]], spec)
            ax.set_ylabel(_label(spec, i) if n > 1 else (spec.ylabel or _label(spec, i)))
            ax.grid(True, alpha=0.3)
            for axis in spec.invert or []:
                getattr(ax, f"invert_{axis}axis")()
            if i < n - 1:
                ax.tick_params(labelbottom=False)
        axes[-1].set_xlabel(spec.xlabel or "time [s]")
        if spec.title:
            fig.suptitle(spec.title)
        if axes[0].get_legend_handles_labels()[0]:
            axes[0].legend(fontsize="small", loc="best", ncol=min(4, len(names) + 1))
    fig.tight_layout()
    fig.savefig(path)
