"""The parent side of the checks: the two validators (fmpy validate, fmutool -check) in
this process, every other check in a worker process of its own, results in FMU-then-check
order."""
from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import tempfile
import time
import zipfile
from dataclasses import dataclass
from pathlib import Path
from typing import Iterable, Mapping, Sequence

from quadfmu.orchestrator.fmi2 import one_line

from .config import (ALL_CHECKS, CHECKS, DEFAULT_FUZZ_EXAMPLES, DEFAULT_STEPS, IN_PARENT,
                     WORKER_TIMEOUT_S)
from .stimuli import Stimulus, generic_stimulus

def _run_fmutool(fmu: str) -> tuple[str, str]:
    try:
        import fmu_manipulation_toolbox  # noqa: F401
    except ImportError:
        return "skip", ("fmu-manipulation-toolbox is not installed: pip install 'quadfmu[check]' "
                        "(or: pip install fmu-manipulation-toolbox)")
    code = ("import sys; from fmu_manipulation_toolbox.cli.fmutool import fmutool; "
            "sys.argv = ['fmutool'] + sys.argv[1:]; fmutool()")
    p = subprocess.run([sys.executable, "-c", code, "-input", fmu, "-check"], capture_output=True,
                       text=True, timeout=120)
    lines = [l for l in (p.stdout + p.stderr).splitlines() if l.strip()]
    errors = [l for l in lines if "ERROR" in l or "FATAL" in l or "CRITICAL" in l]
    if p.returncode != 0:
        return "fail", f"fmutool -check exited {p.returncode}: " + " | ".join(
            one_line(l, 300) for l in (errors or lines[-3:])[:5])
    if errors:
        return "fail", "fmutool -check logged: " + " | ".join(one_line(l, 300) for l in errors[:5])
    summary = [l.split("|", 1)[-1].strip() for l in lines if "compliant" in l or "semantic" in l]
    return "pass", "; ".join(summary) or "fmutool -check exited 0"




@dataclass
class CheckResult:
    fmu: str          # label: model name or file name
    path: str
    check: str
    status: str       # pass | fail | skip
    detail: str
    seconds: float = 0.0

    def as_dict(self) -> dict:
        return {"fmu": self.fmu, "path": self.path, "check": self.check, "status": self.status,
                "detail": self.detail, "seconds": round(self.seconds, 3)}


def _validate_fmpy(path: str) -> tuple[str, str]:
    from fmpy.validation import validate_fmu
    problems = validate_fmu(path)
    if problems:
        return "fail", f"fmpy validate: {len(problems)} problem(s): " + " | ".join(
            one_line(p, 300) for p in problems[:5])
    return "pass", "fmpy validate: no problems found"


def _worker_env() -> dict:
    env = dict(os.environ)
    env.setdefault("PYTHONFAULTHANDLER", "1")
    return env


def _run_worker(check: str, path: str, unzipdir: str, stim_file: str, opts_file: str,
                timeout: float) -> tuple[str, str]:
    cmd = [sys.executable, "-m", "quadfmu.interop.compliance.worker", check, path, unzipdir,
           stim_file, opts_file]
    last = ""
    try:
        p = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout, env=_worker_env())
        out, err, rc = p.stdout, p.stderr, p.returncode
    except subprocess.TimeoutExpired as e:
        out = e.stdout.decode() if isinstance(e.stdout, bytes) else (e.stdout or "")
        progress = [l[9:] for l in out.splitlines() if l.startswith("PROGRESS ")]
        return "fail", (f"the host process did not finish within {timeout:g} s (a hang)"
                        + (f"; last: {progress[-1]}" if progress else ""))
    result = None
    for line in out.splitlines():
        if line.startswith("PROGRESS "):
            last = line[9:]
        elif line.startswith("RESULT "):
            result = json.loads(line[7:])
    if result is not None and rc == 0:
        return result["status"], result["detail"]
    if rc < 0:
        try:
            name = signal.Signals(-rc).name
        except ValueError:
            name = f"signal {-rc}"
        how = f"the host process was killed by {name}"
    else:
        how = f"the host process exited with code {rc}"
    tail = " | ".join(one_line(l, 300) for l in err.strip().splitlines()[-4:])
    if result is not None:
        # the check itself finished: the crash is in the teardown at exit
        return "fail", (f"{how} at exit, after the check reported {result['status'].upper()} "
                        f"({one_line(result['detail'], 300)})" + (f"; stderr: {tail}" if tail else ""))
    return "fail", how + " without a result" + (f" during {last}" if last else "") + \
        (f"; stderr: {tail}" if tail else "")


def run_checks(fmus: Mapping[str, str | Path], checks: Sequence[str] = CHECKS,
               stimuli: Mapping[str, Stimulus] | None = None, n_steps: int = DEFAULT_STEPS,
               fuzz_examples: int = DEFAULT_FUZZ_EXAMPLES, jobs: int | None = None,
               timeout: float = WORKER_TIMEOUT_S, on_result=None) -> list[CheckResult]:
    """Run the checks on FMUs (label -> .fmu path); results in FMU-then-check order.

    ``stimuli`` maps a label to its stimulus; the others get :func:`generic_stimulus`.
    ``on_result`` is called with each result as it completes.
    """
    from concurrent.futures import ThreadPoolExecutor

    from fmpy import read_model_description

    unknown = [c for c in checks if c not in ALL_CHECKS]
    if unknown:
        raise ValueError(f"unknown check(s): {', '.join(unknown)} (known: {', '.join(ALL_CHECKS)})")
    stimuli = dict(stimuli or {})
    tmp = tempfile.TemporaryDirectory(prefix="quadfmu-check-")
    jobs = jobs or min(4, os.cpu_count() or 2)
    tasks: list[tuple[str, str, str, str, str, str]] = []
    results: dict[tuple[str, str], CheckResult] = {}
    opts_file = os.path.join(tmp.name, "options.json")
    Path(opts_file).write_text(json.dumps({"fuzz_examples": fuzz_examples}))
    try:
        for label, path in fmus.items():
            path = str(Path(path).resolve())
            stem = f"{len(tasks)}-{Path(path).stem}"
            stim_file = os.path.join(tmp.name, f"{stem}.json")
            unzipdir = os.path.join(tmp.name, stem)
            try:
                md = read_model_description(path, validate=False)
                with zipfile.ZipFile(path) as zf:
                    zf.extractall(unzipdir)
                stim = stimuli.get(label) or generic_stimulus(md, n_steps)
                Path(stim_file).write_text(json.dumps(stim.to_json()))
                source = stim.source
            except Exception as e:
                # the validators still say what is wrong; the runs cannot start
                for c in checks:
                    if c in IN_PARENT:
                        tasks.append((label, path, c, unzipdir, stim_file, ""))
                    else:
                        results[(label, c)] = CheckResult(
                            label, path, c, "fail", f"cannot read the model description: {one_line(e, 300)}")
                continue
            for c in checks:
                tasks.append((label, path, c, unzipdir, stim_file, source))

        def run_one(task) -> CheckResult:
            label, path, c, unzipdir, stim_file, source = task
            t = time.perf_counter()
            if c == "fmpy-validate":
                try:
                    status, detail = _validate_fmpy(path)
                except Exception as e:
                    status, detail = "fail", f"fmpy validate raised {type(e).__name__}: {one_line(e, 300)}"
            elif c == "fmutool-check":
                try:
                    status, detail = _run_fmutool(path)
                except subprocess.TimeoutExpired:
                    status, detail = "fail", "fmutool -check did not finish within 120 s"
            else:
                status, detail = _run_worker(c, path, unzipdir, stim_file, opts_file, timeout)
                detail = f"{detail} [stimulus: {source}]"
            res = CheckResult(label, path, c, status, detail, time.perf_counter() - t)
            if on_result is not None:
                on_result(res)
            return res

        with ThreadPoolExecutor(max_workers=jobs) as pool:
            for res in pool.map(run_one, tasks):
                results[(res.fmu, res.check)] = res
    finally:
        tmp.cleanup()
    return [results[(label, c)] for label in fmus for c in checks if (label, c) in results]


def format_results(results: Iterable[CheckResult]) -> str:
    results = list(results)
    if not results:
        return ""
    w1 = max(len(r.fmu) for r in results)
    w2 = max(len(r.check) for r in results)
    return "\n".join(f"{r.fmu:<{w1}}  {r.check:<{w2}}  {r.status.upper():<4}  {r.detail}" for r in results)
