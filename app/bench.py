"""``quadfmu bench``: what a scenario costs, with compiled and with pure-Python models,
through the FMUs and in-process.

The same scenario is run through the FMUs (fmpy -> FMI 2.0 C API -> pythonfmu) and
in-process (the same slave classes called directly from Python, without the FMI binary,
ctypes or fmpy), each with the compiled models (:mod:`quadfmu.fmus.compile`) and with the
pure-Python ones. A process imports one build of the models only, so every run happens in
a fresh worker process (``python -m quadfmu.bench --worker``), and the workers of the two
builds alternate, round after round, so that both see the same machine load. Each run's
stepping loop is timed (loading, initialization, metrics and plots are not). The figures
are medians over the rounds, measured in one invocation:

* real-time factor = simulated seconds / wall seconds of the stepping loop;
* FMI / in-process = ratio of the median wall times, per build;
* compiled / pure speed-up = ratio of the median wall times, per path;
* the cost of one communication step split into the scenario's units (what the master's calls
  into each slave take: ports in and out, status checks, the model) and the master's own
  overhead (the rest of the loop), from one extra in-process run per build with a timer
  around every slave call (the timers cost a little; their total is reported as such);
  each unit's share is split again into its model's calls and the adapter's own work.

With RotorPy installed (``pip install rotorpy``; not a dependency of quadfmu), its
figure-eight (its own quadrotor, SE(3) controller and a 1:2 Lissajous trajectory) is timed
in the same invocation, as a point of comparison with a Python simulator of the same kind.

``quadfmu bench --sweep`` measures sweeps instead (quadfmu.orchestrator.sweep.bench), with
the FMUs as ``quadfmu build`` makes them: a design of ``--runs`` lemniscate runs (the
vehicle's mass over +-1 %), split into ``--rounds`` rounds, each round run in this
process, on 2 worker processes and on a 2-worker Dask LocalCluster, and once more in this
process alternately with kept and with fresh FMU instances; it reports the reuse saving
per run, runs per second with 1 and 2 workers, and the parallelism a pure CPU burn got on
the machine meanwhile.
"""
from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

DEFAULT_SCENARIO = "lemniscate"
BUILDS = ("compiled", "pure")
KINDS = ("fmi", "in_process")
#: the sweep benchmark's design axis: the vehicle's mass within +-1 % of the paper's 0.55 kg
SWEEP_AXIS = "plant.m=0.5445:0.5555:{n}"


# ----------------------------------------------------------------------------- worker
def _timed_class(cls: type, acc: dict) -> type:
    """A subclass of a slave class whose FMI calls (and, inside them, the model's calls)
    add their wall time to ``acc['unit']`` (and ``acc['model']``)."""
    clock = time.perf_counter

    class Timed(cls):  # type: ignore[misc, valid-type]
        def set_real(self, vrs, values):
            t0 = clock()
            try:
                return super().set_real(vrs, values)
            finally:
                acc["unit"] += clock() - t0

        def get_real(self, vrs):
            t0 = clock()
            try:
                return super().get_real(vrs)
            finally:
                acc["unit"] += clock() - t0

        def do_step(self, current_time, step_size):
            t0 = clock()
            try:
                return super().do_step(current_time, step_size)
            finally:
                acc["unit"] += clock() - t0

        def _bind_model(self, name=None):
            call = super()._bind_model(name)

            def timed_call(t, h):
                t0 = clock()
                try:
                    return call(t, h)
                finally:
                    acc["model"] += clock() - t0
            return timed_call

        def commit(self, h):
            t0 = clock()
            try:
                return super().commit(h)
            finally:
                acc["model"] += clock() - t0

    Timed.__name__ = cls.__name__
    Timed.__qualname__ = cls.__qualname__
    Timed.__module__ = cls.__module__
    return Timed


def _timer_cost(n: int = 200000) -> float:
    """Seconds that one timed call adds (two clock reads and the try/finally)."""
    clock = time.perf_counter
    acc = {"x": 0.0}
    t0 = clock()
    for _ in range(n):
        t1 = clock()
        try:
            pass
        finally:
            acc["x"] += clock() - t1
    return (clock() - t0) / n


def worker(scenario: Path, build_kind: str, split: bool) -> dict:
    """One FMI run and one in-process run of the scenario with one build of the models (this
    process must not have imported them yet), and with ``split`` an instrumented run."""
    from quadfmu.fmus import build, compile as _compile
    from quadfmu.orchestrator import run_scenario

    if build_kind == "pure":
        os.environ[_compile.PURE_ENV] = "1"
    fmus = build.ensure_built(pure=(build_kind == "pure"))
    models = build.use_compiled_models()
    classes = build.slave_classes()
    out: dict = {"models": models}
    for kind in KINDS:
        r = run_scenario(scenario, resolver=classes if kind == "in_process" else fmus,
                         in_process=(kind == "in_process"), plots=False)
        if r.status != "completed":
            raise RuntimeError(f"{kind} run of {scenario} with {models} models {r.status}: {r.message}")
        out[kind] = r.wall_s
        out["sim_s"] = r.sim_s - r.start_time
        out["steps"] = r.steps
    if split:
        out["split"] = instrumented_run(scenario, classes)
    return out


def instrumented_run(scenario: Path, classes: dict) -> dict:
    """An in-process run of the scenario with a timer around every call of the master into a
    slave and, inside it, around the model's calls: wall time, steps, the timers' own cost and
    each unit's unit and model seconds."""
    from quadfmu.orchestrator import read_scenario, run_scenario

    sc = read_scenario(scenario)
    accs: dict[str, dict] = {}
    timed = {}
    for inst, spec in sc.fmus.items():
        acc = accs.setdefault(inst, {"unit": 0.0, "model": 0.0})
        timed[inst] = _timed_class(classes[spec.fmu], acc)
    # one class per instance: resolve by instance through a scenario whose models are
    # renamed to the instance names
    import dataclasses
    renamed = dataclasses.replace(sc, fmus={i: dataclasses.replace(s, fmu=i) for i, s in sc.fmus.items()})
    r = run_scenario(renamed, resolver=timed, in_process=True, plots=False)
    if r.status != "completed":
        raise RuntimeError(f"instrumented run of {scenario}: {r.status}: {r.message}")
    calls = 5 * len(accs)           # timed calls per step: set, step, get, the model's two
    return {"wall_s": r.wall_s, "steps": r.steps, "timer_s": _timer_cost() * calls * r.steps,
            "units": {i: {"unit_s": a["unit"], "model_s": a["model"]} for i, a in accs.items()}}


def _worker_main(argv: list[str]) -> int:
    p = argparse.ArgumentParser(prog="python -m quadfmu.bench --worker")
    p.add_argument("--worker", action="store_true")
    p.add_argument("--scenario", type=Path, required=True)
    p.add_argument("--build", choices=BUILDS, required=True)
    p.add_argument("--split", action="store_true")
    p.add_argument("--out", type=Path, required=True)
    a = p.parse_args(argv)
    a.out.write_text(json.dumps(worker(a.scenario, a.build, a.split)))
    return 0


def _spawn(scenario: Path, build_kind: str, split: bool, out: Path) -> dict:
    env = dict(os.environ)
    env.pop("QUADFMU_PURE", None)
    cmd = [sys.executable, "-m", "quadfmu.bench", "--worker", "--scenario", str(scenario),
           "--build", build_kind, "--out", str(out)] + (["--split"] if split else [])
    p = subprocess.run(cmd, env=env, capture_output=True, text=True)
    if p.returncode != 0:
        last = (p.stderr.strip().splitlines() or ["no output"])[-1]
        raise RuntimeError(f"bench worker ({build_kind} models) failed: {last}")
    return json.loads(out.read_text())


# ----------------------------------------------------------------------------- RotorPy
def rotorpy_figure_eight(repeat: int, t_final: float = 20.0) -> dict | None:
    """Median wall time of RotorPy's minimal example flying a figure-eight (its Crazyflie
    vehicle model, SE(3) controller and the Lissajous trajectory with frequencies 1:2, at
    100 Hz, no wind, ``t_final`` seconds), or None when RotorPy is not installed."""
    try:
        import numpy as np
        from rotorpy.controllers.quadrotor_control import SE3Control
        from rotorpy.environments import Environment
        from rotorpy.trajectories.lissajous_traj import TwoDLissajous
        from rotorpy.vehicles.crazyflie_params import quad_params
        from rotorpy.vehicles.multirotor import Multirotor
    except Exception:
        return None
    walls, steps = [], None
    for _ in range(repeat):
        env = Environment(vehicle=Multirotor(quad_params), controller=SE3Control(quad_params),
                          trajectory=TwoDLissajous(A=1.0, B=1.0, a=1.0, b=2.0, height=1.0), sim_rate=100)
        env.vehicle.initial_state = {"x": np.array([1.0, 0.0, 1.0]), "v": np.zeros(3),
                                     "q": np.array([0.0, 0.0, 0.0, 1.0]), "w": np.zeros(3),
                                     "wind": np.zeros(3), "rotor_speeds": np.full(4, 1788.53)}
        t0 = time.perf_counter()
        res = env.run(t_final=t_final, use_mocap=False, terminate=False, plot=False, animate_bool=False,
                      verbose=False)
        walls.append(time.perf_counter() - t0)
        steps = len(res["time"])
    med = statistics.median(walls)
    return {"wall_s_median": med, "wall_s_all": walls, "sim_s": t_final, "steps": steps,
            "real_time_factor": t_final / med}


# ----------------------------------------------------------------------------- measure
def measure(scenario_path: Path, repeat: int = 5) -> dict:
    from quadfmu.fmus import build, compile as _compile

    build.ensure_built(pure=False)
    build.ensure_built(pure=True)
    folder, why = _compile.ensure_compiled()
    builds = BUILDS if folder is not None else ("pure",)
    runs: dict[str, dict[str, list[float]]] = {b: {k: [] for k in KINDS} for b in builds}
    splits: dict[str, dict] = {}
    models: dict[str, str] = {}
    sim_s = steps = None
    with tempfile.TemporaryDirectory(prefix="quadfmu_bench_") as tmp:
        for r in range(repeat):
            for b in builds:
                res = _spawn(scenario_path, b, r == 0, Path(tmp) / f"{b}-{r}.json")
                models[b] = res["models"]
                for k in KINDS:
                    runs[b][k].append(res[k])
                sim_s, steps = res["sim_s"], res["steps"]
                if "split" in res:
                    splits[b] = res["split"]
    out: dict = {"scenario": str(scenario_path), "repeat": repeat, "sim_s": sim_s, "steps": steps,
                 "models": models, "not_compiled": None if folder is not None else why}
    for b in builds:
        out[b] = {}
        for k in KINDS:
            med = statistics.median(runs[b][k])
            out[b][k] = {"wall_s_median": med, "wall_s_all": runs[b][k], "real_time_factor": sim_s / med,
                         "us_per_step": 1e6 * med / steps}
        out[b]["fmi_over_in_process"] = out[b]["fmi"]["wall_s_median"] / out[b]["in_process"]["wall_s_median"]
        out[b]["split"] = splits.get(b)
    if "compiled" in out:
        out["speedup"] = {k: out["pure"][k]["wall_s_median"] / out["compiled"][k]["wall_s_median"] for k in KINDS}
    out["rotorpy"] = rotorpy_figure_eight(min(repeat, 3), 10.0)
    return out


# ----------------------------------------------------------------------------- command
def configure(p: argparse.ArgumentParser) -> None:
    p.add_argument("scenario", nargs="?", default=DEFAULT_SCENARIO,
                   help="scenario file or name (default: lemniscate)")
    p.add_argument("--repeat", type=int, default=5, help="rounds: runs per path and build (default 5)")
    p.add_argument("--json", metavar="FILE", help="also write the figures to FILE as JSON")
    p.add_argument("--hosts", action="store_true",
                   help="fly the scenario through every host: quadfmu's C host, fmpy, in-process, "
                        "OMSimulator (if on PATH or named by OMS_BIN), rounds alternating; and what the "
                        "sequencer FMU adds to a step")
    p.add_argument("--standalone", action="store_true",
                   help="--hosts: also the C host and fmpy with the standalone FMUs")
    p.add_argument("--sweep", action="store_true",
                   help="benchmark sweeps: FMU reuse, runs per second with 1 and 2 workers and a "
                        "2-worker Dask LocalCluster")
    p.add_argument("--runs", type=int, default=100, help="--sweep: runs per engine (default 100)")
    p.add_argument("--rounds", type=int, default=4,
                   help="--sweep: rounds the runs are split into, engines alternating (default 4)")


_UNIT_ORDER = ("plant", "reference", "position", "attitude")


def _split_rows(split: dict, steps: int) -> list[tuple[str, float, float | None]]:
    """(part, us per step, of which model us per step) rows of an instrumented run."""
    units = split["units"]
    names = [u for u in _UNIT_ORDER if u in units] + sorted(u for u in units if u not in _UNIT_ORDER)
    n = split["steps"]
    rows = [(u, 1e6 * units[u]["unit_s"] / n, 1e6 * units[u]["model_s"] / n) for u in names]
    master = 1e6 * (split["wall_s"] - sum(units[u]["unit_s"] for u in names)) / n
    rows.append(("master", master, None))
    rows.append(("(timers)", 1e6 * split["timer_s"] / n, None))
    return rows


def command(args: argparse.Namespace, scenarios=None) -> int:
    """``quadfmu bench``."""
    from quadfmu.orchestrator.command import UsageError, resolve_scenario_path
    if args.repeat < 1:
        raise UsageError(f"--repeat must be >= 1, got {args.repeat}")
    path = resolve_scenario_path(args.scenario, scenarios)
    if args.hosts and args.sweep:
        raise UsageError("--hosts and --sweep are two benchmarks: give one")
    if args.standalone and not args.hosts:
        raise UsageError("--standalone belongs to --hosts")
    if args.hosts:
        from quadfmu import bench_hosts
        return bench_hosts.command(args, path)
    if args.sweep:
        return _sweep_command(args, path)
    res = measure(path, args.repeat)
    steps = res["steps"]
    builds = [b for b in BUILDS if b in res]
    print(f"{path.name}: {res['sim_s']:.2f} s simulated, {steps} steps, median of {args.repeat} runs each")
    if res["not_compiled"]:
        print(f"  no compiled models: {res['not_compiled']}")
    print(f"  {'models':<9} {'path':<12} {'wall [s]':>9} {'x real time':>12} {'us/step':>9}")
    for b in builds:
        for kind, label in (("fmi", "FMI (fmpy)"), ("in_process", "in-process")):
            r = res[b][kind]
            print(f"  {b:<9} {label:<12} {r['wall_s_median']:9.3f} {r['real_time_factor']:12.1f} "
                  f"{r['us_per_step']:9.1f}")
    for b in builds:
        print(f"  FMI / in-process, {b}: {res[b]['fmi_over_in_process']:.2f}")
    if "speedup" in res:
        print(f"  compiled / pure speed-up: in-process {res['speedup']['in_process']:.2f}x, "
              f"FMI {res['speedup']['fmi']:.2f}x")
    print("  cost of one step, in-process, instrumented run [us]: unit (model + adapter)")
    header = "  " + f"{'part':<10}" + "".join(f"{b:>26}" for b in builds)
    print(header)
    rows = {b: _split_rows(res[b]["split"], steps) for b in builds if res[b].get("split")}
    for i, (part, _, _) in enumerate(next(iter(rows.values()))):
        line = f"  {part:<10}"
        for b in builds:
            _, us, model = rows[b][i]
            cell = f"{us:.1f}" + (f" ({model:.1f} + {us - model:.1f})" if model is not None else "")
            line += f"{cell:>26}"
        print(line)
    rp = res["rotorpy"]
    if rp is None:
        print("  RotorPy: not installed (pip install rotorpy), no comparison")
    else:
        print(f"  RotorPy figure-eight: {rp['sim_s']:.2f} s simulated in {rp['wall_s_median']:.3f} s, "
              f"{rp['real_time_factor']:.1f} x real time")
    if args.json:
        Path(args.json).write_text(json.dumps(res, indent=2) + "\n")
    return 0


def _sweep_command(args: argparse.Namespace, path: Path) -> int:
    """``quadfmu bench --sweep``."""
    from quadfmu.fmus import build
    from quadfmu.orchestrator.command import UsageError
    from quadfmu.orchestrator.sweep.bench import bench_sweep, format_bench

    if args.rounds < 1 or args.runs < args.rounds or args.runs % args.rounds:
        raise UsageError(f"--runs ({args.runs}) must be a positive multiple of --rounds ({args.rounds})")
    # every engine on the build of the models this process runs (the compiled one when it could
    # take it; a fresh worker process takes it only when asked)
    models = build.use_compiled_models()
    res = bench_sweep(path, build.ensure_built(), grid=[SWEEP_AXIS.format(n=args.runs // args.rounds)],
                      rounds=args.rounds, progress=lambda m: print(m, file=sys.stderr, flush=True),
                      worker_init=build.use_compiled_models if models == "compiled" else None)
    res["models"] = models
    print(f"models: {res['models']}")
    print(format_bench(res))
    if args.json:
        Path(args.json).write_text(json.dumps(res, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    if "--worker" in sys.argv[1:]:
        sys.exit(_worker_main(sys.argv[1:]))
    sys.exit(2)
