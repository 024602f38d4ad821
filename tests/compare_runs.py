"""Fly every shipped scenario, and compare the metrics.json files of two such sets of runs.

    python -m tests.compare_runs run OUT [--scenarios DIR]
    python -m tests.compare_runs compare BEFORE AFTER

run from the repository root. ``run`` flies each ``scenarios/*.toml`` with ``quadfmu run``
(plots off) into ``OUT/<name>/``. ``compare`` reads ``BEFORE/<name>/metrics.json`` and
``AFTER/<name>/metrics.json`` for every name in AFTER and reports every value that differs,
compared exactly (floats as the 17-digit numbers JSON holds; no tolerance), except the
wall-clock timings ``wall_s`` and ``total_s``; and every recorded signal of
``<name>/timeseries.csv`` (every column at every communication point, as the 17 significant
digits the file holds), where both runs wrote one. A change of the code that must leave
behaviour alone (a restructuring, an optimisation of the Python) is checked with

    git stash; python -m tests.compare_runs run /tmp/before; git stash pop
    python -m tests.compare_runs run /tmp/after
    python -m tests.compare_runs compare /tmp/before /tmp/after

Exit code 0 when every scenario's metrics are identical, 1 when one differs or is missing.
"""
from __future__ import annotations

import argparse
import json
import subprocess
import sys
from pathlib import Path
from typing import Any, Iterator

ROOT = Path(__file__).resolve().parent.parent
TIMINGS = frozenset({"wall_s", "total_s"})


def differences(before: Any, after: Any, where: str = "") -> Iterator[str]:
    """Every path at which two JSON documents differ, timings left out."""
    if isinstance(before, dict) and isinstance(after, dict):
        for key in list(before) + [k for k in after if k not in before]:
            if key in TIMINGS:
                continue
            if key not in before or key not in after:
                yield f"{where}.{key}: only in {'after' if key not in before else 'before'}"
            else:
                yield from differences(before[key], after[key], f"{where}.{key}")
    elif isinstance(before, list) and isinstance(after, list) and len(before) == len(after):
        for i, (b, a) in enumerate(zip(before, after)):
            yield from differences(b, a, f"{where}[{i}]")
    elif type(before) is not type(after) or before != after:
        yield f"{where}: {before!r} -> {after!r}"


def timeseries_differences(before: Path, after: Path, limit: int = 5) -> list[str]:
    """The columns of two timeseries.csv files that differ: a missing or added column, a
    different number of rows, or, per column, the first row whose text differs."""
    def read(path: Path) -> tuple[list[str], list[list[str]]]:
        lines = path.read_text().splitlines()
        return lines[0].split(","), [line.split(",") for line in lines[1:]]

    (names_b, rows_b), (names_a, rows_a) = read(before), read(after)
    out = [f"timeseries: column {n!r} only in {'before' if n in names_b else 'after'}"
           for n in names_b + names_a if (n in names_b) != (n in names_a)]
    if len(rows_b) != len(rows_a):
        out.append(f"timeseries: {len(rows_b)} rows -> {len(rows_a)}")
    col_a = {n: i for i, n in enumerate(names_a)}
    for j, name in enumerate(names_b):
        k = col_a.get(name)
        if k is None:
            continue
        for r, (b, a) in enumerate(zip(rows_b, rows_a)):
            if b[j] != a[k]:
                out.append(f"timeseries: {name} at row {r} (t = {b[0]}): {b[j]} -> {a[k]}")
                break
        if len(out) >= limit:
            break
    return out


def run_all(out: Path, scenarios: Path) -> int:
    failed = 0
    for path in sorted(scenarios.glob("*.toml")):
        r = subprocess.run([sys.executable, "-m", "quadfmu", "run", str(path), "--out", str(out / path.stem),
                            "--no-plots"], capture_output=True, text=True)
        verdict = {0: "passed", 1: "failed a criterion"}.get(r.returncode, f"exit code {r.returncode}")
        print(f"{path.stem:<28} {verdict}")
        if r.returncode not in (0, 1):
            failed += 1
            print("  " + (r.stderr.strip().splitlines() or ["(no message)"])[-1])
    return 1 if failed else 0


def compare(before: Path, after: Path) -> int:
    bad = 0
    names = sorted(p.parent.name for p in after.glob("*/metrics.json"))
    if not names:
        print(f"{after}: no <name>/metrics.json", file=sys.stderr)
        return 1
    for name in names:
        old = before / name / "metrics.json"
        if not old.is_file():
            print(f"{name:<28} missing in {before}")
            bad += 1
            continue
        diff = list(differences(json.loads(old.read_text()), json.loads((after / name / "metrics.json").read_text())))
        series = [before / name / "timeseries.csv", after / name / "timeseries.csv"]
        if all(f.is_file() for f in series):
            diff += timeseries_differences(*series)
        print(f"{name:<28} {'identical' if not diff else f'{len(diff)} differences'}")
        for line in diff[:20]:
            print("  " + line)
        bad += bool(diff)
    return 1 if bad else 0


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m tests.compare_runs", description=__doc__.split("\n\n")[0])
    sub = ap.add_subparsers(dest="command", required=True)
    r = sub.add_parser("run", help="fly every shipped scenario into OUT/<name>/")
    r.add_argument("out", type=Path)
    r.add_argument("--scenarios", type=Path, default=ROOT / "scenarios")
    c = sub.add_parser("compare", help="compare BEFORE/<name>/metrics.json with AFTER/<name>/metrics.json")
    c.add_argument("before", type=Path)
    c.add_argument("after", type=Path)
    args = ap.parse_args(argv)
    if args.command == "run":
        return run_all(args.out, args.scenarios)
    return compare(args.before, args.after)


if __name__ == "__main__":
    sys.exit(main())
