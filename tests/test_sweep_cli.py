"""`quadfmu sweep` from the command line: exit codes, one-line errors before any run,
the install hint for --dask, Ctrl-C, and `quadfmu run` on a scenario with [sweep]."""
from __future__ import annotations

import csv
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from quadfmu.cli import main
from quadfmu.orchestrator.sweep import engines

SCENARIOS = Path(__file__).parent / "sweep_scenarios"

PROBE = str(SCENARIOS / "probe.toml")


@pytest.fixture
def fmu_dir(sweep_fmu_dir):
    return sweep_fmu_dir


def sweep(fmu_dir, tmp_path, *extra, scenario=PROBE):
    out = tmp_path / "out"
    return main(["sweep", scenario, "--fmu-dir", str(fmu_dir), "--out", str(out),
                 "--no-plots", *extra]), out


@pytest.mark.parametrize("extra, needle", [
    (["--grid", "plnt.gain=1:2:3"], "--grid plnt.gain=1:2:3: unknown FMU 'plnt'"),
    (["--grid", "probe.gian=1:2:3"], "--grid probe.gian=1:2:3: unknown parameter 'probe.gian' (did you mean 'gain'?)"),
    (["--grid", "probe.y=[1]"], "--grid probe.y=[1]: 'probe.y' is an output"),
    (["--grid", "probe.gain=1:2:0"], "--grid probe.gain=1:2:0: empty range: 0 points"),
    (["--sample", "probe.gain=normal(1, -0.1)"], "--sample probe.gain=normal(1, -0.1): normal(mu, sigma) needs sigma > 0"),
    (["--sample", "probe.gain=uniform(2)"], "uniform(lo, hi) takes 2 arguments, got 1"),
    (["--tie", "probe.fail_at=probe.nope"], "--tie probe.fail_at=probe.nope: the tie's source 'probe.nope' is not an axis"),
    (["--grid", "variant=[a]"], "--grid variant=[a]: the scenario has no [variants]"),
    (["--workers", "0"], "--workers: must be >= 1"),
])
def test_bad_input_is_one_line_exit_2_and_nothing_runs(fmu_dir, tmp_path, capsys, extra, needle):
    code, out = sweep(fmu_dir, tmp_path, *extra)
    err = capsys.readouterr().err
    assert code == 2
    assert err.count("\n") == 1 and needle in err and "Traceback" not in err
    assert not out.exists()


def test_a_bad_sweep_table_names_the_file_and_key(fmu_dir, tmp_path, capsys):
    bad = tmp_path / "bad.toml"
    bad.write_text(Path(PROBE).read_text().replace('"0.5:1.5:3"', '"0.5:1.5:0"'))
    code, out = sweep(fmu_dir, tmp_path, scenario=str(bad))
    err = capsys.readouterr().err
    assert code == 2 and err == f"{bad}: sweep.grid.probe.gain: empty range: 0 points\n"
    assert not out.exists()


def test_dask_without_dask_installed_gives_the_install_hint(fmu_dir, tmp_path, capsys, monkeypatch):
    monkeypatch.setitem(sys.modules, "distributed", None)     # import distributed fails
    code, out = sweep(fmu_dir, tmp_path, "--dask", "local")
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1 and "pip install 'quadfmu[sweep]'" in err
    assert not out.exists()


def test_an_unreachable_dask_scheduler_is_bad_input(fmu_dir, tmp_path, capsys, monkeypatch):
    pytest.importorskip("distributed")
    monkeypatch.setattr(engines, "DASK_CONNECT_TIMEOUT", "1s")
    code, out = sweep(fmu_dir, tmp_path, "--dask", "tcp://127.0.0.1:9")
    err = capsys.readouterr().err
    assert code == 2 and err.startswith("quadfmu sweep: --dask tcp://127.0.0.1:9: cannot reach")
    assert not out.exists()


def test_exit_codes_of_a_sweep(fmu_dir, tmp_path, capsys):
    code, out = sweep(fmu_dir, tmp_path, "--workers", "2", "--grid", "probe.gain=[0.5, 3]")
    printed = capsys.readouterr().out
    assert code == 0                                   # whatever the pass rate
    rows = list(csv.DictReader(open(out / "runs.csv")))
    assert len(rows) == 2 * 2 * 3 and {r["passed"] for r in rows} == {"true", "false"}
    assert "12 runs: 6 passed (50.0%)" in printed
    code, _ = sweep(fmu_dir, tmp_path, "--workers", "2")        # runs.csv is there: refused
    assert code == 2 and "--resume continues" in capsys.readouterr().err
    code, _ = sweep(fmu_dir, tmp_path, "--workers", "1", "--grid", "probe.gain=[0.5, 3]", "--resume")
    assert code == 0 and "12 resumed from runs.csv" in capsys.readouterr().out
    # a run that kills its worker twice could not be executed: exit code 1
    code, out2 = main(["sweep", PROBE, "--fmu-dir", str(fmu_dir), "--out", str(tmp_path / "k"),
                       "--no-plots", "--workers", "2", "--grid", "probe.exit_code=[0, 3]",
                       "--grid", "probe.offset=[0]"]), None
    assert code == 1 and "could not be executed" in capsys.readouterr().err


def test_run_accepts_a_scenario_with_a_sweep_table(fmu_dir, tmp_path):
    code = main(["run", PROBE, "--fmu-dir", str(fmu_dir), "--out", str(tmp_path / "r"),
                 "--no-plots"])
    assert code == 0


# ``python -m quadfmu`` as a terminal starts it, with Ctrl-C's default handler. A child inherits
# an ignored SIGINT from the process that starts it, and Python then keeps it ignored; the
# suite's process may have SIGINT ignored by the time this file runs.
AS_FROM_A_TERMINAL = [sys.executable, "-c",
                      "import runpy, signal, sys; signal.signal(signal.SIGINT, signal.default_int_handler); "
                      "sys.argv[0] = 'quadfmu'; runpy.run_module('quadfmu', run_name='__main__', alter_sys=True)"]


def _children(pid: int) -> list[int]:
    try:
        text = Path(f"/proc/{pid}/task/{pid}/children").read_text()
    except OSError:
        return []
    return [int(x) for x in text.split()]


def _alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state != "Z"


def _wait_for(what: str, ok, proc, timeout: float = 60.0) -> None:
    t0 = time.monotonic()
    while time.monotonic() - t0 < timeout:
        if ok():
            return
        if proc.poll() is not None:
            pytest.fail(f"{what}: the sweep ended early ({proc.returncode})")
        time.sleep(0.02)
    pytest.fail(f"{what}: not within {timeout} s")


def _count_lines(path: Path) -> int:
    return path.read_text().count("\n") if path.exists() else 0


@pytest.mark.parametrize("workers", ["2", "1"])
def test_ctrl_c_stops_cleanly_and_resume_finishes(fmu_dir, tmp_path, workers):
    # 12 runs (2 gains, 2 offsets, 3 draws); each run takes a token (a file of tokens/) at its
    # first step and waits for one while there is none. Two tokens: two runs finish, and every
    # worker is then inside a run, waiting (the probe's trace shows it started): Ctrl-C comes
    # when the sweep is known to be mid-way, however slow the machine.
    out, tokens, trace = tmp_path / "out", tmp_path / "tokens", tmp_path / "trace.txt"
    tokens.mkdir()
    for i in range(2):
        (tokens / f"a{i}").touch()
    cmd = [*AS_FROM_A_TERMINAL, "sweep", PROBE, "--fmu-dir",
           str(fmu_dir), "--out", str(out), "--no-plots", "--workers", workers,
           "--grid", "probe.gain=0.1:1:2", "--grid", f"probe.tokens_dir='{tokens}'",
           "--grid", f"probe.trace_file='{trace}'"]
    printed = tmp_path / "stdout.txt"
    with open(printed, "w") as stdout:
        proc = subprocess.Popen(cmd, stdout=stdout, stderr=subprocess.PIPE, text=True,
                                env={**os.environ, "PYTHONUNBUFFERED": "1"})
    try:
        busy = int(workers)
        _wait_for("two rows, then every worker in a run", lambda: _count_lines(out / "runs.csv") == 1 + 2
                  and _count_lines(trace) == 2 + busy, proc)
        children = _children(proc.pid)
        assert len(children) >= (2 if workers == "2" else 0)
        proc.send_signal(signal.SIGINT)
        if workers == "1":
            # this process lets the run in progress finish: once it said so, that run gets a token
            _wait_for("the note that it stops after the run", lambda: "stopping after the run in progress"
                      in printed.read_text(), proc)
            (tokens / "b0").touch()
        _, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 130, err
    assert "interrupted" in err and "Traceback" not in err
    text = (out / "runs.csv").read_text()
    assert text.endswith("\n")
    rows = list(csv.DictReader(text.splitlines()))
    assert len(rows) == (2 if workers == "2" else 3)        # the run in progress, with one worker
    time.sleep(0.5)
    assert not [pid for pid in children if _alive(pid)]       # the workers were stopped
    assert all(r["status"] == "completed" and r["executed"] == "true" for r in rows)
    for i in range(24):
        (tokens / f"c{i:02d}").touch()
    cmd[cmd.index("--workers") + 1] = "2"
    done = subprocess.run(cmd + ["--resume"], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    final = list(csv.DictReader((out / "runs.csv").read_text().splitlines()))
    assert len(final) == 12 and len({r["run_id"] for r in final}) == 12
    assert [r for r in final[:len(rows)]] == rows                  # the first rows kept as they were
