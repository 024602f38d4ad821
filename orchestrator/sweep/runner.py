"""A whole sweep: check the design, run its points on an engine, write rows and summary.

``prepare_sweep`` does everything that can go wrong before a run starts: it resolves
every FMU of every variant in the design to its .fmu file and reads its model
description (as the orchestrator does for one run), checks the design against them
and builds the job the workers share.
``run_sweep`` then runs the points not yet in DIR/runs.csv and writes the summary.
"""
from __future__ import annotations

import dataclasses
import json
import os
import time
import uuid
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Mapping

from quadfmu.orchestrator import ScenarioSpec
from quadfmu.orchestrator.master import resolve_fmus

from . import engines
from .design import Design, DesignError, Point, check_design
from .point import SweepJob, file_digest, scenario_for_variant, with_fmu_paths
from .progress import Progress
from .rows import Layout, RowFile, RowFileError, parquet_available, write_parquet
from .summary import summarize

__all__ = ["PreparedSweep", "SweepResult", "prepare_sweep", "run_sweep", "default_workers",
           "OutputExists"]

Resolver = Callable[[str], Any] | Mapping[str, Any]


class OutputExists(Exception):
    """DIR/runs.csv exists and neither --resume nor --overwrite was given (exit code 2)."""


def default_workers() -> int:
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:       # pragma: no cover - not Linux
        return max(1, os.cpu_count() or 1)


@dataclass
class PreparedSweep:
    scenario: ScenarioSpec
    design: Design
    layout: Layout
    job: SweepJob
    points: list[Point]


def prepare_sweep(scenario: ScenarioSpec, design: Design, resolver: Resolver | None,
                  algorithm: str | None = None) -> PreparedSweep:
    """Resolve the FMUs, check the design against their model descriptions and build
    the job; raises ScenarioError or DesignError before anything runs."""
    if algorithm is not None and algorithm not in ("gauss-seidel", "jacobi"):
        raise DesignError("--algorithm", f"unknown algorithm {algorithm!r}")
    resolved: dict[str | None, dict[str, tuple[Any, Any]]] = {}

    def refs(variant: str | None) -> dict[str, tuple[Any, Any]]:
        """FMU key -> (.fmu path, model info) of a variant (None: the base system)."""
        if variant not in resolved:
            resolved[variant] = resolve_fmus(scenario, scenario.fmus_for_variant(variant), resolver,
                                             in_process=False)
        return resolved[variant]

    def fmu_path(variant: str | None, key: str) -> Path:
        return Path(refs(variant)[key][0]).resolve()

    def variables(variant: str | None, key: str):
        return refs(variant)[key][1].variables

    design = check_design(design, scenario, variables)
    va = design.axis("variant")
    variants = list(va.support()) if va is not None else [None]
    scenarios: dict[str | None, ScenarioSpec] = {}
    digests: dict[str, str] = {}
    for v in variants:
        flat = scenario_for_variant(scenario, v)
        keys = {k: str(fmu_path(v, k)) for k in flat.fmus}
        for p in keys.values():
            if p not in digests:
                digests[p] = file_digest(Path(p))
        scenarios[v] = with_fmu_paths(flat, keys)
    layout = Layout(scenario, design)
    job = SweepJob(job_id=uuid.uuid4().hex, scenarios=scenarios, fmus=digests, layout=layout,
                   algorithm=algorithm)
    return PreparedSweep(scenario, design, layout, job, design.points())


@dataclass
class SweepResult:
    out_dir: Path
    rows: list[dict]                 # the design's rows (resumed ones included), by run id
    ran: int                         # runs executed by this invocation
    skipped: int                     # points already in runs.csv (--resume)
    not_executed: int                # rows with executed = false among the design's rows
    interrupted: bool
    wall_s: float                    # the engine's start (a Dask cluster), the runs, its stop
    engine: str
    summary: dict | None = None
    start_s: float = 0.0             # connecting to Dask / starting the LocalCluster
    stop_s: float = 0.0              # closing the Dask client (and the LocalCluster)
    parquet: bool = False
    notes: list[str] = field(default_factory=list)

    @property
    def passed(self) -> int:
        return sum(1 for r in self.rows if r["passed"])


def run_sweep(prep: PreparedSweep, out_dir: Path, workers: int | None = None,
              dask: str | None = None, resume: bool = False, overwrite: bool = False,
              plots: bool = True, progress: bool = True, stream=None,
              note: Callable[[str], None] | None = None, reuse: bool = True,
              worker_init: Callable[[], Any] | None = None,
              on_row: Callable[[dict], Any] | None = None) -> SweepResult:
    """Run the points not yet in DIR/runs.csv and write DIR/runs.csv, runs.parquet
    (with pyarrow), design.json, summary.json, summary.md and the plots.

    ``worker_init`` (a picklable module-level function) is called by every worker, this
    process included, before it loads an FMU: an application's set-up of the process (such
    as which build of its models the FMUs it loads should import).
    ``reuse=False`` gives every run fresh FMU instances (loaded, instantiated and freed
    per run) instead of resetting a worker's instances: the benchmark's reference.
    ``on_row(row)`` is called in this process after each row is written (a monitor, such
    as the soak's sampling of the workers' memory).

    Raises KeyboardInterrupt on Ctrl-C, and engines.DaskLost when the Dask scheduler went
    away, after writing runs.parquet from the rows so far (the summary is not written:
    --resume writes it)."""
    out_dir = Path(out_dir)
    csv_path = out_dir / "runs.csv"
    if csv_path.exists() and not (resume or overwrite):
        raise OutputExists(f"{csv_path} exists: --resume continues that sweep, --overwrite "
                           "starts it again")
    workers = workers or default_workers()
    layout = prep.layout
    job = dataclasses.replace(prep.job, job_id=f"{prep.job.job_id}-{'reuse' if reuse else 'fresh'}",
                              options={**prep.job.options, "reuse": reuse, "worker_init": worker_init})
    # everything that can refuse (a Dask scheduler, runs.csv) before anything is written
    t_start = time.perf_counter()
    conn = engines.DaskConnection(dask, workers) if dask is not None else None
    start_s = time.perf_counter() - t_start
    try:
        out_dir.mkdir(parents=True, exist_ok=True)
        rowfile = RowFile(csv_path, layout, resume=resume and not overwrite)
    except BaseException:
        if conn is not None:
            conn.close()
        raise
    design_ids = {p.run_id for p in prep.points}
    done = {rid for rid, r in rowfile.rows.items() if r["executed"] and rid in design_ids}
    todo = [p for p in prep.points if p.run_id not in done]
    (out_dir / "design.json").write_text(json.dumps(
        {"scenario": prep.scenario.file, "design": prep.design.as_dict(),
         "columns": layout.names}, indent=2) + "\n", encoding="utf-8")
    bar = Progress(len(todo), stream=stream) if progress else None
    say = note or (bar.note if bar else print)
    ran = 0

    def sink(row: dict) -> None:
        nonlocal ran
        rowfile.write(row)
        ran += 1
        if bar:
            bar.update(bool(row["passed"]))
        if on_row is not None:
            on_row(row)

    engine = (f"dask ({dask})" if dask else "this process" if workers == 1 or len(todo) <= 1
              else f"{min(workers, len(todo))} worker processes")
    t0 = time.perf_counter()
    interrupted = False
    gone: engines.DaskLost | None = None
    try:
        if not todo:
            pass
        elif conn is not None:
            engines.run_dask(job, todo, sink, conn, note=say)
        elif workers == 1 or len(todo) == 1:
            engines.run_serial(job, todo, sink, note=say)
        else:
            engines.run_processes(job, todo, sink, workers, note=say)
    except KeyboardInterrupt:
        interrupted = True
    except engines.DaskLost as e:
        gone = e
    finally:
        if bar:
            bar.close()
        rowfile.close()
        t_stop = time.perf_counter()
        if conn is not None:
            conn.close()
        stop_s = time.perf_counter() - t_stop
    wall = time.perf_counter() - t0 + start_s
    rows = [r for rid, r in rowfile.rows.items() if rid in design_ids]
    parquet = write_parquet(out_dir / "runs.parquet", layout, sorted(rows, key=lambda r: r["run_id"]))
    if interrupted:
        raise KeyboardInterrupt
    if gone is not None:
        raise gone
    result = SweepResult(out_dir=out_dir, rows=rows, ran=ran, skipped=len(prep.points) - len(todo),
                         not_executed=sum(1 for r in rows if not r["executed"]),
                         interrupted=False, wall_s=wall, engine=engine, parquet=parquet,
                         start_s=start_s, stop_s=stop_s)
    info = {"engine": engine, "runs this time": ran, "wall s": round(wall, 3),
            "runs/s": round(ran / wall, 3) if wall > 0 and ran else None}
    if result.skipped:
        info["resumed rows"] = result.skipped
    result.summary = summarize(prep.scenario, prep.design, layout, rows, out_dir, plots=plots,
                               run_info=info)
    return result
