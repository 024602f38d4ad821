"""``quadfmu report``: run the comparison scenarios and write the results section.

    quadfmu report [--out docs/results.md] [--fig-dir docs/figures] [--runs-dir out/report]
                   [--in-process | --fmu-dir DIR] [--algorithm gauss-seidel|jacobi]

Runs the five comparison scenarios of Section 5 of Madeiras et al. (Drones 2024),
step-2-2-2, step-5-0-0, step-0-5-5 (Figure 10), bias-diagonal (Figure 11), bias-xz
(Figure 12), and the lemniscate (Figures 7-9) exactly as ``quadfmu run`` does (through
the FMUs unless ``--in-process``), each into ``RUNS_DIR/<scenario>/``. The Markdown
file then holds, read back from each run's metrics.json: per scenario and variant the
time to reach ||e_p|| < 5 cm and stay there, the integral of ||e_p|| dt, the final
||e_p|| and the peak ||u_sat||; every criterion and comparison with PASS/FAIL and the
measured values; for the bias runs the quantities that decide whether an integral can
cancel the bias and, from the recorded signals, why the criteria are what they are (when
our integral has unwound and the error settled, how steady [14]'s error is); and for
every failed convergence criterion a rerun over twice the horizon. Figures: the scenario's own plots, copied to ``FIG_DIR/<scenario>/``, plus
``error_norm.png``, ||e_p|| per variant overlaid (the lower plots of Figures 10-12),
drawn here from the recorded signals because scenario plots have no norm.

Exit code 0 when every run completed and every criterion and comparison passed, 1
otherwise (the document is written in both cases), 2 on bad input.
"""
from __future__ import annotations

import argparse
import dataclasses
import json
import math
import os
import shutil
from pathlib import Path
from typing import Any

import numpy as np

from quadfmu.orchestrator import VariantsResult

REPORT_SCENARIOS = ("step-2-2-2", "step-5-0-0", "step-0-5-5", "bias-diagonal", "bias-xz", "lemniscate")

#: column headings of known metrics
HEADINGS = {
    "settle_5cm_s": "time to ||e_p|| < 5 cm [s]",
    "iae_m_s": "∫ ||e_p|| dt [m s]",
    "final_error_m": "final ||e_p|| [m]",
    "peak_u_m_s2": "peak ||u_sat|| [m/s²]",
}

LAWS = """\
| variant | FMU | law u_sl = R u_sat (inertial), per axis i where indexed | bounds |
|---|---|---|---|
| ours | QuadController (its position law) | (45): -s(k_p e_p + k_v x_v, ε1 k_min) - s(k_η η_s, ε2 k_min), η_s by the modular integrator (46); s is the normed saturation (44) | ‖u_sl‖ ≤ (ε1 + ε2) k_min = k_min |
| nested ([39]) | QuadPositionNested | -σ(k_v x_v,i + σ(k_p e_p,i, k_1/2), k_1), no integral | per axis k_1 = ε1 k_min/√3, inner k_1/2 |
| componentwise ([40]) | QuadPositionComponentwise | -σ(k_p e_p,i + k_v x_v,i, k_1), no integral | per axis k_1 = ε1 k_min/√3 |
| componentwise robust ([14]) | QuadPositionComponentwiseRobust | -σ(k_p e_p,i + k_v x_v,i, k_1) - σ(k_η η_i, k_2), η̇ = k_p e_p + k_v x_v ((10), w1 = k_p, w2 = k_v) | per axis k_1 = ε1 k_min/√3, k_2 = ε2 k_min/√3, so ‖u_sl‖ ≤ k_min |

σ(x, k) = x (|x|^p/k^p + 1)^(-1/p) is the scalar form of (44); e_p = p - p_d (8), x_v = R e_v (9), (A5).
The paper describes the three baselines only in words (Section 5); these are representative
forms of the structures it names, implemented in `controllers/baselines.py`. All four laws use
the same gains k_p, k_v, k_η ((A18) from q1, q2, q3 of Table 1) and the same thrust and attitude
extraction (32)-(39), so they share the linear region -(k_p e_p + k_v x_v) [- k_η η] and differ
only in how they saturate. In the step scenarios the integral action of our law is off for every
variant, as in the paper's comparison with [40]; the nested and componentwise laws have none.
Our law flies in QuadController, which computes its command one step ahead, as the shipped
scenarios do; each baseline flies as a position-controller FMU with our attitude controller
after it (base/split.toml), the paper's loop under Gauss-Seidel.
"""


# --------------------------------------------------------------------------- formatting

def _num(x: Any, digits: int = 4) -> str:
    if x is None:
        return "–"
    if isinstance(x, list):
        return "[" + ", ".join(_num(v, digits) for v in x) + "]"
    x = float(x)
    if math.isnan(x):
        return "nan"
    if math.isinf(x):
        return "+inf" if x > 0 else "-inf"
    if x != 0.0 and (abs(x) < 1e-3 or abs(x) >= 1e5):
        return f"{x:.{digits - 1}e}"
    return f"{x:.{digits}g}"


def _metric(run: dict, name: str) -> str:
    value = run.get(name)
    if value is None and name in run.get("nonfinite", {}):
        flag = run["nonfinite"][name]
        if flag == "+inf" and name.startswith("settle"):
            return "not within the run"
        return str(flag)
    return _num(value)


def _verdict(passed: bool) -> str:
    return "PASS" if passed else "**FAIL**"


def _cell(text: str) -> str:
    return str(text).replace("|", "\\|")        # "||e_p||" must not split a table cell


def _table(header: list[str], rows: list[list[str]]) -> list[str]:
    out = ["| " + " | ".join(map(_cell, header)) + " |", "|" + "---|" * len(header)]
    out += ["| " + " | ".join(map(_cell, r)) + " |" for r in rows]
    return out


# --------------------------------------------------------------------------- physics of the bias runs

def _bias_facts(scenario) -> dict | None:
    """Bounds that decide whether an integral can cancel the plant's constant bias b."""
    plant = next((s for s in scenario.fmus.values() if s.fmu == "QuadPlant"), None)
    pos = scenario.fmus.get("controller")
    if plant is None or pos is None:
        return None
    b = tuple(float(plant.parameters.get(f"b_{a}", 0.0)) for a in "xyz")
    if not any(b):
        return None
    from quadfmu.controllers.gains import position_gains
    P = pos.parameters
    m, g, T_max = P.get("m", 0.55), P.get("g", 9.81), P.get("T_max", 6.5)
    eps1 = P.get("eps1", 0.8)
    k_min = T_max / m - g                        # (48) for a constant reference
    gains = position_gains(P.get("q1", 93.0), P.get("q2", 20.0), P.get("q3", 0.1))
    k2 = (1.0 - eps1) * k_min / math.sqrt(3.0)
    steady = math.sqrt(sum(max(abs(x) - k2, 0.0) ** 2 for x in b)) / gains.k_p
    return {"b": b, "b_norm": math.sqrt(sum(x * x for x in b)), "k_min": k_min, "eps2_kmin": (1.0 - eps1) * k_min,
            "k2": k2, "k_p": gains.k_p, "k_eta": gains.k_eta, "steady_componentwise": steady}


# --------------------------------------------------------------------------- figures

def _error_norm_figure(scenario, result, path: Path) -> bool:
    """||e_p|| per variant, linear and logarithmic, from the signals of the first settle-time
    metric with reduce = "norm" (the 5 cm threshold dotted)."""
    spec = next((m for m in scenario.metrics.values() if m.kind == "settle_time" and m.reduce == "norm"
                 and m.minus is not None), None)
    if spec is None or not isinstance(result, VariantsResult):
        return False
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(8.0, 6.0), dpi=120)
    FigureCanvasAgg(fig)
    axes = [fig.add_subplot(2, 1, 1), fig.add_subplot(2, 1, 2)]
    for j, (name, run) in enumerate(result.variants.items()):
        if not len(run.time):
            continue
        e = np.zeros(len(run.time))
        for s, m in zip(spec.signals, spec.minus):
            d = run.signal(s) - (run.signal(m) if isinstance(m, str) else float(m))
            e += d * d
        e = np.sqrt(e)
        label = scenario.variants[name].label
        for ax in axes:
            ax.plot(run.time, e, lw=1.2, color=f"C{j % 10}", label=label)
    for ax in axes:
        ax.axhline(spec.threshold, color="0.3", lw=1.0, ls=":", label=f"{spec.threshold:g} m")
        ax.grid(True, alpha=0.3)
        ax.set_ylabel("||e_p|| [m]")
    axes[1].set_yscale("log")
    axes[1].set_xlabel("time [s]")
    axes[0].legend(fontsize="small", loc="best")
    fig.suptitle(f"{scenario.name}: position error norm ||p - p_d|| per variant")
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path)
    return True


# --------------------------------------------------------------------------- running

def _longer_run(scenario, variant, resolver, args, out_dir: Path) -> dict:
    """Rerun one variant over twice the horizon; its metrics.json content."""
    from quadfmu.orchestrator import run_scenario
    longer = dataclasses.replace(scenario, stop_time=scenario.start_time + 2.0 * (scenario.stop_time
                                                                                  - scenario.start_time))
    run_scenario(longer, resolver=resolver, out_dir=out_dir, algorithm=args.algorithm,
                 in_process=args.in_process, variants=[variant], plots=False)
    doc = json.loads((out_dir / "metrics.json").read_text())
    return {"stop_time": longer.stop_time, **doc["variants"][variant]}


def generate(args, resolver, scenarios_dir) -> int:
    """``quadfmu report``: fly the comparison scenarios (from ``scenarios_dir``, with the
    models ``resolver`` gives) and write the results document and its figures."""
    from quadfmu.orchestrator import read_scenario, outputs, run_scenario
    from quadfmu.orchestrator.command import resolve_scenario_path

    out_md = Path(args.out)
    fig_dir = Path(args.fig_dir)
    runs_dir = Path(args.runs_dir)
    sections, summary, disagreements = [], [], []
    all_passed = True
    scenarios = []
    for name in REPORT_SCENARIOS:
        scenarios.append(read_scenario(resolve_scenario_path(name, scenarios_dir)))   # all valid before any run
    for sc in scenarios:
        run_dir = runs_dir / sc.name
        if run_dir.exists():
            shutil.rmtree(run_dir)
        result = run_scenario(sc, resolver=resolver, out_dir=run_dir, algorithm=args.algorithm,
                              in_process=args.in_process)
        print(outputs.format_summary(sc, result), flush=True)
        all_passed &= bool(result.passed)
        doc = json.loads((run_dir / "metrics.json").read_text())
        figs = _figures(sc, result, run_dir, fig_dir / sc.name)
        lines, failed = _section(sc, doc, figs, out_md.parent, result)
        for item in failed:
            extra = []
            if item["metric"] == "final_error_m" and item["op"] in ("<", "<="):
                longer = _longer_run(sc, item["variant"], resolver, args,
                                     runs_dir / f"{sc.name}-longer-{item['variant']}")
                extra.append(f"rerun of {item['variant']} over {_num(longer['stop_time'])} s: final ||e_p|| = "
                             f"{_num(longer['final_error_m'])} m")
            disagreements.append((sc, doc, item, extra))
        sections += lines
        summary += _summary_rows(sc, doc)
    text = _document(args, scenarios, summary, sections, disagreements, out_md.parent)
    out_md.parent.mkdir(parents=True, exist_ok=True)
    out_md.write_text(text)
    print(f"wrote {out_md} and the figures in {fig_dir}")
    return 0 if all_passed else 1


def _figures(sc, result, run_dir: Path, target: Path) -> list[Path]:
    if target.exists():
        for old in target.glob("*.png"):
            old.unlink()
    target.mkdir(parents=True, exist_ok=True)
    out = []
    if _error_norm_figure(sc, result, target / "error_norm.png"):
        out.append(target / "error_norm.png")
    for spec in sc.plots:
        src = run_dir / spec.file
        if src.is_file():
            dst = target / Path(spec.file).name
            shutil.copyfile(src, dst)
            out.append(dst)
    return out


# --------------------------------------------------------------------------- document

def _runs(doc: dict) -> dict[str, dict]:
    return doc["variants"] if "variants" in doc else {None: doc}


def _summary_rows(sc, doc) -> list[list[str]]:
    rows = []
    for v, run in _runs(doc).items():
        for c in run["criteria"]:
            rows.append([sc.name, v or "–", c["name"], f"{_num(c['value'])} {c['op']} {_num(c['limit'])}",
                         _verdict(c["passed"])])
    for c in doc.get("comparisons", []):
        vals = ", ".join(f"{k} {_num(x)}" for k, x in c["against"].items())
        rows.append([sc.name, c["variant"], c["name"], f"{_num(c['value'])} {c['op']} {vals}", _verdict(c["passed"])])
    return rows


def _section(sc, doc, figs: list[Path], base: Path, result=None) -> tuple[list[str], list[dict]]:
    lines = [f"## {sc.name}", "", sc.description + ".", ""]
    runs = _runs(doc)
    failed = []
    if "variants" in doc:
        names = sc.summary_metrics or [n for n in HEADINGS if n in sc.metrics]
        header = ["variant", "FMU"] + [HEADINGS.get(n, n) for n in names] + ["run"]
        rows = []
        for v, run in runs.items():
            fmu = sc.fmus_for_variant(v)["controller"].fmu if "controller" in sc.fmus else "–"
            rows.append([v, fmu] + [_metric(run, n) for n in names]
                        + [f"{run['status']}, {_num(run['sim_s'])} s simulated in {_num(run['total_s'], 3)} s"])
        lines += _table(header, rows) + [""]
    else:
        run = runs[None]
        rows = [[n, _metric(run, n)] for n in sc.metrics]
        lines += _table(["metric", "value"], rows) + [
            "", f"Run: {run['status']}, {_num(run['sim_s'])} s simulated in {_num(run['total_s'], 3)} s.", ""]
    facts = _bias_facts(sc)
    if facts is not None:
        over = [i for i, x in enumerate(facts["b"]) if abs(x) > facts["k2"]]
        if over:
            tail = (f"The components {', '.join('xyz'[i] for i in over)} exceed k_2: with k_p = "
                    f"{_num(facts['k_p'])} 1/s² the per-axis integral leaves the steady error (|b_i| - k_2)/k_p "
                    f"per such axis, a predicted steady ‖e_p‖ of {_num(facts['steady_componentwise'])} m for the "
                    f"componentwise robust law.")
        else:
            tail = "Every component is below k_2, so both integrals can cancel the bias."
        lines += [f"Bias b = {_num(list(facts['b']))} m/s², ‖b‖ = {_num(facts['b_norm'])} m/s²; k_min = "
                  f"{_num(facts['k_min'])} m/s², so the normed integral of our law supplies up to ε2 k_min = "
                  f"{_num(facts['eps2_kmin'])} m/s² in any direction and the per-axis integral of the "
                  f"componentwise robust law up to k_2 = ε2 k_min/√3 = {_num(facts['k2'])} m/s² per axis. "
                  + tail + " The integral terms are saturated while k_η ‖η‖ exceeds ε2 k_min (ours) or "
                  "k_η |η_i| exceeds k_2 (componentwise robust).", ""]
        if "final_eta_norm" in sc.metrics:
            rows = []
            for v, run in runs.items():
                eta = run.get("final_eta_norm")
                if eta is None:
                    continue
                rows.append([v, _num(eta), _num(facts["k_eta"] * eta)])
            lines += _table(["variant", "final ‖η‖", "final k_η ‖η‖ [m/s²]"], rows) + [""]
        if isinstance(result, VariantsResult):
            lines += _bias_rationale(sc, result, facts)
    crit_rows = []
    for v, run in runs.items():
        for c in run["criteria"]:
            crit_rows.append([v or "–", c["name"], _num(c["value"]), f"{c['op']} {_num(c['limit'])}",
                              _verdict(c["passed"])])
            if not c["passed"]:
                failed.append({"variant": v, **c})
    if crit_rows:
        lines += ["Criteria:", ""] + _table(["variant", "criterion", "measured", "limit", "result"], crit_rows) + [""]
    comp_rows = []
    for c in doc.get("comparisons", []):
        vals = ", ".join(f"{k} {_num(x)}" for k, x in c["against"].items())
        comp_rows.append([c["name"], f"{c['variant']} {_num(c['value'])}", c["op"], vals, _verdict(c["passed"])])
        if not c["passed"]:
            failed.append({"variant": c["variant"], "metric": c["metric"], "op": c["op"], "name": c["name"],
                           "value": c["value"], "limit": c["against"]})
    if comp_rows:
        lines += ["Comparisons:", ""] + _table(["comparison", "value", "op", "against", "result"], comp_rows) + [""]
    for f in figs:
        rel = os.path.relpath(f, base).replace(os.sep, "/")
        lines += [f"![{sc.name}: {f.stem}]({rel})", ""]
    return lines, failed


def _error_norm(run, spec) -> np.ndarray:
    e = np.zeros(len(run.time))
    for s, m in zip(spec.signals, spec.minus):
        d = run.signal(s) - (run.signal(m) if isinstance(m, str) else float(m))
        e += d * d
    return np.sqrt(e)


def _bias_rationale(sc, result, facts) -> list[str]:
    """Why the bias criteria are what they are, from the runs: when our integral has unwound
    and the error has settled (the run's length), and how steady [14]'s error is."""
    spec = sc.metrics.get("final_error_m")
    if spec is None or spec.minus is None:
        return []
    out = ["Why the criteria are what they are. The paper claims that our law drives the error "
           "to zero under a constant bias with ‖b‖ < ε2 k_min and that the componentwise robust "
           "law [14] does not when a component of b exceeds k_2. What the runs show about the "
           "integrals and the time the errors take:", ""]
    for name, run in result.variants.items():
        if not len(run.time) or run.status != "completed":
            continue
        fmu = sc.fmus_for_variant(name)["controller"].fmu
        e = _error_norm(run, spec)
        t = run.time
        below = np.flatnonzero(e >= 1e-3)
        if below.size and below[-1] == len(t) - 1:
            settled = "‖e_p‖ is not below 1 mm at the end"
        else:
            settled = f"‖e_p‖ stays below 1 mm from {_num(t[below[-1] + 1]) if below.size else _num(t[0])} s"
        i_mid = int(np.searchsorted(t, sc.start_time + 0.5 * (sc.stop_time - sc.start_time)))
        i_back = int(np.searchsorted(t, sc.stop_time - 20.0))
        label = sc.variants[name].label
        if fmu in ("QuadPositionController", "QuadController"):      # our law
            eta = np.sqrt(sum(run.signal(f"controller.eta_{a}") ** 2 for a in "xyz")) * facts["k_eta"]
            wound = np.flatnonzero(eta > facts["eps2_kmin"])
            if not wound.size:
                unwound = f"k_η ‖η‖ stays below ε2 k_min = {_num(facts['eps2_kmin'])} m/s²"
            elif wound[-1] + 1 < len(t):
                unwound = (f"k_η ‖η‖ exceeds ε2 k_min = {_num(facts['eps2_kmin'])} m/s² until "
                           f"{_num(t[wound[-1] + 1])} s")
            else:
                unwound = (f"k_η ‖η‖ still exceeds ε2 k_min = {_num(facts['eps2_kmin'])} m/s² at the "
                           "end of the run")
            out.append(f"- {label}: {unwound} (the integral winds up in the saturated transient, and "
                       f"while k_η ‖η‖ exceeds ε2 k_min the saturated integral has the norm ε2 k_min, "
                       f"not ‖b‖); at {_num(t[i_mid])} s ‖e_p‖ = {_num(e[i_mid])} m and k_η ‖η‖ = "
                       f"{_num(eta[i_mid])} m/s²; {settled}; ‖e_p‖ = {_num(e[-1])} m at {_num(t[-1])} s.")
        else:
            steady = facts["steady_componentwise"]
            verdict = (f"against the steady error (|b_i| - k_2)/k_p of {_num(steady)} m predicted above: "
                       "a steady error that does not decay" if steady > 0 else
                       "every bias component is below k_2, so its integral cancels the bias too")
            out.append(f"- {label}: ‖e_p‖ = {_num(e[i_back])} m at {_num(t[i_back])} s and "
                       f"{_num(e[-1])} m at {_num(t[-1])} s (ratio {_num(e[-1] / e[i_back])}), {verdict}.")
    return out + [""]


def _explain(sc, doc, item) -> list[str]:
    """Reasons computed from the run and the scenario's parameters, where they apply."""
    facts = _bias_facts(sc)
    if facts is None or item["metric"] != "final_error_m":
        return []
    run = _runs(doc)[item["variant"]]
    fmu = sc.fmus_for_variant(item["variant"])["controller"].fmu
    out = []
    if item["op"] in (">", ">=") and fmu == "QuadPositionComponentwiseRobust":
        out.append(f"Its per-axis integral is pinned at k_2 = {_num(facts['k2'])} m/s²; the proportional term "
                   f"holds the rest of each bias component, so the steady error is set by k_p, not by k_2 "
                   f"alone: predicted {_num(facts['steady_componentwise'])} m, measured {_num(run['final_error_m'])} m. "
                   f"The error stays above zero (the paper's claim) but below the limit {_num(item['limit'])} m.")
    if item["op"] in ("<", "<=") and run.get("final_eta_norm") is not None:
        k_eta_eta = facts["k_eta"] * run["final_eta_norm"]
        if k_eta_eta > facts["eps2_kmin"]:
            out.append(f"At the end of the run k_η ‖η‖ = {_num(k_eta_eta)} m/s² still exceeds ε2 k_min = "
                       f"{_num(facts['eps2_kmin'])} m/s²: the integral wound up during the saturated transient, its "
                       f"saturated output has the norm ε2 k_min > ‖b‖ = {_num(facts['b_norm'])} m/s², and the "
                       f"proportional term holds the difference until the integrator has unwound.")
    return out


def _document(args, scenarios, summary, sections, disagreements, base: Path) -> str:
    how = "in process (the FMU slave classes called directly)" if args.in_process else \
        ("the FMUs in " + str(args.fmu_dir) if args.fmu_dir is not None else "the FMUs built from this source tree")
    n_pass = sum(1 for r in summary if r[-1] == "PASS")
    lines = ["# Results", "",
             "Generated by `quadfmu report`; every number and figure below comes from that command "
             f"(runs {how}, written to `{args.runs_dir}`). Rerun it to regenerate this file.", "",
             "Scenarios: " + ", ".join(f"`scenarios/{sc.name}.toml`" for sc in scenarios) + ".", "",
             "## The position laws compared", "", LAWS,
             "## Criteria and comparisons", "",
             f"{n_pass} of {len(summary)} pass.", ""]
    lines += _table(["scenario", "variant", "criterion or comparison", "measured", "result"], summary) + [""]
    if disagreements:
        lines += ["## Where the measurements disagree with the stated criteria", "",
                  "The criteria are kept as stated; the measured values and the reasons computed from "
                  "the runs follow.", ""]
        for sc, doc, item, extra in disagreements:
            lim = item["limit"]
            lim = ", ".join(f"{k} {_num(x)}" for k, x in lim.items()) if isinstance(lim, dict) else _num(lim)
            lines.append(f"- **{sc.name}, {item['variant']}**: {item['name']}: measured {_num(item['value'])} "
                         f"{item['op']} {lim} fails.")
            for s in _explain(sc, doc, item) + extra:
                s = s[0].upper() + s[1:]
                lines.append(f"  {s}" if s.endswith(".") else f"  {s}.")
        lines.append("")
    lines += sections
    return "\n".join(lines).rstrip() + "\n"


# --------------------------------------------------------------------------- command

def configure(p: argparse.ArgumentParser) -> None:
    p.add_argument("--out", type=Path, default=Path("docs/results.md"), help="Markdown file (default docs/results.md)")
    p.add_argument("--fig-dir", type=Path, default=Path("docs/figures"),
                   help="folder for the figures (default docs/figures)")
    p.add_argument("--runs-dir", type=Path, default=Path("out/report"),
                   help="folder for the runs' outputs (default out/report)")
    from quadfmu.orchestrator.command import add_model_options
    add_model_options(p)
