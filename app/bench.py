"""``quadfmu bench``: the cost of running a scenario through FMI.

The same scenario is run, alternately, through the FMUs (fmpy -> FMI 2.0 C API
-> pythonfmu) and in-process (the same slave classes called directly from
Python, without the FMI binary, ctypes or fmpy). Each run's stepping loop is
timed (loading, initialization, metrics and plots are not). The figures are
medians over the repeats, measured in one invocation, so that both paths see
the same machine load:

* real-time factor = simulated seconds / wall seconds of the stepping loop;
* FMI / in-process = ratio of the median wall times.
"""
from __future__ import annotations

import argparse
import json
import statistics
from pathlib import Path

DEFAULT_SCENARIO = "lemniscate"


def measure(scenario_path: Path, repeat: int = 5) -> dict:
    from quadfmu.fmus import build
    from quadfmu.orchestrator import run_scenario

    fmus = build.ensure_built()
    classes = build.slave_classes()
    runs = {"fmi": [], "in_process": []}
    sim_s = None
    for _ in range(repeat):
        for kind in ("fmi", "in_process"):
            r = run_scenario(scenario_path, resolver=classes if kind == "in_process" else fmus,
                             in_process=(kind == "in_process"), plots=False)
            if r.status != "completed":
                raise RuntimeError(f"{kind} run of {scenario_path} {r.status}: {r.message}")
            runs[kind].append(r.wall_s)
            sim_s = r.sim_s - r.start_time
            steps = r.steps
    out = {"scenario": str(scenario_path), "repeat": repeat, "sim_s": sim_s, "steps": steps}
    for kind, walls in runs.items():
        med = statistics.median(walls)
        out[kind] = {"wall_s_median": med, "wall_s_all": walls, "real_time_factor": sim_s / med,
                     "us_per_step": 1e6 * med / steps}
    out["fmi_over_in_process"] = out["fmi"]["wall_s_median"] / out["in_process"]["wall_s_median"]
    return out


def configure(p: argparse.ArgumentParser) -> None:
    p.add_argument("scenario", nargs="?", default=DEFAULT_SCENARIO,
                   help="scenario file or name (default: lemniscate)")
    p.add_argument("--repeat", type=int, default=5, help="runs per path (default 5)")
    p.add_argument("--json", metavar="FILE", help="also write the figures to FILE as JSON")


def command(args: argparse.Namespace, scenarios=None) -> int:
    """``quadfmu bench``."""
    from quadfmu.orchestrator.command import UsageError, resolve_scenario_path
    if args.repeat < 1:
        raise UsageError(f"--repeat must be >= 1, got {args.repeat}")
    path = resolve_scenario_path(args.scenario, scenarios)
    res = measure(path, args.repeat)
    print(f"{path.name}: {res['sim_s']:.2f} s simulated, {res['steps']} steps, median of {args.repeat} runs each")
    print(f"  {'path':<12} {'wall [s]':>9} {'x real time':>12} {'us/step':>9}")
    for kind, label in (("fmi", "FMI (fmpy)"), ("in_process", "in-process")):
        r = res[kind]
        print(f"  {label:<12} {r['wall_s_median']:9.3f} {r['real_time_factor']:12.1f} {r['us_per_step']:9.1f}")
    print(f"  FMI / in-process: {res['fmi_over_in_process']:.2f}")
    if args.json:
        Path(args.json).write_text(json.dumps(res, indent=2) + "\n")
    return 0
