"""Sweeps of the probe FMU on every engine: identical rows, the physics of the probe in
them, resume, a worker that dies, variants, the summary."""
from __future__ import annotations

import csv
import json
import math
import statistics
import sys
from pathlib import Path

import numpy as np
import pytest

from quadfmu.orchestrator import read_scenario
from quadfmu.orchestrator.sweep import prepare_sweep, run_sweep
from quadfmu.orchestrator.sweep.command import read_file_design
from quadfmu.orchestrator.sweep.design import merge_designs, parse_cli_design
from quadfmu.orchestrator.sweep.rows import RowFileError
from tests import fixture_fmus

SCENARIOS = Path(__file__).parent / "sweep_scenarios"

STOP = 1.0         # the probe scenario's stop time
MAX_ABS = 1000.0   # its [abort] bound on y


def prepare(scenario="probe.toml", file_design=True, **cli):
    sc = read_scenario(SCENARIOS / scenario)
    design = parse_cli_design(**cli)
    if file_design:
        design = merge_designs(read_file_design(sc), design)
    return prepare_sweep(sc, design, fixture_fmus.fmus(fixture_fmus.SWEEP))


def csv_lines(path: Path) -> tuple[list[str], dict[str, str]]:
    """The header and the data lines of runs.csv by run id; a run id on two lines fails."""
    lines = path.read_text().splitlines()
    ids = [ln.split(",", 1)[0] for ln in lines[1:]]
    assert len(ids) == len(set(ids)), f"{path}: a run id on more than one line"
    return lines[0].split(","), dict(zip(ids, lines[1:]))


def sweep(prep, out, **kw):
    kw.setdefault("progress", False)
    kw.setdefault("plots", False)
    return run_sweep(prep, out, **kw)


def read_parquet(path: Path) -> list[dict]:
    """The rows of a runs.parquet. pyarrow is a test dependency: without it this check
    fails, naming the install, rather than being left out."""
    try:
        import pyarrow.parquet as pq
    except ImportError as e:
        pytest.fail(f"pyarrow is a test dependency (pip install '.[test]'): {e}", pytrace=False)
    return pq.read_table(path).to_pylist()


# grid gain x offset x fail_at crossed with 3 draws of delay_s: 54 runs, completed,
# failed (the probe refuses to step at 0.45 s or 0.9 s) and diverged (|y| > 1000 from
# 0.41 s; with fail_at = 0.45 the refusal comes before the abort guard's next look, at
# step 64, and the run is still diverged at 0.41 s, where the guard stops a run)
MIXED = dict(grid=["probe.gain=[0.5, 1.5, 2500]", "probe.fail_at=[0.45, 0.9, 2]"])


def expected_verdict(row) -> tuple[str, bool]:
    gain, offset, fail_at = row["probe.gain"], row["probe.offset"], row["probe.fail_at"]
    if offset + gain * 0.41 > MAX_ABS:
        return "diverged", False
    if fail_at < STOP:
        return "failed", False
    y = offset + gain * STOP
    return "completed", y <= 2.0 and min(y, STOP) >= 0.5


def check_rows_against_the_probe(rows):
    for r in rows:
        status, passed = expected_verdict(r)
        assert (r["status"], r["passed"], r["executed"]) == (status, passed, True), r
        if status == "completed":
            y = r["probe.offset"] + r["probe.gain"] * STOP
            assert r["metric:final_y"] == pytest.approx(y, rel=1e-12)
            assert r["metric:final_yt[probe.y]"] == r["metric:final_y"]
            assert r["metric:final_yt[probe.t]"] == pytest.approx(STOP, rel=1e-12)
            assert r["criterion:final y <= 2"] == (y <= 2.0)
        elif status == "failed":
            assert "fmi2Discard" in r["message"] and f"at t={r['probe.fail_at']:.6g}s" in r["message"]
        else:    # at the first communication point where |y| > 1000
            k = next(k for k in range(101) if r["probe.offset"] + r["probe.gain"] * k * 0.01 > MAX_ABS)
            assert r["message"].startswith(f"diverged at t = {k * 0.01:.6g} s: probe.y = ")
            # the record ends at that point
            assert r["metric:final_y"] == pytest.approx(r["probe.offset"] + r["probe.gain"] * k * 0.01, rel=1e-12)
            refused = r["probe.fail_at"] < 0.64       # before the guard's look at step 64
            assert ("; then probe: doStep at t=0.45s returned fmi2Discard" in r["message"]) == refused


def test_serial_processes_and_a_local_dask_cluster_give_the_same_rows(tmp_path):
    pytest.importorskip("distributed")
    prep = prepare(**MIXED)
    assert len(prep.points) == 3 * 3 * 2 * 3
    serial = sweep(prep, tmp_path / "serial", workers=1)
    check_rows_against_the_probe(serial.rows)
    assert {r["status"] for r in serial.rows} == {"completed", "failed", "diverged"}
    procs = sweep(prep, tmp_path / "procs", workers=2)
    dask = sweep(prep, tmp_path / "dask", dask="local", workers=2)
    assert procs.engine == "2 worker processes" and dask.engine == "dask (local)"
    head, a = csv_lines(tmp_path / "serial" / "runs.csv")
    for other in ("procs", "dask"):
        h, b = csv_lines(tmp_path / other / "runs.csv")
        assert h == head and b == a          # the same rows, bit for bit, by run id
    assert dask.parquet is True
    table = read_parquet(tmp_path / "dask" / "runs.parquet")
    by_id = {r["run_id"]: r for r in serial.rows}
    assert len(table) == len(by_id)
    for r in table:
        for k, v in r.items():
            w = by_id[r["run_id"]][k]
            assert (v == w) or (isinstance(v, float) and math.isnan(v) and math.isnan(w)), k


def test_without_pyarrow_the_rows_are_in_runs_csv_and_no_parquet_is_written(tmp_path, monkeypatch):
    """pyarrow is not in the main install: a sweep then writes runs.csv alone and says so in
    its result (the command line prints "no runs.parquet: pyarrow is not installed")."""
    monkeypatch.setitem(sys.modules, "pyarrow", None)           # import pyarrow fails
    monkeypatch.setitem(sys.modules, "pyarrow.parquet", None)
    prep = prepare(file_design=False, grid=["probe.gain=[0.5, 1]"])
    res = sweep(prep, tmp_path / "out", workers=1)
    assert res.parquet is False and not (tmp_path / "out" / "runs.parquet").exists()
    _, lines = csv_lines(tmp_path / "out" / "runs.csv")
    assert sorted(lines) == sorted(p.run_id for p in prep.points)


def test_resume_runs_only_the_points_not_in_runs_csv(tmp_path):
    prep = prepare(**MIXED)
    full = sweep(prep, tmp_path / "full", workers=1)
    head, lines = csv_lines(tmp_path / "full" / "runs.csv")
    keep = sorted(lines)[::2]                       # every other row, in another order
    part = tmp_path / "part"
    part.mkdir()
    cut = lines[sorted(lines)[1]]
    (part / "runs.csv").write_text(",".join(head) + "\n" + "".join(lines[k] + "\n" for k in keep)
                                   + cut[:len(cut) // 2])      # a row cut short by a kill
    res = sweep(prep, part, workers=2, resume=True)
    assert res.skipped == len(keep) and res.ran == len(full.rows) - len(keep)
    assert csv_lines(part / "runs.csv") == (head, lines)
    again = sweep(prep, part, workers=1, resume=True)
    assert again.ran == 0 and len(again.rows) == len(full.rows)
    with pytest.raises(Exception, match="--resume continues"):
        sweep(prep, part, workers=1)
    other = prepare(grid=["probe.count=[1, 2]"])              # another layout
    with pytest.raises(RowFileError, match="not this sweep's"):
        sweep(other, part, workers=1, resume=True)


def _kill_design(tmp_path, gains):
    trace = tmp_path / "trace.txt"
    return prepare(file_design=False, grid=[f"probe.gain=[{gains}]", "probe.exit_code=[0, 7]",
                                            f"probe.trace_file='{trace}'"]), trace


def _check_kills(res, trace, n_gains):
    rows = res.rows
    assert len(rows) == 2 * n_gains
    for r in rows:
        if r["probe.exit_code"] == 0:
            assert (r["status"], r["executed"], r["passed"]) == ("completed", True, True)
            assert r["metric:final_y"] == pytest.approx(r["probe.gain"] * STOP, rel=1e-12)
        else:
            assert (r["status"], r["executed"], r["passed"]) == ("failed", False, False)
            assert "died, 2 times" in r["message"]
            assert math.isnan(r["metric:final_y"])
    assert res.not_executed == n_gains
    # one initialization per good run, two (the first try and the retry) per killing one
    assert len(trace.read_text().splitlines()) == n_gains + 2 * n_gains


def test_a_worker_process_that_dies_costs_only_its_run(tmp_path):
    prep, trace = _kill_design(tmp_path, "0.5, 1, 1.5")
    notes = []
    res = sweep(prep, tmp_path / "out", workers=2, note=notes.append)
    _check_kills(res, trace, 3)
    assert sum("exit code 7" in n for n in notes) == 6


def test_a_dask_worker_that_dies_costs_only_its_run(tmp_path):
    pytest.importorskip("distributed")
    prep, trace = _kill_design(tmp_path, "0.5")
    res = sweep(prep, tmp_path / "out", dask="local", workers=2, note=lambda m: None)
    _check_kills(res, trace, 1)


def test_resume_after_a_worker_died_gives_one_line_per_run_in_runs_csv(tmp_path):
    """A run whose worker process died twice is a row with executed = false; --resume runs
    it again, and its new row replaces the old one in the file itself (not only in the rows
    read back), as in runs.parquet."""
    spare = tmp_path / "spare"
    trace = tmp_path / "trace.txt"
    prep = prepare(file_design=False, grid=["probe.gain=[0.5, 1]", "probe.exit_code=[0, 7]",
                                            f"probe.spare_file='{spare}'", f"probe.trace_file='{trace}'"])
    out = tmp_path / "out"
    first = sweep(prep, out, workers=2, note=lambda m: None)
    assert first.not_executed == 2
    raw = (out / "runs.csv").read_text().splitlines()
    assert len(raw) == 1 + 4
    kept = [ln for ln in raw[1:] if ",true," in ln and "died" not in ln]
    assert len(kept) == 2
    spare.touch()                    # the crash is gone: the resumed runs complete
    again = sweep(prep, out, workers=2, resume=True)
    assert again.skipped == 2 and again.ran == 2 and again.not_executed == 0
    raw = (out / "runs.csv").read_text().splitlines()
    ids = [ln.split(",", 1)[0] for ln in raw[1:]]
    assert len(raw) == 1 + 4 and sorted(ids) == sorted(p.run_id for p in prep.points)
    assert raw[1:3] == kept          # the executed rows, as they were
    for r in again.rows:
        assert (r["status"], r["executed"]) == ("completed", True)
        assert r["metric:final_y"] == pytest.approx(r["probe.gain"] * STOP, rel=1e-12)
    fresh = sweep(prep, tmp_path / "fresh", workers=1)
    assert csv_lines(out / "runs.csv")[1] == csv_lines(tmp_path / "fresh" / "runs.csv")[1]
    assert again.parquet is True
    table = read_parquet(out / "runs.parquet")
    assert sorted(r["run_id"] for r in table) == sorted(ids)
    # a file with a run id on several lines (an older sweep's) is rewritten with its last one
    head, *data = raw
    dup = out / "dup"
    dup.mkdir()
    (dup / "runs.csv").write_text("\n".join([head, data[0], *data]) + "\n")
    res = sweep(prep, dup, workers=1, resume=True)
    assert res.ran == 0 and (dup / "runs.csv").read_text().splitlines() == [head, *data]


def test_the_rows_hold_the_designs_draws_and_the_runs_used_them(tmp_path):
    """The random axes' values in the rows are the design's draws (draw ``sample`` of each
    axis), and the probe ran with them: y(1) = offset + gain. The serial engine writes the
    rows in the design's order, the first grid axis slowest."""
    prep = prepare(file_design=False, grid=["probe.fail_at=[2, 3]"],
                   sample=["probe.gain=uniform(0.5, 1.5)", "probe.offset=normal(0, 0.1)"], samples=4, seed=9)
    draws = prep.design.draws()
    res = sweep(prep, tmp_path / "r", workers=1)
    assert [r["run_id"] for r in res.rows] == [p.run_id for p in prep.points]
    assert [(r["probe.fail_at"], r["sample"]) for r in res.rows] == [(f, i) for f in (2, 3) for i in range(4)]
    for r in res.rows:
        assert r["probe.gain"] == draws["probe.gain"][r["sample"]]
        assert r["probe.offset"] == draws["probe.offset"][r["sample"]]
        assert r["metric:final_y"] == pytest.approx(r["probe.offset"] + r["probe.gain"] * STOP, rel=1e-12)
    # the file holds the same values, bit for bit (repr)
    lines = (tmp_path / "r" / "runs.csv").read_text().splitlines()
    cols = lines[0].split(",")
    for ln, r in zip(lines[1:], res.rows):
        cells = dict(zip(cols, ln.split(",")))
        assert float(cells["probe.gain"]) == draws["probe.gain"][r["sample"]]


def test_variant_axis_and_the_design_over_the_variants_parameters(tmp_path):
    prep = prepare("probe-variants.toml", file_design=False, grid=["probe.gain=[0.5, 1]"])
    res = sweep(prep, tmp_path / "v", workers=1)
    assert len(res.rows) == 4
    for r in res.rows:
        offset = 1.0 if r["variant"] == "shifted" else 0.0   # the variant's offset, the design's gain
        y = offset + r["probe.gain"] * STOP
        assert r["metric:final_y"] == pytest.approx(y, rel=1e-12)
        plain_only = r["criterion:plain: final y <= 1.5"]
        assert plain_only is None if r["variant"] == "shifted" else plain_only == (y <= 1.5)
        assert r["passed"] == (y <= 2.0 and (r["variant"] == "shifted" or y <= 1.5))


def test_summary_of_a_grid_by_samples(tmp_path):
    prep = prepare(grid=["probe.gain=[0.5, 1.5, 2]"])   # probe.toml's [sweep], 3 x 2 grid, 3 draws
    res = sweep(prep, tmp_path / "s", workers=1, plots=True)
    s = json.loads((tmp_path / "s" / "summary.json").read_text())
    y = {r["run_id"]: r["probe.offset"] + r["probe.gain"] * STOP for r in res.rows}
    ok = {k: v <= 2.0 and min(v, STOP) >= 0.5 for k, v in y.items()}
    assert s["runs"] == 18 and s["passed"] == sum(ok.values()) == 15
    assert s["pass_rate"] == pytest.approx(15 / 18)
    c0, c1 = s["criteria"]
    assert c0["worst"]["value"] == pytest.approx(max(y.values()))
    assert c0["worst"]["parameters"]["probe.gain"] == 2 and c0["worst"]["parameters"]["probe.offset"] == 0.25
    assert c0["passed"] == sum(v <= 2.0 for v in y.values())
    assert c1["worst"]["value"] == pytest.approx(0.5)           # min(y, t) of gain 0.5, offset 0
    assert c1["worst"]["parameters"]["probe.offset"] == 0.0
    fy = next(m for m in s["metrics"] if m["column"] == "metric:final_y")
    for p, v in fy["percentiles"].items():
        assert v == pytest.approx(np.percentile(list(y.values()), float(p)), rel=1e-12)
    for f in ("map.png", "hist_probe.delay_s.png"):
        assert f in s["figures"] and (tmp_path / "s" / f).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    md = (tmp_path / "s" / "summary.md").read_text()
    assert "**Pass rate: 15/18 (83.3%)**" in md


def test_a_worker_reuses_its_fmu_instances_and_the_rows_do_not_change(tmp_path):
    """One Session per worker: the same unit objects run every point (fmi2Reset between
    runs), a unit that raised (fmi2Fatal) is replaced, and the rows equal those of fresh
    instances per run, bit for bit."""
    from quadfmu.orchestrator.sweep.point import WorkerContext, run_point
    prep = prepare(file_design=False, grid=["probe.gain=[0.5, 1.5, 2500]", "probe.raise_at=[0.3, 2]",
                                            "probe.fail_at=[0.5, 2]"])
    ctx = WorkerContext(prep.job)
    seen, rows = [], []
    for p in prep.points:
        rows.append(run_point(ctx, p))
        unit = ctx._sessions[None].units["probe"]
        seen.append((id(unit), p.value("probe.raise_at") < 1))
    ctx.close()
    assert len(ctx._sessions) == 0
    # a new instance only for the point after one whose probe raised
    for (prev, raised), (now, _) in zip(seen, seen[1:]):
        assert (now != prev) == raised
    assert {r["status"] for r in rows} == {"completed", "failed", "diverged"}
    fresh = sweep(prep, tmp_path / "fresh", workers=1, reuse=False)
    reused = sweep(prep, tmp_path / "reused", workers=1)
    assert csv_lines(tmp_path / "fresh" / "runs.csv") == csv_lines(tmp_path / "reused" / "runs.csv")
    assert {r["run_id"]: prep.layout.line(r) for r in rows} == \
        {r["run_id"]: prep.layout.line(r) for r in reused.rows}


def test_the_sweep_benchmark_runs_every_engine_on_the_same_rows(tmp_path):
    """quadfmu bench --sweep's engine (no timing is asserted: the figures are the benchmark's)."""
    pytest.importorskip("distributed")
    from quadfmu.orchestrator.sweep.bench import ENGINES, bench_sweep, format_bench
    res = bench_sweep(SCENARIOS / "probe.toml", fixture_fmus.fmus(fixture_fmus.SWEEP),
                      grid=["probe.gain=0.5:1.5:4"], rounds=3, out_dir=tmp_path, burn_s=0.05,
                      idle_s=0)
    assert res["same_rows"] is True
    assert set(res["engines"]) == {e[0] for e in ENGINES}
    # the figures are medians of the rounds' own wall times (three rounds, so that a median
    # differs from a mean or from one round's time)
    walls = {}
    for label, _, _ in ENGINES:
        e = res["engines"][label]
        assert len(e["wall_s_all"]) == 3 and all(w > 0 for w in e["wall_s_all"])
        walls[label] = statistics.median(e["wall_s_all"])
        assert e["runs_per_s"] == pytest.approx(4 / walls[label], rel=1e-12)
    assert res["processes_2_over_serial"] == pytest.approx(walls["serial"] / walls["processes_2"], rel=1e-12)
    assert res["dask_local_2_over_processes_2"] == pytest.approx(walls["processes_2"] / walls["dask_local_2"],
                                                                 rel=1e-12)
    assert 0 < res["cpu_burn"][0]["ratio"] <= 2.5
    assert res["reuse"]["runs_each"] == 3 * 4
    assert "reuse saving per run" in format_bench(res)


def test_workers_import_their_parents_package_after_an_fmu_put_its_models_on_the_path(tmp_path, monkeypatch):
    """A Python FMU host puts the FMU's resources/ first on sys.path, and a quadfmu FMU's
    resources/ hold its models as a partial package named quadfmu. Workers started from such
    a process (spawn copies sys.path) must still import the package their parent runs."""
    partial = tmp_path / "resources"
    (partial / "quadfmu").mkdir(parents=True)
    (partial / "quadfmu" / "__init__.py").write_text("# the models only, as inside an FMU\n")
    monkeypatch.syspath_prepend(str(partial))
    prep = prepare(grid=["probe.gain=[0.5, 1.5]"])
    serial = sweep(prep, tmp_path / "serial", workers=1)
    pool = sweep(prep, tmp_path / "pool", workers=2)
    assert all(r["status"] == "completed" for r in pool.rows), [r.get("message") for r in pool.rows]
    assert csv_lines(tmp_path / "pool" / "runs.csv") == csv_lines(tmp_path / "serial" / "runs.csv")
    assert len(serial.rows) == len(pool.rows) > 0


def test_a_short_sweep_soak_keeps_every_workers_memory_flat(tmp_path):
    """The suite's short version of ``python -m tests.soak --sweep`` (10,000 runs of a step
    response): 300 runs of the probe on 2 worker processes, each worker's resident memory
    read every 100 runs; each worker reuses its FMU instances (fmi2Reset), so none grows by
    20 MiB, and every run has one row."""
    from tests import soak
    r = soak.soak_sweep(300, 100, "processes", scenario=SCENARIOS / "probe.toml",
                        resolver=fixture_fmus.fmus(fixture_fmus.SWEEP), axis="probe.gain=uniform(0.5, 1.5)",
                        out_dir=tmp_path)
    assert r["rows_ok"] and r["statuses"] == {"completed": 300}
    assert [s["runs"] for s in r["samples"]] == [100, 200, 300]
    assert all(len(s["rss_mib"]) == 2 for s in r["samples"])       # both workers, every time
    assert len(r["growth_mib"]) == 2 and all(g < 20.0 for g in r["growth_mib"].values()), r["samples"]
    assert r["passed"]
