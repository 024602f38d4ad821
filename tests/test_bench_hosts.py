"""``quadfmu bench --hosts`` (app/bench_hosts.py): its events variant of a flight is the same flight,
and the command runs every host from the installed package (no timing is asserted: the figures
are the benchmark's)."""
from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from quadfmu import bench_hosts
from quadfmu.orchestrator import read_scenario, run_scenario
from quadfmu.orchestrator.reader import read_scenario_data

ROOT = Path(__file__).resolve().parent.parent
LEMNISCATE = ROOT / "scenarios" / "lemniscate.toml"


def _short(tmp_path: Path, stop: float) -> Path:
    """The lemniscate up to ``stop`` (take-off and the position controller taking over), without
    its metrics and everything that refers to them."""
    keys = [k for k in ("metrics", "criteria", "claims", "plots", "agree", "comparisons")
            if k in read_scenario_data(LEMNISCATE)]
    lines = [f"extends = {str(LEMNISCATE)!r}"] + [f"{k} = {{ remove = true }}" for k in keys]
    lines += ["", "[scenario]", 'name = "lemniscate-short"', f"stop_time = {stop!r}", ""]
    path = tmp_path / "lemniscate-short.toml"
    path.write_text("\n".join(lines))
    return path


def test_the_events_variant_flies_what_the_sequencer_flies(quad_classes, tmp_path):
    """The sequencer left out and its switches given as [[events]]: every signal both runs record
    is bit-identical (the controllers see the same mode and enable at every point; the
    lemniscate's sequencer has lead 1, so its switches at 4.5 and 6 s are events a step early)."""
    path = _short(tmp_path, 8.0)
    variant = bench_hosts.events_variant(path)
    assert not any(spec.fmu == bench_hosts.SEQUENCER for spec in variant.fmus.values())
    assert [e.time for e in variant.events] == [4.5 - 0.01, 6.0 - 0.01]
    a = run_scenario(path, resolver=quad_classes, in_process=True, plots=False)
    b = run_scenario(variant, resolver=quad_classes, in_process=True, plots=False)
    assert a.status == b.status == "completed"
    assert set(a.names) - set(b.names) == {"sequencer.mode", "sequencer.enable"}
    for name in b.names:
        assert np.array_equal(a.signal(name), b.signal(name)), name
    assert set(a.signal("sequencer.mode")) == {0.0, 1.0, 2.0}     # every switch within the flight


def test_a_scenario_without_a_sequencer_has_no_events_variant():
    with pytest.raises(ValueError, match="exactly one QuadSequencer"):
        bench_hosts.events_variant(ROOT / "scenarios" / "step-2-2-2.toml")


@pytest.mark.interop
def test_bench_hosts_runs_every_host_from_the_package(quad_fmus, tmp_path):
    """One round on a short flight: the C host (compiled from the source the package ships), fmpy,
    in-process and, where an OMSimulator binary is named by OMS_BIN or on PATH, OMSimulator."""
    path = _short(tmp_path, 7.0)
    env = {k: v for k, v in os.environ.items() if k != "QUADFMU_PURE"}
    p = subprocess.run([sys.executable, "-m", "quadfmu", "bench", str(path), "--hosts", "--repeat", "1",
                        "--json", str(tmp_path / "bench.json")], env=env, capture_output=True, text=True,
                       timeout=900)
    assert p.returncode == 0, p.stderr[-2000:]
    out = p.stdout
    for label in ("C host (env -i)", "fmpy (quadfmu's master)", "in-process", "C host / fmpy:",
                  "the sequencer adds", "where a step goes in the C host", "where a step goes in-process"):
        assert label in out, out
    oms = bench_hosts.oms_binary()
    assert ("OMSimulator (archive" in out) == (oms is not None), out
    import json
    res = json.loads((tmp_path / "bench.json").read_text())
    assert res["steps"] == res["c_host_steps"] == 700
    assert set(res["c_host_profile"]["fmus"]) == set(read_scenario(LEMNISCATE).fmus)
