"""`quadfmu sweep --dask tcp://127.0.0.1:PORT` on a cluster of separate processes, as its
users run one: a `dask scheduler` and two `dask worker` processes (no nanny, so that a
worker killed stays dead), all on the loopback address only.

The runs take tokens (the probe's ``tokens_dir``): the test hands out two, so that two runs
finish and both workers are then inside a run, waiting; it knows which run each worker
is doing from the probe's trace (one line "PID GAIN OFFSET" per initialization). Every
wait is bounded, and the processes are killed in a ``finally``."""
from __future__ import annotations

import contextlib
import csv
import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest

pytestmark = pytest.mark.slow

SCENARIOS = Path(__file__).parent / "sweep_scenarios"
PROBE = str(SCENARIOS / "probe.toml")
GAINS = "0.5, 0.75, 1, 1.25, 1.5, 1.75"
N = 6
#: the Dask settings the docs give a cluster of long CPU-bound tasks, as environment variables
QUIET_ENV = {"DASK_DISTRIBUTED__WORKER__PROFILE__ENABLED": "False",
             "DASK_DISTRIBUTED__ADMIN__TICK__INTERVAL": "1s",
             "DASK_DISTRIBUTED__ADMIN__SYSTEM_MONITOR__INTERVAL": "5s",
             "DASK_DISTRIBUTED__WORKER__MEMORY__MONITOR_INTERVAL": "1s"}


def _dask_exe() -> str:
    pytest.importorskip("distributed")
    exe = Path(sys.executable).with_name("dask")
    if not exe.is_file():
        pytest.skip(f"the dask command is not installed next to {sys.executable}")
    return str(exe)


def _free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _wait(what: str, ok, timeout: float, procs=()) -> None:
    t0 = time.monotonic()
    while time.monotonic() - t0 < timeout:
        if ok():
            return
        for p in procs:
            if p.poll() is not None:
                pytest.fail(f"{what}: a process ended early ({p.args[:3]}, exit code {p.returncode})")
        time.sleep(0.05)
    pytest.fail(f"{what}: not within {timeout} s")


class Cluster:
    """A scheduler and two workers on 127.0.0.1, as separate processes."""

    def __init__(self, tmp: Path):
        self.exe = _dask_exe()
        self.port = _free_port()
        self.address = f"tcp://127.0.0.1:{self.port}"
        self.env = {**os.environ, **QUIET_ENV}
        self.log = tmp / "dask-logs"
        self.log.mkdir(exist_ok=True)
        self.scheduler = None
        self.workers: list[subprocess.Popen] = []

    def _spawn(self, name: str, *args: str) -> subprocess.Popen:
        out = open(self.log / f"{name}.log", "w")
        return subprocess.Popen([self.exe, *args], stdout=out, stderr=subprocess.STDOUT, env=self.env,
                                cwd=str(self.log))

    def start(self) -> "Cluster":
        self.scheduler = self._spawn("scheduler", "scheduler", "--host", "127.0.0.1", "--port",
                                     str(self.port), "--no-dashboard",
                                     "--dashboard-address", "127.0.0.1:0")
        for i in (1, 2):
            self.workers.append(self._spawn(f"worker{i}", "worker", self.address, "--host", "127.0.0.1",
                                            "--nthreads", "1", "--no-nanny", "--no-dashboard",
                                            "--name", f"w{i}", "--death-timeout", "60"))
        from distributed import Client
        _wait("the scheduler listens", self._listening, 60, [self.scheduler])
        with Client(self.address, timeout="20s") as c:
            _wait("two workers join", lambda: len(c.scheduler_info()["workers"]) == 2, 60,
                  [self.scheduler, *self.workers])
            self.pids = {w["id"]: w for w in c.scheduler_info()["workers"].values()}
        return self

    def _listening(self) -> bool:
        with contextlib.suppress(OSError), socket.create_connection(("127.0.0.1", self.port), timeout=0.5):
            return True
        return False

    def stop(self) -> None:
        for p in [*self.workers, self.scheduler]:
            if p is not None and p.poll() is None:
                p.kill()
        for p in [*self.workers, self.scheduler]:
            if p is not None:
                with contextlib.suppress(subprocess.TimeoutExpired):
                    p.wait(10)


def _command(fmu_dir, out, tokens, trace, *engine):
    return [sys.executable, "-m", "quadfmu", "sweep", PROBE, "--fmu-dir", str(fmu_dir), "--out", str(out),
            "--no-plots", "--samples", "1", "--grid", f"probe.gain=[{GAINS}]", "--grid", "probe.offset=[0]",
            "--grid", f"probe.tokens_dir='{tokens}'", "--grid", f"probe.trace_file='{trace}'", *engine]


def _tokens(folder: Path, n: int, tag: str) -> None:
    folder.mkdir(exist_ok=True)
    for i in range(n):
        (folder / f"{tag}-{i:03d}").touch()


def _lines(path: Path) -> list[str]:
    return path.read_text().splitlines() if path.exists() else []


def _data_lines(csv_path: Path) -> list[str]:
    lines = csv_path.read_text().splitlines()
    return lines[1:]


def _serial(fmu_dir, tmp_path, tokens, trace) -> dict[str, str]:
    """The serial run's lines of runs.csv by run id (the same design, its own output)."""
    _tokens(tokens, N + 2, "serial")
    out = tmp_path / "serial"
    done = subprocess.run(_command(fmu_dir, out, tokens, trace, "--workers", "1"), capture_output=True,
                          text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    lines = _data_lines(out / "runs.csv")
    assert len(lines) == N
    trace.unlink()
    return {ln.split(",", 1)[0]: ln for ln in lines}


def _started(trace: Path, n: int):
    return lambda: len(_lines(trace)) >= n


def test_a_separate_scheduler_and_workers_give_the_serial_rows_and_a_killed_worker_costs_only_its_run(
        sweep_fmu_dir, tmp_path):
    tokens, trace = tmp_path / "tokens", tmp_path / "trace.txt"
    serial = _serial(sweep_fmu_dir, tmp_path, tokens, trace)
    for f in tokens.iterdir():
        f.unlink()
    cluster = Cluster(tmp_path)
    out = tmp_path / "dask"
    proc = None
    try:
        cluster.start()
        _tokens(tokens, 2, "a")
        proc = subprocess.Popen(_command(sweep_fmu_dir, out, tokens, trace, "--dask", cluster.address),
                                stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        # two runs finished, and two more started: each worker is inside a run, waiting
        _wait("two rows, then two more runs started", lambda: (out / "runs.csv").exists()
              and len(_data_lines(out / "runs.csv")) == 2 and len(_lines(trace)) >= 4, 90, [proc])
        assert len(_data_lines(out / "runs.csv")) == 2
        pid, gain, _ = _lines(trace)[3].split()
        victim = next(w for w in cluster.workers if w.pid == int(pid))
        victim.send_signal(signal.SIGKILL)
        victim.wait(10)
        _tokens(tokens, 2 * N, "b")
        _, err = proc.communicate(timeout=120)
    finally:
        if proc is not None and proc.poll() is None:
            proc.kill()
        cluster.stop()
    assert proc.returncode == 0, err
    lines = _data_lines(out / "runs.csv")
    ids = [ln.split(",", 1)[0] for ln in lines]
    assert len(lines) == N and len(set(ids)) == N            # none lost, none repeated
    assert {i: ln for i, ln in zip(ids, lines)} == serial    # bit for bit the serial rows
    # only the run the killed worker was doing ran again, on the other worker
    inits: dict[str, list[str]] = {}
    for ln in _lines(trace):
        p, g, _ = ln.split()
        inits.setdefault(g, []).append(p)
    assert len(inits) == N
    assert {g: len(p) for g, p in inits.items()} == {g: 1 + (g == gain) for g in inits}, (_lines(trace), pid, err)
    assert inits[gain][0] == pid and inits[gain][1] != pid


@pytest.mark.parametrize("resume_on", ["processes", "dask"])
def test_a_killed_scheduler_ends_the_sweep_with_one_line_and_resume_finishes_it(sweep_fmu_dir, tmp_path,
                                                                                resume_on):
    """--resume completes the sweep on the process pool, or on a new Dask cluster (a new
    scheduler and workers, as a user restarts them): the rows the sweep had are kept as they
    were, each run id is on one line, and the rows are the serial run's."""
    tokens, trace = tmp_path / "tokens", tmp_path / "trace.txt"
    serial = _serial(sweep_fmu_dir, tmp_path, tokens, trace)
    for f in tokens.iterdir():
        f.unlink()
    cluster = Cluster(tmp_path)
    out = tmp_path / "dask"
    proc = None
    try:
        cluster.start()
        _tokens(tokens, 2, "a")
        cmd = _command(sweep_fmu_dir, out, tokens, trace, "--dask", cluster.address)
        proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        _wait("two rows, then two more runs started", lambda: (out / "runs.csv").exists()
              and len(_data_lines(out / "runs.csv")) == 2 and len(_lines(trace)) >= 4, 90, [proc])
        before = _data_lines(out / "runs.csv")
        cluster.scheduler.send_signal(signal.SIGKILL)
        cluster.scheduler.wait(10)
        _, err = proc.communicate(timeout=90)
    finally:
        if proc is not None and proc.poll() is None:
            proc.kill()
        cluster.stop()
    assert proc.returncode == 1, err
    assert err.count("\n") == 1 and "lost the Dask scheduler" in err and "--resume" in err, err
    assert _data_lines(out / "runs.csv") == before
    _tokens(tokens, 2 * N, "b")
    base = cmd[:cmd.index("--dask")]
    if resume_on == "processes":
        done = subprocess.run(base + ["--workers", "2", "--resume"], capture_output=True, text=True, timeout=120)
    else:
        (tmp_path / "second").mkdir()
        again = Cluster(tmp_path / "second")
        try:
            again.start()
            done = subprocess.run(base + ["--dask", again.address, "--resume"], capture_output=True, text=True,
                                  timeout=120)
        finally:
            again.stop()
    assert done.returncode == 0, done.stderr
    assert f"{N} runs: {N} passed (100.0%)" in done.stdout and "; 2 resumed from runs.csv" in done.stdout, done.stdout
    lines = _data_lines(out / "runs.csv")
    ids = [ln.split(",", 1)[0] for ln in lines]
    assert len(lines) == N and len(set(ids)) == N
    assert lines[:2] == before                               # the rows it had, kept as they were
    assert dict(zip(ids, lines)) == serial
