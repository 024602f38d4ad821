"""The sweep benchmark: one design run on several engines, runs per second of each.

``bench_sweep`` runs the same design (e.g. 100 runs of a scenario) in this process,
on a pool of 2 worker processes and on a 2-worker Dask LocalCluster (when
dask.distributed is installed), one after the other in one invocation so that every
engine sees the same machine, and reports for each the wall time of the whole sweep
(worker start-up and FMU loading included: what a user waits for), runs per second,
and the ratios ``processes_2 / serial`` and ``dask_local_2 / processes_2`` of the
rates. It checks that every engine gave the same rows. ``format_bench`` prints it.
"""
from __future__ import annotations

import shutil
import tempfile
from pathlib import Path
from typing import Any, Callable, Mapping, Sequence

from quadfmu.orchestrator import load_scenario

from .design import parse_cli_design
from .runner import prepare_sweep, run_sweep

__all__ = ["bench_sweep", "format_bench", "ENGINES"]

#: (label, workers, dask address or None)
ENGINES = (("serial", 1, None), ("processes_2", 2, None), ("dask_local_2", 2, "local"))


def _have_dask() -> bool:
    try:
        import distributed  # noqa: F401
    except ImportError:
        return False
    return True


def bench_sweep(scenario: str | Path, resolver: Callable[[str], Any] | Mapping[str, Any],
                grid: Sequence[str], sample: Sequence[str] = (), samples: int | None = None,
                tie: Sequence[str] = (), engines: Sequence[tuple[str, int, str | None]] = ENGINES,
                out_dir: Path | None = None) -> dict[str, Any]:
    """Run the design on each engine and measure it (see the module docstring)."""
    sc = load_scenario(scenario)
    design = parse_cli_design(grid=grid, sample=sample, samples=samples, tie=tie)
    prep = prepare_sweep(sc, design, resolver)
    tmp = Path(tempfile.mkdtemp(prefix="quadfmu-bench-sweep-")) if out_dir is None else Path(out_dir)
    out: dict[str, Any] = {"scenario": str(scenario), "runs": len(prep.points),
                           "design": prep.design.describe(), "engines": {}}
    rows_of: dict[str, dict] = {}
    try:
        for label, workers, dask in engines:
            if dask is not None and not _have_dask():
                out["engines"][label] = {"skipped": "dask.distributed is not installed"}
                continue
            res = run_sweep(prep, tmp / label, workers=workers, dask=dask, plots=False,
                            progress=False, note=lambda m: None, overwrite=True)
            out["engines"][label] = {"workers": workers, "dask": dask, "wall_s": res.wall_s,
                                     "runs_per_s": res.ran / res.wall_s,
                                     "passed": res.passed, "not_executed": res.not_executed}
            rows_of[label] = {r["run_id"]: prep.layout.line(r) for r in res.rows}
    finally:
        if out_dir is None:
            shutil.rmtree(tmp, ignore_errors=True)
    labels = list(rows_of)
    out["same_rows"] = all(rows_of[l] == rows_of[labels[0]] for l in labels[1:]) if labels else None
    rate = {k: v.get("runs_per_s") for k, v in out["engines"].items()}
    if rate.get("serial") and rate.get("processes_2"):
        out["processes_2_over_serial"] = rate["processes_2"] / rate["serial"]
    if rate.get("processes_2") and rate.get("dask_local_2"):
        out["dask_local_2_over_processes_2"] = rate["dask_local_2"] / rate["processes_2"]
    return out


def format_bench(res: Mapping[str, Any]) -> str:
    lines = [f"{res['scenario']}: {res['runs']} runs ({'; '.join(res['design'])})",
             f"  {'engine':<14} {'wall [s]':>9} {'runs/s':>8}"]
    for label, e in res["engines"].items():
        if "skipped" in e:
            lines.append(f"  {label:<14} skipped: {e['skipped']}")
        else:
            lines.append(f"  {label:<14} {e['wall_s']:9.2f} {e['runs_per_s']:8.3f}")
    if "processes_2_over_serial" in res:
        lines.append(f"  2 processes / serial: {res['processes_2_over_serial']:.2f}x")
    if "dask_local_2_over_processes_2" in res:
        lines.append(f"  2-worker LocalCluster / 2 processes: {res['dask_local_2_over_processes_2']:.2f}")
    lines.append(f"  identical rows on every engine: {res['same_rows']}")
    return "\n".join(lines)
