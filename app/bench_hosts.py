"""``quadfmu bench --hosts``: one flight in every host quadfmu's FMUs run in, in one invocation.

The scenario (default: the lemniscate) flies, with the compiled models, through

* the C host: quadfmu's FMI 2.0 host in C (:mod:`quadfmu.interop.c_host`), started with
  ``env -i PATH=/usr/bin:/bin`` as a non-Python tool starts: the FMUs' loader loads the
  Python the build recorded, pythonfmu runs the slaves in it;
* fmpy: quadfmu's own master through fmpy (ctypes, the FMI 2.0 C API, the loader, pythonfmu);
* in-process: the same slave classes called directly from Python (no FMI);
* OMSimulator, when an ``OMSimulator`` binary is on PATH or named by ``OMS_BIN``: the
  scenario's SSP archive (what ``quadfmu export-ssp`` writes), run to the stop time in the
  same clean environment from a scratch folder, with OMSimulator's default result file (MAT)
  and with a CSV result file (``--resultFile=result.csv``);
* with ``--standalone``, the C host and fmpy again with the standalone FMUs (``quadfmu
  build --standalone``): in the C host the loader starts the Python the FMUs carry.

Every round runs each host once, the order rotating from round to round, so that all see
the same machine; the figures are medians over the rounds and their ratios. The C host,
fmpy and in-process figures are the stepping loop's wall time (loading and initialization
left out); OMSimulator's is the whole process (start-up, the FMUs' initialization and the
result file included), and the stepping loop's cost is estimated from a second, short run
(the stop time at a tenth, default result file) in each round.

A round's fmpy and in-process figures are the medians of :data:`INNER` runs each in one
worker process, each flight next to its events variant (below), which goes first alternating. Each round also flies, through fmpy and in-process, the
same flight with the sequencer's switches as ``[[events]]`` of the master (the sequencer FMU left out, its targets' discrete
inputs set at the same times): the difference of the medians is what the sequencer adds to
a step. The first round also runs the C host with ``--profile`` (the time of each FMU's
set, doStep and get calls) and an instrumented in-process run (each unit's model and
adapter), which say where a step goes.
"""
from __future__ import annotations

import argparse
import json
import os
import re
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

SEQUENCER = "QuadSequencer"
#: the sequencer's channels: its outputs, each driving the input of that name of its targets
CHANNELS = ("mode", "enable")
OMS_ENV = "OMS_BIN"


# ----------------------------------------------------------------------------- the events variant
def events_variant(path: Path):
    """The scenario with its sequencer FMU replaced by ``[[events]]``: every input the
    sequencer drives (connections matched by name) starts at the sequencer's initial value and
    is set at each of its switches' times, ``lead`` steps early when the sequencer has a lead
    (controllers/sequence.py). Raises ValueError when the scenario has no
    sequencer or wires it otherwise."""
    from quadfmu.fmus import build
    from quadfmu.orchestrator.reader import parse_scenario, read_scenario_data

    data = read_scenario_data(path)
    fmus = data.get("fmus", {})
    seqs = [name for name, spec in fmus.items() if spec.get("fmu") == SEQUENCER]
    if len(seqs) != 1:
        raise ValueError(f"{path}: the events variant needs exactly one {SEQUENCER} instance, found {len(seqs)}")
    seq = seqs[0]
    classes = build.slave_classes()
    params = {n: start for port in classes[SEQUENCER].PARAMETERS for n, start, _ in port.variables}
    params.update(fmus[seq].get("parameters", {}))
    shift = int(params.get("lead", 0)) * float(data["scenario"]["step_size"])
    events: dict[float, dict[str, object]] = {}
    kept = []
    for conn in data.get("connections", []):
        if conn.get("from") != seq:
            kept.append(conn)
            continue
        if conn.get("match") != "name":
            raise ValueError(f"{path}: the events variant needs the sequencer's connections matched by name")
        target = conn["to"]
        inputs = {n for port in classes[fmus[target]["fmu"]].INPUTS for n in port.names}
        for channel in CHANNELS:
            if channel not in inputs:
                continue
            fmus[target].setdefault("parameters", {})[channel] = params[f"{channel}0"]
            for k in range(1, int(params[f"{channel}_count"]) + 1):
                events.setdefault(float(params[f"{channel}_t_{k}"]) - shift, {})[f"{target}.{channel}"] = params[f"{channel}_{k}"]
    del fmus[seq]
    data["connections"] = kept
    data["events"] = list(data.get("events", [])) + [{"time": t, "set": s} for t, s in sorted(events.items())]
    return parse_scenario(data, file=str(path))


# ----------------------------------------------------------------------------- worker
#: runs of each kind per worker (the worker reports their median)
INNER = 4


def worker(scenario: Path, fmus: dict[str, str], standalone: dict[str, str] | None, split: bool) -> dict:
    """fmpy and in-process runs of the scenario and of its events variant, compiled models (this
    process must not have imported the models yet), each kind :data:`INNER` times in turn, their
    medians; with ``split`` an instrumented in-process run."""
    from quadfmu import bench
    from quadfmu.fmus import build
    from quadfmu.orchestrator import run_scenario

    models = build.use_compiled_models()
    classes = build.slave_classes()
    variant = events_variant(scenario)
    out: dict = {"models": models}
    pairs = [(("fmpy", scenario, fmus, False), ("fmpy_events", variant, fmus, False)),
             (("in_process", scenario, classes, True), ("in_process_events", variant, classes, True))]
    walls: dict[str, list[float]] = {}
    for k in range(INNER):
        # each flight next to its events variant, which of the two goes first alternating
        runs = [run for pair in pairs for run in (pair if k % 2 == 0 else pair[::-1])]
        if standalone:
            runs.append(("fmpy_standalone", scenario, standalone, False))
        for key, sc, resolver, in_process in runs:
            r = run_scenario(sc, resolver=resolver, in_process=in_process, plots=False)
            if r.status != "completed":
                raise RuntimeError(f"{key} run of {scenario}: {r.status}: {r.message}")
            walls.setdefault(key, []).append(r.wall_s)
            if key == "fmpy":
                out["sim_s"], out["steps"] = r.sim_s - r.start_time, r.steps
            elif key.endswith("events"):
                out["steps_events"] = r.steps
    out.update({key: statistics.median(w) for key, w in walls.items()})
    if split:
        out["split"] = bench.instrumented_run(scenario, classes)
    return out


def _worker_main(argv: list[str]) -> int:
    p = argparse.ArgumentParser(prog="python -m quadfmu.bench_hosts --worker")
    p.add_argument("--worker", action="store_true")
    p.add_argument("--scenario", type=Path, required=True)
    p.add_argument("--fmus", required=True)
    p.add_argument("--standalone-fmus", default=None)
    p.add_argument("--split", action="store_true")
    p.add_argument("--out", type=Path, required=True)
    a = p.parse_args(argv)
    res = worker(a.scenario, json.loads(a.fmus), json.loads(a.standalone_fmus) if a.standalone_fmus else None,
                 a.split)
    a.out.write_text(json.dumps(res))
    return 0


def _spawn_worker(scenario: Path, fmus: dict, standalone: dict | None, split: bool, out: Path) -> dict:
    env = dict(os.environ)
    env.pop("QUADFMU_PURE", None)
    cmd = [sys.executable, "-m", "quadfmu.bench_hosts", "--worker", "--scenario", str(scenario),
           "--fmus", json.dumps({k: str(v) for k, v in fmus.items()}), "--out", str(out)]
    if standalone:
        cmd += ["--standalone-fmus", json.dumps({k: str(v) for k, v in standalone.items()})]
    if split:
        cmd.append("--split")
    p = subprocess.run(cmd, env=env, capture_output=True, text=True)
    if p.returncode != 0:
        last = (p.stderr.strip().splitlines() or ["no output"])[-1]
        raise RuntimeError(f"bench worker failed: {last}")
    return json.loads(out.read_text())


# ----------------------------------------------------------------------------- the C host
_STEPS = re.compile(r"^fmi_host: (\d+) steps in ([0-9.eE+-]+) s$", re.M)
_PROFILE = re.compile(r"^fmi_host: (\S+) set ([0-9.eE+-]+) doStep ([0-9.eE+-]+) get ([0-9.eE+-]+)$", re.M)


def _run_c_host(exe: Path, plan: Path, out: Path, profile: bool = False) -> dict:
    from quadfmu.interop import c_host
    p = subprocess.run([str(exe), "--profile" if profile else "--timing", str(plan), str(out)],
                       env=dict(c_host.CLEAN_ENV), capture_output=True, text=True, timeout=3600)
    m = _STEPS.search(p.stdout)
    if p.returncode != 0 or m is None:
        last = (p.stderr.strip().splitlines() or [f"exit code {p.returncode}"])[-1]
        raise RuntimeError(f"the C host failed (exit code {p.returncode}): {last}")
    res = {"steps": int(m.group(1)), "wall_s": float(m.group(2))}
    if profile:
        res["fmus"] = {name: {"set_s": float(a), "step_s": float(b), "get_s": float(c)}
                       for name, a, b, c in _PROFILE.findall(p.stdout)}
    return res


# ----------------------------------------------------------------------------- OMSimulator
def oms_binary() -> str | None:
    """The OMSimulator binary: ``$OMS_BIN`` if set, else ``OMSimulator`` on PATH (None: neither)."""
    named = os.environ.get(OMS_ENV)
    if named:
        return named if os.access(named, os.X_OK) else None
    return shutil.which("OMSimulator")


def _run_oms(exe: str, archive: Path, stop: float, work: Path, csv: bool) -> float:
    """Wall seconds of an OMSimulator process running the archive to ``stop`` from the scratch
    folder ``work``, with its default result file (``<model>_res.mat`` there) or a CSV one."""
    from quadfmu.interop import c_host
    if work.exists():
        shutil.rmtree(work)
    work.mkdir(parents=True)
    cmd = [exe, f"--stopTime={stop!r}"] + (["--resultFile=result.csv"] if csv else []) + [str(archive)]
    t0 = time.perf_counter()
    p = subprocess.run(cmd, env=dict(c_host.CLEAN_ENV, HOME=str(work)), capture_output=True, text=True,
                       timeout=7200, cwd=work)
    wall = time.perf_counter() - t0
    log = p.stdout + p.stderr
    errors = [line for line in log.splitlines() if line.startswith("error:")]
    results = [f for f in work.iterdir() if f.suffix == (".csv" if csv else ".mat") and f.stat().st_size]
    if p.returncode != 0 or errors or not results:
        raise RuntimeError(f"OMSimulator (exit code {p.returncode}): "
                           f"{(errors or log.strip().splitlines() or ['no output'])[0]}")
    if csv:
        last = results[0].read_text().rstrip().rsplit("\n", 1)[-1].split(",")[0]
        if float(last) < stop - 1e-9:
            raise RuntimeError(f"OMSimulator's result ends at t = {last} s, before {stop} s")
    return wall


# ----------------------------------------------------------------------------- measure
def measure(scenario: Path, repeat: int = 5, standalone: bool = False, progress=lambda m: None) -> dict:
    from quadfmu.fmus import build
    from quadfmu.interop import c_host, ssp
    from quadfmu.orchestrator import read_scenario

    sc = read_scenario(scenario)
    fmus = build.ensure_built()
    sa_fmus = build.ensure_built(standalone=True) if standalone else None
    exe = c_host.compile_host(build.default_cache_dir() / "c-host")
    oms = oms_binary()
    load = [os.getloadavg()[0]]
    hosts = ["c_host", "python"] + (["c_host_standalone"] if standalone else []) + (["oms"] if oms else [])
    walls: dict[str, list[float]] = {}
    out: dict = {"scenario": str(scenario), "repeat": repeat, "oms": oms, "standalone": standalone}
    with tempfile.TemporaryDirectory(prefix="quadfmu_bench_hosts_") as tmp:
        tmp = Path(tmp)
        plans = {"c_host": tmp / "plan.txt"}
        c_host.write_plan(scenario, fmus, sc.algorithm, plans["c_host"], tmp / "unzip")
        if standalone:
            plans["c_host_standalone"] = tmp / "plan-standalone.txt"
            c_host.write_plan(scenario, sa_fmus, sc.algorithm, plans["c_host_standalone"], tmp / "unzip-standalone")
        if oms:
            archive = ssp.export_ssp(sc, tmp / f"{sc.name}.ssp", fmus)
            stop = sc.stop_time
            short = sc.start_time + round((stop - sc.start_time) / sc.step_size / 10) * sc.step_size
            out["oms_stop"] = (stop, short)
        for r in range(repeat):
            order = hosts[r % len(hosts):] + hosts[:r % len(hosts)]
            progress(f"round {r + 1}/{repeat}: {', '.join(order)}")
            for host in order:
                if host in plans:
                    res = _run_c_host(exe, plans[host], tmp / "out.csv")
                    walls.setdefault(host, []).append(res["wall_s"])
                    out[f"{host}_steps"] = res["steps"]
                    if r == 0 and host == "c_host":
                        out["c_host_profile"] = _run_c_host(exe, plans[host], tmp / "out.csv", profile=True)
                elif host == "python":
                    res = _spawn_worker(scenario, fmus, sa_fmus, r == 0, tmp / f"worker-{r}.json")
                    for key, value in res.items():
                        if isinstance(value, float) and key != "sim_s":
                            walls.setdefault(key, []).append(value)
                    out.update({k: res[k] for k in ("sim_s", "steps", "steps_events", "models")})
                    if "split" in res:
                        out["split"] = res["split"]
                else:
                    walls.setdefault("oms", []).append(_run_oms(oms, archive, stop, tmp / "oms", False))
                    walls.setdefault("oms_csv", []).append(_run_oms(oms, archive, stop, tmp / "oms", True))
                    walls.setdefault("oms_short", []).append(_run_oms(oms, archive, short, tmp / "oms", False))
            load.append(os.getloadavg()[0])
    out["walls"] = walls
    out["median_s"] = {k: statistics.median(v) for k, v in walls.items()}
    out["load"] = load
    return out


# ----------------------------------------------------------------------------- report
_LABELS = {"c_host": "C host (env -i)", "c_host_standalone": "C host, standalone FMUs",
           "fmpy": "fmpy (quadfmu's master)", "fmpy_standalone": "fmpy, standalone FMUs",
           "in_process": "in-process", "oms": "OMSimulator (archive, MAT result)",
           "oms_csv": "OMSimulator, CSV result file"}


def report(res: dict) -> str:
    med, steps, sim = res["median_s"], res["steps"], res["sim_s"]
    lines = [f"{Path(res['scenario']).name}: {sim:.2f} s simulated, {steps} steps of {sim / steps * 1e3:g} ms; "
             f"{res['repeat']} rounds, hosts in turn; medians; models {res['models']}; load average "
             f"{res['load'][0]:.2f} at the start, {max(res['load']):.2f} at most",
             f"  {'host':<38} {'wall [s]':>9} {'x real time':>12} {'us/step':>9} {'/ in-process':>13}"]
    ip = med["in_process"]
    for key in ("c_host", "c_host_standalone", "fmpy", "fmpy_standalone", "in_process", "oms", "oms_csv"):
        if key not in med:
            continue
        n = res.get(f"{key}_steps", steps)
        lines.append(f"  {_LABELS[key]:<38} {med[key]:9.3f} {sim / med[key]:12.1f} {1e6 * med[key] / n:9.1f} "
                     f"{med[key] / ip:13.2f}")
    if "oms" in med:
        stop, short = res["oms_stop"]
        per = (med["oms"] - med["oms_short"]) / ((stop - short) / (sim / steps))
        lines.append(f"  {'OMSimulator, the stepping alone':<38} {'':9} {sim / steps / per:12.1f} {1e6 * per:9.1f}"
                     f"   (whole runs to {stop:g} s and to {short:g} s: {med['oms']:.3f} and "
                     f"{med['oms_short']:.3f} s)")
    lines.append(f"  C host / fmpy: {med['c_host'] / med['fmpy']:.2f}; FMI (fmpy) / in-process: "
                 f"{med['fmpy'] / ip:.2f}")
    for path in ("fmpy", "in_process"):
        extra = 1e6 * (med[path] - med[f"{path}_events"]) / steps
        lines.append(f"  the sequencer adds {extra:.1f} us per step {'through fmpy' if path == 'fmpy' else 'in-process'} "
                     f"({1e6 * med[path] / steps:.1f} against {1e6 * med[path + '_events'] / steps:.1f} with its "
                     f"switches as [[events]])")
    if not res["oms"]:
        lines.append(f"  OMSimulator: not run (none on PATH and {OMS_ENV} not set)")
    prof = res.get("c_host_profile")
    if prof:
        n = prof["steps"]
        lines.append(f"  where a step goes in the C host (--profile run, {1e6 * prof['wall_s'] / n:.1f} us per step) "
                     f"[us per step]:")
        lines.append(f"    {'FMU':<14} {'set':>7} {'doStep':>8} {'get':>7}")
        calls = 0.0
        for name, f in prof["fmus"].items():
            calls += f["set_s"] + f["step_s"] + f["get_s"]
            lines.append(f"    {name:<14} {1e6 * f['set_s'] / n:7.2f} {1e6 * f['step_s'] / n:8.2f} "
                         f"{1e6 * f['get_s'] / n:7.2f}")
        lines.append(f"    {'the host':<14} {1e6 * (prof['wall_s'] - calls) / n:7.2f} (the loop and the clock reads)")
    split = res.get("split")
    if split:
        from quadfmu.bench import _split_rows
        lines.append("  where a step goes in-process (instrumented run) [us per step]: unit (model + adapter)")
        for part, us, model in _split_rows(split, steps):
            lines.append(f"    {part:<14} {us:7.1f}" + (f" ({model:.1f} + {us - model:.1f})" if model is not None else ""))
    return "\n".join(lines)


def command(args: argparse.Namespace, path: Path) -> int:
    """``quadfmu bench --hosts``."""
    res = measure(path, args.repeat, args.standalone, progress=lambda m: print(m, file=sys.stderr, flush=True))
    print(report(res))
    if args.json:
        Path(args.json).write_text(json.dumps(res, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    if "--worker" in sys.argv[1:]:
        sys.exit(_worker_main(sys.argv[1:]))
    sys.exit(2)
