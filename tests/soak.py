"""Soak test of clean exits, run by hand (a short version runs in the suite).

    python -m tests.soak [--runs 100] [--scenario scenarios/bias-xz.toml] [--jobs 2]
                         [--fuzz 10000] [--c-host 0] [--fmucheck 0] [--standalone 0] [--tools DIR]
                         [--quadfmu CMD] [--json FILE]
    python -m tests.soak --sweep [--sweep-runs 10000] [--every 500] [--engine processes|dask]

From the repository root (``python tests/soak.py`` works too). ``--sweep`` runs the sweep
soak alone:

``--sweep``
    a sweep of ``--sweep-runs`` runs (default 10,000) of tests/sweep_scenarios/step-soak.toml
    (a 2 s step response; the vehicle's mass drawn uniformly within +-1 %) on 2 workers (a
    process pool, or a 2-worker Dask LocalCluster with ``--engine dask``), the resident memory
    (VmRSS) of each worker process read every ``--every`` runs. Passes when every run has a
    row, each run id once in runs.csv, and no worker grew by ``--max-growth-mib`` (20) or more
    from its sample at the first ``--every`` runs to its last.

Otherwise these parts, each left out with a count of 0:

``--runs N``
    runs ``quadfmu run SCENARIO`` N times (default: bias-xz, a scenario with variants that
    fails two criteria, so its true exit code is 1). Each run's exit code must be the one
    its own result implies (0 when metrics.json says passed, 1 when not; 2 only for bad
    input), never a signal (134 is SIGABRT, 139 SIGSEGV), and nothing on stderr may show
    heap corruption.
``--fuzz N``
    the compliance fuzz of ``quadfmu check`` at scale: N call sequences in all, split
    evenly over the FMUs, each in its own host process: no crash, no hang, no fmi2Fatal,
    and a clean exit of every host process.
``--c-host N``
    quadfmu's C host (quadfmu.interop.c_host, compiled with gcc) runs the split lemniscate's FMUs
    (lemniscate-split.toml, the position controller an FMU of its own) plus the three
    baselines, which follow that controller, for 15 s N times in a clean environment (``env -i PATH=/usr/bin:/bin``): exit 0.
``--fmucheck N``
    FMUComplianceChecker (``fmuCheck.linux64`` in ``--tools``, default $QUADFMU_TOOLS or ../shared/tools; not a
    project dependency) checks each FMU N times (``-h 0.01 -s 2``) in that clean
    environment: exit code 0 and no error or warning reported, every time.

``--standalone N``
    the standalone FMUs (``quadfmu build --standalone``) with every Python of the machine
    hidden (a mount namespace, see tests/hidden_python.py; root only) and ``PYTHON*``
    variables pointing at modules that raise: FMUComplianceChecker and fmusim (in
    ``--tools``) run each FMU N times (``-h 0.01 -s 2``; fmusim to 2 s), exit code 0 every
    time and no error or warning reported.

Prints one line per part and a summary; exits 0 when every part passed, 1 otherwise.
"""
from __future__ import annotations

import argparse
import json
import math
import os
import shutil
import subprocess
import sys
import tempfile
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
CORRUPTION = ("corrupted", "free():", "double free", "malloc():", "Segmentation fault", "Aborted")


def _quadfmu_command(given: str | None) -> list[str]:
    if given:
        return given.split()
    exe = Path(sys.executable).with_name("quadfmu")
    if exe.is_file():
        return [str(exe)]
    return [sys.executable, "-c", "import sys; from quadfmu.cli import main; sys.exit(main())"]


def soak_runs(n: int, scenario: Path, jobs: int, quadfmu: list[str]) -> dict:
    """n runs of ``quadfmu run scenario``; counts of each exit code and of wrong ones."""
    tmp = Path(tempfile.mkdtemp(prefix="quadfmu-soak-"))

    def one(i: int):
        out = tmp / f"run-{i}"
        p = subprocess.run(quadfmu + ["run", str(scenario), "--out", str(out), "--no-plots"],
                           capture_output=True, text=True, timeout=600)
        expected = None
        try:
            expected = 0 if json.loads((out / "metrics.json").read_text())["passed"] else 1
        except (OSError, ValueError, KeyError):
            pass
        bad_stderr = [l for l in p.stderr.splitlines() if any(c in l for c in CORRUPTION)]
        shutil.rmtree(out, ignore_errors=True)
        return p.returncode, expected, bad_stderr

    t0 = time.perf_counter()
    try:
        # one run first, so that the FMUs are built (and cached) before the parallel ones
        results = [one(0)]
        with ThreadPoolExecutor(max_workers=max(1, jobs)) as pool:
            results += list(pool.map(one, range(1, n)))
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    codes: dict[int, int] = {}
    wrong = []
    for i, (rc, expected, bad) in enumerate(results):
        codes[rc] = codes.get(rc, 0) + 1
        if rc != expected or rc < 0 or rc >= 128 or bad:
            wrong.append({"run": i, "exit_code": rc, "expected": expected, "stderr": bad[:3]})
    return {"part": "runs", "scenario": str(scenario), "runs": n, "exit_codes": codes, "wrong": wrong,
            "passed": not wrong and n > 0, "seconds": round(time.perf_counter() - t0, 1)}


def soak_fuzz(total: int, jobs: int) -> dict:
    """``total`` fuzzed call sequences over the built FMUs, per FMU ceil(total / #FMUs)."""
    from quadfmu.fmus import build
    from quadfmu.interop import compliance as check

    fmus = build.ensure_built()
    per = math.ceil(total / len(fmus))
    t0 = time.perf_counter()
    results = check.run_checks(fmus, ["fuzz"], fuzz_examples=per, jobs=jobs, timeout=3600)
    sequences = calls = 0
    failed = []
    for r in results:
        words = r.detail.split()
        # "N random call sequences (M calls) on fresh instances: ..."
        if r.status == "pass" and len(words) > 4 and words[0].isdigit():
            sequences += int(words[0])
            calls += int(words[4].lstrip("("))
        else:
            failed.append({"fmu": r.fmu, "status": r.status, "detail": r.detail[:500]})
    return {"part": "fuzz", "fmus": len(fmus), "examples_per_fmu": per, "sequences": sequences, "calls": calls,
            "failed": failed, "passed": not failed and sequences >= total,
            "seconds": round(time.perf_counter() - t0, 1)}


SPLIT = ROOT / "scenarios" / "lemniscate-split.toml"


def soak_c_host(n: int) -> dict:
    """n runs of the C host on the split lemniscate's FMUs plus the three baselines for 15 s."""
    from quadfmu.fmus import build
    from quadfmu.interop import c_host
    from quadfmu.orchestrator import read_scenario

    try:
        exe = c_host.compile_host(build.default_cache_dir() / "c-host")
    except c_host.HostUnavailable as e:
        return {"part": "c-host", "runs": 0, "passed": False, "skipped": str(e)}
    fmus = build.ensure_built()
    t0 = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="quadfmu-soak-c-") as tmp:
        tmp = Path(tmp)
        write_plan = c_host.write_plan
        followers = {k: fmus[k] for k in ("QuadPositionNested", "QuadPositionComponentwise",
                                          "QuadPositionComponentwiseRobust")}
        write_plan(SPLIT, fmus, "gauss-seidel", tmp / "plan.txt", tmp / "unzip",
                   n_steps=1500, followers=followers, follow="controller")
        codes: dict[int, int] = {}
        for _ in range(n):
            p = subprocess.run([str(exe), str(tmp / "plan.txt"), str(tmp / "out.csv")],
                               env={"PATH": "/usr/bin:/bin"}, capture_output=True, text=True, timeout=600)
            codes[p.returncode] = codes.get(p.returncode, 0) + 1
    flown = len(read_scenario(SPLIT).fmus) + len(followers)
    return {"part": "c-host", "runs": n, "fmus": flown, "exit_codes": codes,
            "passed": set(codes) <= {0} and n > 0, "seconds": round(time.perf_counter() - t0, 1)}


def soak_fmucheck(n: int, tools: Path) -> dict:
    """n runs of FMUComplianceChecker on each built FMU in a clean environment."""
    exe = tools / "fmuCheck.linux64"
    if not exe.is_file():
        return {"part": "fmucheck", "runs": 0, "passed": False, "skipped": f"{exe} not found"}
    from quadfmu.fmus import build

    fmus = build.ensure_built()
    t0 = time.perf_counter()
    per_fmu: dict[str, dict] = {}
    with tempfile.TemporaryDirectory(prefix="quadfmu-soak-fc-") as tmp:
        for name, path in fmus.items():
            codes: dict[int, int] = {}
            reports_clean = 0
            for _ in range(n):
                log = Path(tmp) / "log.txt"
                p = subprocess.run([str(exe), "-h", "0.01", "-s", "2", "-o", str(Path(tmp) / "out.csv"), "-e",
                                    str(log), str(path)], env={"PATH": "/usr/bin:/bin"}, capture_output=True,
                                   text=True, timeout=300)
                codes[p.returncode] = codes.get(p.returncode, 0) + 1
                text = log.read_text(errors="replace") if log.is_file() else ""
                reports_clean += "\t0 Warning(s)" in text and "\t0 Error(s)" in text
            per_fmu[name] = {"exit_codes": codes, "clean_reports": reports_clean}
    ok = all(set(v["exit_codes"]) == {0} and v["clean_reports"] == n for v in per_fmu.values())
    return {"part": "fmucheck", "runs": n, "fmus": per_fmu, "passed": ok and n > 0,
            "seconds": round(time.perf_counter() - t0, 1)}


def _rss_mib(pid: int) -> float | None:
    try:
        for line in Path(f"/proc/{pid}/status").read_text().splitlines():
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024.0
    except OSError:
        return None
    return None


def _worker_pids() -> list[int]:
    """This process's child processes that are sweep workers (multiprocessing's spawned
    processes: the pool's, a LocalCluster's), not its resource tracker."""
    me = os.getpid()
    pids = []
    for task in Path(f"/proc/{me}/task").iterdir():
        try:
            pids += [int(x) for x in (task / "children").read_text().split()]
        except OSError:
            continue
    out = []
    for pid in sorted(set(pids)):
        try:
            cmd = Path(f"/proc/{pid}/cmdline").read_bytes().replace(b"\0", b" ").decode(errors="replace")
        except OSError:
            continue
        if "spawn_main" in cmd and "resource_tracker" not in cmd:
            out.append(pid)
    return out


def soak_sweep(runs: int, every: int, engine: str = "processes", scenario: Path | None = None,
               resolver=None, axis: str = "plant.m=uniform(0.5445, 0.5555)", out_dir: Path | None = None,
               max_growth_mib: float = 20.0, worker_init=None) -> dict:
    """A sweep of ``runs`` runs on 2 workers, each worker's resident memory read every
    ``every`` runs; the growth of each from its first sample to its last."""
    from quadfmu.orchestrator import read_scenario
    from quadfmu.orchestrator.sweep import parse_cli_design, prepare_sweep, run_sweep

    if resolver is None:
        from quadfmu.fmus import build
        if build.use_compiled_models() == "compiled":
            worker_init = build.use_compiled_models
        resolver = build.ensure_built()
    scenario = scenario or HERE / "sweep_scenarios" / "step-soak.toml"
    prep = prepare_sweep(read_scenario(scenario), parse_cli_design(sample=[axis], samples=runs, seed=1), resolver)
    tmp = Path(tempfile.mkdtemp(prefix="quadfmu-soak-sweep-")) if out_dir is None else Path(out_dir)
    samples: list[dict] = []
    count = [0]
    t0 = time.perf_counter()

    def on_row(row: dict) -> None:
        count[0] += 1
        if count[0] % every == 0 or count[0] == runs:
            rss = {pid: _rss_mib(pid) for pid in _worker_pids()}
            samples.append({"runs": count[0], "s": round(time.perf_counter() - t0, 1),
                            "rss_mib": {str(k): round(v, 2) for k, v in rss.items() if v is not None}})
            print(f"sweep soak: {count[0]}/{runs} runs, {samples[-1]['s']} s, worker RSS [MiB]: "
                  + ", ".join(f"{v:.1f}" for v in samples[-1]["rss_mib"].values()), flush=True)

    try:
        res = run_sweep(prep, tmp / "out", workers=2, dask="local" if engine == "dask" else None, plots=False,
                        progress=False, note=lambda m: print(f"sweep soak: {m}", flush=True),
                        worker_init=worker_init, on_row=on_row)
        lines = (tmp / "out" / "runs.csv").read_text().splitlines()[1:]
        ids = [ln.split(",", 1)[0] for ln in lines]
        rows_ok = len(ids) == runs and len(set(ids)) == runs and res.not_executed == 0
        statuses: dict[str, int] = {}
        for r in res.rows:
            statuses[r["status"]] = statuses.get(r["status"], 0) + 1
    finally:
        if out_dir is None:
            shutil.rmtree(tmp, ignore_errors=True)
    first = samples[0]["rss_mib"] if samples else {}
    last = samples[-1]["rss_mib"] if samples else {}
    growth = {pid: round(last[pid] - first[pid], 2) for pid in first if pid in last}
    passed = rows_ok and len(growth) == 2 and all(g < max_growth_mib for g in growth.values())
    return {"part": "sweep", "engine": engine, "scenario": str(scenario), "runs": runs, "every": every,
            "rows_ok": rows_ok, "statuses": statuses, "samples": samples, "growth_mib": growth,
            "max_growth_mib": max_growth_mib, "wall_s": round(res.wall_s, 1), "passed": passed}


def soak_standalone(n: int, tools: Path) -> dict:
    """n runs of each checker on each standalone FMU with every Python of the machine hidden."""
    from quadfmu.fmus import build
    from tests import hidden_python

    why = hidden_python.available()
    checkers = [tools / "fmuCheck.linux64", tools / "fmusim"]
    missing = [str(c) for c in checkers if not c.is_file()]
    if why or missing:
        return {"part": "standalone", "runs": 0, "passed": False, "skipped": why or f"{missing} not found"}
    fmus = build.ensure_built(standalone=True)
    t0 = time.perf_counter()
    per: dict[str, dict] = {}
    with tempfile.TemporaryDirectory(prefix="quadfmu-soak-sa-") as tmp:
        tmp = Path(tmp)
        poison = tmp / "poison"
        for name in ("math.py", "encodings/__init__.py", "quadfmu/__init__.py", "site.py"):
            (poison / name).parent.mkdir(parents=True, exist_ok=True)
            (poison / name).write_text("raise ImportError('imported from the host environment')\n")
        for name, path in fmus.items():
            for tool in ("fmucheck", "fmusim"):
                codes: dict[int, int] = {}
                clean = 0
                for _ in range(n):
                    log = tmp / "log.txt"
                    log.unlink(missing_ok=True)
                    if tool == "fmucheck":
                        cmd = [checkers[0], "-h", "0.01", "-s", "2", "-o", tmp / "out.csv", "-e", log, path]
                    else:
                        cmd = [checkers[1], "--interface-type", "cs", "--stop-time", "2", "--output-interval",
                               "0.01", "--output-file", tmp / "out.csv", path]
                    p = hidden_python.run(cmd, poison=poison, timeout=300)
                    codes[p.returncode] = codes.get(p.returncode, 0) + 1
                    if tool == "fmucheck":
                        text = log.read_text(errors="replace") if log.is_file() else ""
                        clean += "\t0 Warning(s)" in text and "\t0 Error(s)" in text
                    else:
                        clean += p.returncode == 0 and not any(c in p.stderr for c in CORRUPTION)
                per[f"{name} {tool}"] = {"exit_codes": codes, "clean_reports": clean}
    ok = all(set(v["exit_codes"]) == {0} and v["clean_reports"] == n for v in per.values())
    return {"part": "standalone", "runs": n, "fmus": per, "passed": ok and n > 0,
            "seconds": round(time.perf_counter() - t0, 1)}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m tests.soak", description=__doc__.split("\n\n")[0])
    ap.add_argument("--runs", type=int, default=100, help="repeated quadfmu runs (default 100)")
    ap.add_argument("--scenario", type=Path, default=ROOT / "scenarios" / "bias-xz.toml")
    ap.add_argument("--fuzz", type=int, default=10000, help="fuzzed call sequences in all (default 10000)")
    ap.add_argument("--c-host", type=int, default=0, help="repeated C host runs of the split lemniscate's FMUs and the baselines (default 0)")
    ap.add_argument("--fmucheck", type=int, default=0,
                    help="repeated FMUComplianceChecker runs per FMU (default 0)")
    ap.add_argument("--standalone", type=int, default=0,
                    help="repeated fmuCheck and fmusim runs per standalone FMU with no Python visible (default 0)")
    ap.add_argument("--tools", type=Path, default=Path(os.environ.get("QUADFMU_TOOLS", ROOT.parent / "shared" / "tools")),
                    help="folder of fmuCheck.linux64 (default: %(default)s)")
    ap.add_argument("--jobs", type=int, default=2, help="processes in parallel (default 2)")
    ap.add_argument("--quadfmu", default=None, help="the quadfmu command to soak (default: this Python's)")
    ap.add_argument("--json", type=Path, default=None, help="also write the results to this file")
    ap.add_argument("--sweep", action="store_true", help="run the sweep soak alone (see above)")
    ap.add_argument("--sweep-runs", type=int, default=10000, help="--sweep: runs (default 10000)")
    ap.add_argument("--every", type=int, default=500, help="--sweep: runs between memory samples (default 500)")
    ap.add_argument("--engine", choices=("processes", "dask"), default="processes",
                    help="--sweep: 2 worker processes or a 2-worker Dask LocalCluster (default processes)")
    ap.add_argument("--max-growth-mib", type=float, default=20.0,
                    help="--sweep: the growth of a worker's memory that fails the soak (default 20)")
    args = ap.parse_args(argv)
    if args.sweep:
        if args.sweep_runs < 1 or args.every < 1:
            print("soak: --sweep-runs and --every must be >= 1", file=sys.stderr)
            return 2
        r = soak_sweep(args.sweep_runs, args.every, args.engine, max_growth_mib=args.max_growth_mib)
        print(f"sweep: {r['runs']} runs on 2 workers ({r['engine']}) in {r['wall_s']} s, statuses {r['statuses']}; "
              f"rows {'complete, each run once' if r['rows_ok'] else 'WRONG'}; worker memory growth after the "
              f"first {r['every']} runs [MiB]: {r['growth_mib']} (limit {r['max_growth_mib']})")
        print("soak: PASSED" if r["passed"] else "soak: FAILED")
        if args.json:
            args.json.write_text(json.dumps(r, indent=1))
        return 0 if r["passed"] else 1
    if min(args.runs, args.fuzz, args.c_host, args.fmucheck, args.standalone) < 0:
        print("soak: counts must be >= 0", file=sys.stderr)
        return 2
    if args.runs and not args.scenario.is_file():
        print(f"soak: {args.scenario}: scenario file not found", file=sys.stderr)
        return 2
    parts = []
    if args.runs:
        r = soak_runs(args.runs, args.scenario, args.jobs, _quadfmu_command(args.quadfmu))
        print(f"runs: {r['runs']} x quadfmu run {args.scenario.name}: exit codes {r['exit_codes']}, "
              f"{len(r['wrong'])} wrong ({r['seconds']} s)")
        for w in r["wrong"][:10]:
            print(f"  run {w['run']}: exit code {w['exit_code']}, expected {w['expected']} {w['stderr']}")
        parts.append(r)
    if args.fuzz:
        r = soak_fuzz(args.fuzz, args.jobs)
        print(f"fuzz: {r['sequences']} call sequences ({r['calls']} calls) over {r['fmus']} FMUs, "
              f"{len(r['failed'])} failed ({r['seconds']} s)")
        for f in r["failed"]:
            print(f"  {f['fmu']}: {f['status'].upper()} {f['detail']}")
        parts.append(r)
    if args.c_host:
        r = soak_c_host(args.c_host)
        print(f"c-host: {r['runs']} runs of {r.get('fmus')} FMUs in env -i: exit codes {r.get('exit_codes')} "
              f"({r.get('seconds', 0)} s){' ' + r['skipped'] if 'skipped' in r else ''}")
        parts.append(r)
    if args.fmucheck:
        r = soak_fmucheck(args.fmucheck, args.tools)
        if "skipped" in r:
            print(f"fmucheck: skipped: {r['skipped']}")
        else:
            summary = ", ".join(f"{k} {v['exit_codes']}" for k, v in r["fmus"].items())
            print(f"fmucheck: {r['runs']} runs per FMU in env -i, exit codes: {summary} ({r['seconds']} s)")
        parts.append(r)
    if args.standalone:
        r = soak_standalone(args.standalone, args.tools)
        if "skipped" in r:
            print(f"standalone: skipped: {r['skipped']}")
        else:
            bad = {k: v for k, v in r["fmus"].items() if set(v["exit_codes"]) != {0} or v["clean_reports"] != r["runs"]}
            print(f"standalone: {r['runs']} runs of fmuCheck and of fmusim per FMU with no Python visible, "
                  f"{len(r['fmus']) * r['runs']} runs in all, {sum(sum(v['exit_codes'].values()) - v['exit_codes'].get(0, 0) for v in r['fmus'].values())} "
                  f"non-zero exits, {len(bad)} FMU/checker pairs not clean ({r['seconds']} s)")
            for k, v in bad.items():
                print(f"  {k}: exit codes {v['exit_codes']}, clean reports {v['clean_reports']}")
        parts.append(r)
    ok = all(p["passed"] for p in parts)
    print("soak: PASSED" if ok else "soak: FAILED")
    if args.json:
        args.json.write_text(json.dumps(parts, indent=1))
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
