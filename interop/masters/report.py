"""The text of ``quadfmu masters``: the agreement table (the largest difference of each
engine from our run of the same algorithm, per signal) and the table of the scenario's
criteria on each engine's record, as plain lines or Markdown tables."""
from __future__ import annotations

import math


def _fmt_value(x: float) -> str:
    return f"{x:.4g}" if math.isfinite(x) else str(x)


def header_lines(rep: dict, scenario_name: str) -> list[str]:
    """What was not compared, and why; with columns to show, the line that heads them."""
    lines = [f"# {engine}: not available ({why})" for engine, why in rep["skipped"].items()]
    lines += [f"# our {algorithm} run of {scenario_name}: {why}; no engine compared under {algorithm}"
              for algorithm, why in rep["failed"].items()]
    lines += [f"# {label}: the run failed: {why}" for label, why in rep.get("engine_failed", {}).items()]
    if not rep["columns"]:
        return lines + ["# no engine could run this scenario"]
    ref = next(iter(rep["references"].values()))
    variant = f", variant {rep['variant']}" if rep["variant"] else ""
    lines.append(f"# {scenario_name}{variant}: {ref.steps} steps of {ref.step_size} s, {len(ref.names)} "
                 "signals; largest |engine - our run of the same algorithm| per signal")
    return lines


def agreement_lines(rep: dict, markdown: bool) -> tuple[list[str], float]:
    """The table of differences per signal and a line per column with its largest relative
    difference; and the largest of those."""
    cols = rep["columns"]
    ref = next(iter(rep["references"].values()))
    labels = [c.label for c in cols]
    lines = []
    if markdown:
        lines.append("| signal | max(1, max\\|x\\|) | " + " | ".join(labels) + " |")
        lines.append("|---|---:|" + "---:|" * len(labels))
    for j, sig in enumerate(ref.names):
        scale = cols[0].agreement[j].scale
        vals = [f"{c.agreement[j].max_abs:.1e}" if c.agreement[j].compared else "n/a" for c in cols]
        if markdown:
            lines.append(f"| `{sig}` | {scale:.3g} | " + " | ".join(vals) + " |")
        else:
            lines.append(f"{sig:<28} {scale:9.3g}  " + "  ".join(f"{n}={v}" for n, v in zip(labels, vals)))
    worst = 0.0
    for c in cols:
        a = max(c.agreement, key=lambda x: x.max_abs / x.scale)
        rel = a.max_abs / a.scale
        worst = max(worst, rel)
        lines.append(f"# {c.label}: largest relative difference {rel:.2e} ({a.signal} at t = "
                     f"{a.at_time:.2f} s, |diff| = {a.max_abs:.2e})")
        if c.first_row_note:
            lines.append(f"#   {c.first_row_note}")
        lines += [f"#   {note}" for note in c.notes]
    return lines, worst


def criteria_lines(rep: dict, markdown: bool) -> tuple[list[str], bool]:
    """The scenario's criteria: our run of each algorithm and each engine's record of the
    plain archive (the columns with criteria); and whether any of those engines fails one."""
    judged = [c for c in rep["columns"] if c.criteria is not None]
    if not judged:
        return [], False
    lines = ["# the scenario's criteria: our run of each algorithm, and each engine's record of the "
             "plain archive (value, and FAIL where it does not pass)"]
    refs = rep["references"]
    heads = [f"ours {a}" for a in refs] + [c.label for c in judged]
    ours = {a: {c.name: c for c in r.criteria} for a, r in refs.items()}
    first = next(iter(refs.values())).criteria
    names = [c.name for c in first]

    def cell(cr) -> str:
        if getattr(cr, "na", ""):
            return "n/a"
        return _fmt_value(cr.value) + ("" if cr.passed else " FAIL")

    if markdown:
        lines.append("\n| criterion | limit | " + " | ".join(heads) + " |")
        lines.append("|---|---:|" + "---:|" * len(heads))
    for i, name in enumerate(names):
        cells = [cell(ours[a][name]) for a in refs] + [cell(c.criteria[i]) for c in judged]
        spec = first[i]
        if markdown:
            lines.append(f"| {name.replace('|', chr(92) + '|')} | {spec.op} {spec.limit:g} | "
                         + " | ".join(cells) + " |")
        else:
            lines.append(f"{name}  ({spec.op} {spec.limit:g}): " +
                         "  ".join(f"{h}={v}" for h, v in zip(heads, cells)))
    failed = False
    for c in judged:
        bad = [cr.name for cr in c.criteria if not cr.passed]
        na = sum(1 for cr in c.criteria if getattr(cr, "na", ""))
        failed = failed or bool(bad)
        lines.append(f"# {c.label}: {len(c.criteria) - len(bad) - na} of {len(c.criteria) - na} criteria "
                     f"{'that apply ' if na else ''}pass" + (f" ({na} n/a)" if na else "")
                     + (f"; failing: {'; '.join(bad)}" if bad else ""))
    return lines, failed
