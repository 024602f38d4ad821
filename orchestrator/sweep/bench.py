"""The sweep benchmark: one design run on several engines, runs per second of each.

``bench_sweep`` runs the same design (e.g. 25 runs of a scenario) ``rounds`` times on each
engine, the engines taking turns within a round (in an order that rotates from round to
round) so that every engine sees the same machine load:

* ``serial``: this process, each FMU loaded once and reset with fmi2Reset between runs;
* ``processes_2``: a pool of 2 worker processes (reuse in each);
* ``dask_local_2``: a 2-worker Dask LocalCluster (when dask.distributed is installed).

Each engine's time is the wall time of the whole sweep (worker start-up and FMU loading
included: what a user waits for); its CPU time per run is the CPU time of this process and
of the processes it started and that ended (the workers, the cluster), over the sweep,
divided by the runs: what the engine spends on a run besides waiting for a core. A Dask
sweep's start and stop (connecting, starting and closing a LocalCluster) are also reported
alone, with the rate the runs had without them. The figures are medians over the rounds, and ratios of
medians: ``processes_2 / serial`` and ``dask_local_2 / processes_2`` of the runs per
second. Every engine must give the same rows (checked, reported as ``same_rows``).

The reuse saving is measured run by run, in this process: each round also runs every point
of the design twice, alternately with the worker's kept instances (fmi2Reset) and with
fresh ones (loaded, instantiated, freed), so that both see the same load; the saving per
run is the difference of the medians of the two, for the whole run and for the time
outside the stepping loop (loading, instantiation, initialization, freeing, metrics).

Once per invocation (with dask.distributed) it also measures what a 2-worker LocalCluster
costs while it runs nothing (:func:`dask_idle_cpu`): the CPU time its processes take in a few
seconds of idling, with the sweep's quiet settings (engines.DASK_QUIET) and with Dask's
defaults: the periodic work of every Dask process, which a run that waits for a core pays.

A machine whose cores are busy with other work cannot give 2 workers twice the rate of
one. So that the ratio can be read, each round also times a pure-Python CPU burn of the
same length on 1 process and on 2 processes (:func:`cpu_burn_ratio`): the parallelism the
machine offered in that round, whatever the sweep does.
"""
from __future__ import annotations

import multiprocessing
import os
import resource
import shutil
import statistics
import tempfile
import time
from pathlib import Path
from typing import Any, Callable, Mapping, Sequence

from quadfmu.orchestrator import read_scenario

from .design import parse_cli_design
from .engines import spawn_path
from .point import WorkerContext
from .runner import prepare_sweep, run_sweep

__all__ = ["bench_sweep", "format_bench", "cpu_burn_ratio", "dask_idle_cpu", "ENGINES"]

#: (label, workers, dask address or None)
ENGINES = (("serial", 1, None), ("processes_2", 2, None), ("dask_local_2", 2, "local"))


def _have_dask() -> bool:
    try:
        import distributed  # noqa: F401
    except ImportError:
        return False
    return True


def _cpu_s() -> float:
    """CPU seconds of this process and of its children that have ended (worker processes,
    a LocalCluster's nannies and their workers, once they have exited)."""
    me, kids = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
    return me.ru_utime + me.ru_stime + kids.ru_utime + kids.ru_stime


def _burn(n: int) -> int:
    s = 0
    for i in range(n):
        s += i * i
    return s


def cpu_burn_ratio(seconds: float = 1.0) -> dict[str, float]:
    """The rate of a pure-Python CPU burn on 2 spawned processes over its rate on 1: how
    much parallelism the machine offers now (2.0 on two idle cores). Both run in the same
    already started pool, so start-up is not counted."""
    t = time.perf_counter()
    _burn(200_000)
    n = max(10_000, int(200_000 * seconds / max(time.perf_counter() - t, 1e-6)))
    ctx = multiprocessing.get_context("spawn")
    with spawn_path():
        pool = ctx.Pool(2)
    with pool:
        pool.map(_burn, [1000, 1000])              # both workers up
        t = time.perf_counter()
        pool.map(_burn, [n], chunksize=1)
        one = time.perf_counter() - t
        t = time.perf_counter()
        pool.map(_burn, [n, n], chunksize=1)
        two = time.perf_counter() - t
    return {"one_s": one, "two_s": two, "ratio": 2.0 * one / two}


def _proc_cpu_s(pid: int) -> float:
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def _spawned_children() -> list[int]:
    """This process's children started by multiprocessing's spawn (a LocalCluster's workers),
    not its resource tracker."""
    me = os.getpid()
    kids: set[int] = set()
    for task in Path(f"/proc/{me}/task").iterdir():
        try:
            kids.update(int(x) for x in (task / "children").read_text().split())
        except OSError:
            continue
    out = []
    for pid in sorted(kids):
        try:
            cmd = Path(f"/proc/{pid}/cmdline").read_bytes()
        except OSError:
            continue
        if b"spawn_main" in cmd and b"resource_tracker" not in cmd:
            out.append(pid)
    return out


def dask_idle_cpu(seconds: float = 5.0, quiet: bool = True, settle_s: float = 1.0) -> dict[str, Any]:
    """The CPU a 2-worker LocalCluster takes while it runs nothing, in % of a core: this
    process (the client, the scheduler and the nannies) and each worker process, over
    ``seconds`` after ``settle_s`` (Linux: read from /proc)."""
    from .engines import DaskConnection
    conn = DaskConnection("local", 2, quiet=quiet)
    try:
        time.sleep(settle_s)
        pids = [os.getpid(), *_spawned_children()]
        c0 = {p: _proc_cpu_s(p) for p in pids}
        t0 = time.perf_counter()
        time.sleep(seconds)
        dt = time.perf_counter() - t0
        c1 = {p: _proc_cpu_s(p) for p in pids}
    finally:
        conn.close()
    pct = [100.0 * (c1[p] - c0[p]) / dt for p in pids]
    return {"quiet": quiet, "seconds": dt, "this_process_pct": pct[0], "workers_pct": pct[1:]}


def _reuse_pairs(prep, per_run: dict[str, list[float]], outside: dict[str, list[float]]) -> None:
    """Every point of the design run twice in this process, alternately on kept and on fresh
    FMU instances (which goes first alternates too): the time of each run, and of its part
    outside the stepping loop."""
    contexts = {"reuse": WorkerContext(prep.job, reuse=True), "fresh": WorkerContext(prep.job, reuse=False)}
    try:
        for i, p in enumerate(prep.points):
            for mode in (("reuse", "fresh") if i % 2 else ("fresh", "reuse")):
                ctx = contexts[mode]
                scenario = ctx.scenario_at(p)
                t = time.perf_counter()
                r = ctx.run(scenario, p.variant)
                wall = time.perf_counter() - t
                per_run[mode].append(wall)
                outside[mode].append(wall - r.wall_s)
    finally:
        for ctx in contexts.values():
            ctx.close()


def bench_sweep(scenario: str | Path, resolver: Callable[[str], Any] | Mapping[str, Any],
                grid: Sequence[str], sample: Sequence[str] = (), samples: int | None = None,
                tie: Sequence[str] = (), rounds: int = 4,
                engines: Sequence[tuple[str, int, str | None]] = ENGINES,
                out_dir: Path | None = None, progress: Callable[[str], None] | None = None,
                burn_s: float = 1.0, worker_init: Callable[[], Any] | None = None,
                idle_s: float = 5.0) -> dict[str, Any]:
    """Run the design ``rounds`` times on each engine and measure it (see the module
    docstring)."""
    sc = read_scenario(scenario)
    design = parse_cli_design(grid=grid, sample=sample, samples=samples, tie=tie)
    prep = prepare_sweep(sc, design, resolver)
    n = len(prep.points)
    tmp = Path(tempfile.mkdtemp(prefix="quadfmu-bench-sweep-")) if out_dir is None else Path(out_dir)
    out: dict[str, Any] = {"scenario": str(scenario), "runs_per_round": n, "rounds": rounds,
                           "design": prep.design.describe(), "engines": {}, "cpu_burn": []}
    walls: dict[str, list[float]] = {}
    cpus: dict[str, list[float]] = {}
    overheads: dict[str, list[float]] = {}
    rows_of: dict[str, dict] = {}
    per_run: dict[str, list[float]] = {"reuse": [], "fresh": []}
    outside: dict[str, list[float]] = {"reuse": [], "fresh": []}
    say = progress or (lambda m: None)
    try:
        for k in range(rounds):
            turn = list(engines[k % len(engines):]) + list(engines[:k % len(engines)])
            for label, workers, dask in turn:
                if dask is not None and not _have_dask():
                    out["engines"][label] = {"skipped": "dask.distributed is not installed"}
                    continue
                cpu0 = _cpu_s()
                res = run_sweep(prep, tmp / label, workers=workers, dask=dask, plots=False,
                                progress=False, note=lambda m: None, overwrite=True,
                                worker_init=worker_init)
                cpus.setdefault(label, []).append(_cpu_s() - cpu0)
                overheads.setdefault(label, []).append(res.start_s + res.stop_s)
                if res.not_executed or res.ran != n:
                    raise RuntimeError(f"{label}: {res.not_executed} of {n} runs not executed")
                walls.setdefault(label, []).append(res.wall_s)
                rows = {r["run_id"]: prep.layout.line(r) for r in res.rows}
                if label in rows_of and rows_of[label] != rows:
                    out["same_rows"] = False
                rows_of[label] = rows
                say(f"round {k + 1}/{rounds}: {label} {n} runs in {res.wall_s:.2f} s")
            _reuse_pairs(prep, per_run, outside)
            say(f"round {k + 1}/{rounds}: {n} runs with kept and {n} with fresh FMU instances, alternately")
            burn = cpu_burn_ratio(burn_s)
            out["cpu_burn"].append(burn)
            say(f"round {k + 1}/{rounds}: CPU burn, 2 processes / 1: {burn['ratio']:.2f}")
    finally:
        if out_dir is None:
            shutil.rmtree(tmp, ignore_errors=True)
    for label, w in walls.items():
        med = statistics.median(w)
        out["engines"][label] = {"wall_s_median": med, "wall_s_all": w, "runs_per_s": n / med,
                                 "cpu_s_per_run_median": statistics.median(cpus[label]) / n,
                                 "start_stop_s_median": statistics.median(overheads[label]),
                                 "runs_per_s_without_start_stop": n / statistics.median(
                                     [a - b for a, b in zip(w, overheads[label])])}
    labels = list(rows_of)
    if out.get("same_rows") is None:
        out["same_rows"] = all(rows_of[lab] == rows_of[labels[0]] for lab in labels[1:]) if labels else None
    rate = {k: v.get("runs_per_s") for k, v in out["engines"].items()}
    if rate.get("serial") and rate.get("processes_2"):
        out["processes_2_over_serial"] = rate["processes_2"] / rate["serial"]
    if rate.get("processes_2") and rate.get("dask_local_2"):
        out["dask_local_2_over_processes_2"] = rate["dask_local_2"] / rate["processes_2"]
        out["dask_local_2_without_start_stop_over_processes_2"] = (
            out["engines"]["dask_local_2"]["runs_per_s_without_start_stop"] / rate["processes_2"])
        out["dask_local_2_over_processes_2_cpu_per_run"] = (
            out["engines"]["dask_local_2"]["cpu_s_per_run_median"] / out["engines"]["processes_2"]["cpu_s_per_run_median"])
    if per_run["reuse"]:
        med = {m: statistics.median(v) for m, v in per_run.items()}
        med_out = {m: statistics.median(v) for m, v in outside.items()}
        out["reuse"] = {"runs_each": len(per_run["reuse"]), "run_s_median": med,
                        "outside_loop_s_median": med_out,
                        "saving_per_run_s": med["fresh"] - med["reuse"],
                        "saving_outside_loop_s": med_out["fresh"] - med_out["reuse"],
                        "saving_fraction": 1.0 - med["reuse"] / med["fresh"]}
    out["cpu_burn_ratio_median"] = statistics.median(b["ratio"] for b in out["cpu_burn"])
    if idle_s > 0 and _have_dask() and any(e[2] is not None for e in engines):
        out["dask_idle"] = [dask_idle_cpu(idle_s, quiet=q) for q in (True, False)]
        say("a 2-worker LocalCluster idling, with the sweep's settings and with Dask's defaults")
    return out


def format_bench(res: Mapping[str, Any]) -> str:
    lines = [f"{res['scenario']}: {res['rounds']} rounds of {res['runs_per_round']} runs per engine "
             f"({'; '.join(res['design'])}); medians over the rounds",
             f"  {'engine':<14} {'wall [s]':>9} {'runs/s':>8} {'CPU s/run':>10} {'start+stop [s]':>15} "
             f"{'runs/s without':>15}"]
    for label, e in res["engines"].items():
        if "skipped" in e:
            lines.append(f"  {label:<14} skipped: {e['skipped']}")
        else:
            lines.append(f"  {label:<14} {e['wall_s_median']:9.2f} {e['runs_per_s']:8.3f} "
                         f"{e['cpu_s_per_run_median']:10.3f} {e['start_stop_s_median']:15.2f} "
                         f"{e['runs_per_s_without_start_stop']:15.3f}")
    if "reuse" in res:
        r = res["reuse"]
        lines.append(f"  reuse, {r['runs_each']} runs each, alternately in this process: median run "
                     f"{r['run_s_median']['reuse']:.3f} s kept, {r['run_s_median']['fresh']:.3f} s fresh; "
                     f"outside the stepping loop {1e3 * r['outside_loop_s_median']['reuse']:.1f} ms kept, "
                     f"{1e3 * r['outside_loop_s_median']['fresh']:.1f} ms fresh")
        lines.append(f"  reuse saving per run: {1e3 * r['saving_per_run_s']:.1f} ms of the whole run "
                     f"({100 * r['saving_fraction']:.1f}%), {1e3 * r['saving_outside_loop_s']:.1f} ms "
                     "outside the stepping loop")
    if "processes_2_over_serial" in res:
        lines.append(f"  2 processes / serial: {res['processes_2_over_serial']:.2f}x")
    if "dask_local_2_over_processes_2" in res:
        lines.append(f"  2-worker LocalCluster / 2 processes: {res['dask_local_2_over_processes_2']:.2f} of the runs/s "
                     f"({res['dask_local_2_without_start_stop_over_processes_2']:.2f} without the cluster's start and "
                     f"stop); CPU s per run {res['dask_local_2_over_processes_2_cpu_per_run']:.2f}x the pool's")
    per_round = ", ".join(f"{b['ratio']:.2f}" for b in res["cpu_burn"])
    lines.append(f"  CPU burn on this machine meanwhile, 2 processes / 1: {res['cpu_burn_ratio_median']:.2f}x "
                 f"(per round: {per_round})")
    for idle in res.get("dask_idle", []):
        workers = ", ".join(f"{w:.1f}" for w in idle["workers_pct"])
        lines.append(f"  a 2-worker LocalCluster idling {idle['seconds']:.0f} s, "
                     f"{'the sweep' + chr(39) + 's quiet settings' if idle['quiet'] else 'Dask' + chr(39) + 's defaults'}: "
                     f"this process {idle['this_process_pct']:.1f} % of a core, each worker {workers} %")
    lines.append(f"  identical rows on every engine: {res['same_rows']}")
    return "\n".join(lines)
