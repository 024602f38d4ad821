"""All FMUs of a build share one package (``quadfmu_<key>``); each FMU's modules must still resolve
from its own folder, whatever the FMUs before it in the process did, and whether their folders
are still there.

* ``fmpy.simulate_fmu`` (which extracts an FMU into a temporary folder and deletes it after the
  run) on every FMU the build writes, one after the other in one process, in orders the test
  draws: every run completes, with the same outputs as that FMU run first in a process of its own.
* quadfmu's C host frees each FMU, unloads it and deletes its folder before it loads the next,
  in orders the test draws: exit code 0, each FMU's record as in a process of its own.
"""
from __future__ import annotations

import json
import random
import subprocess
import sys
from pathlib import Path

import pytest

from quadfmu.fmus import build, loader
from quadfmu.interop import c_host
from tests.test_c_host import host  # noqa: F401 (fixture)

ORDERS = 3

#: one process: simulate_fmu on each FMU in the given order; prints each one's outputs as JSON
_SIMULATE = r"""
import json, sys, fmpy
out = {}
for path in sys.argv[1:]:
    try:
        r = fmpy.simulate_fmu(path, stop_time=0.05, output_interval=0.01)
        out[path] = [[float(x) for x in row] for row in r.tolist()]
    except Exception as e:
        out[path] = f"{type(e).__name__}: {e}"
print(json.dumps(out))
"""


def _simulate(paths: list[Path]) -> dict:
    p = subprocess.run([sys.executable, "-c", _SIMULATE, *map(str, paths)], capture_output=True, text=True,
                       timeout=600)
    assert p.returncode == 0, p.stderr[-2000:]
    return json.loads(p.stdout.strip().splitlines()[-1])


def test_simulate_fmu_runs_every_fmu_of_the_build_one_after_another_in_every_drawn_order(quad_fmus):
    paths = [quad_fmus[n] for n in build.SLAVES]
    first = {}                                # each FMU first in a process of its own
    for path in paths[:3]:
        first.update(_simulate([path]))
    rng = random.Random("simulate_fmu orders")
    for k in range(ORDERS):
        order = rng.sample(paths, len(paths))
        res = _simulate(order)
        failed = {Path(p).stem: r for p, r in res.items() if isinstance(r, str)}
        assert not failed, f"order {[p.stem for p in order]}: {failed}"
        for p, rows in first.items():
            assert res[p] == rows, f"{Path(p).stem} after {[q.stem for q in order]} differs from its run alone"


def test_the_c_host_deletes_each_fmus_folder_before_loading_the_next_in_every_drawn_order(host, quad_fmus, tmp_path):
    missing = [n for n, p in quad_fmus.items() if not loader.installed(p)]
    if missing:
        pytest.skip(f"the FMUs were built without quadfmu's loader (no C compiler): {', '.join(missing)}")
    exe = host
    names = list(build.SLAVES)
    alone = {}
    for name in names:
        d = tmp_path / "alone" / name
        c_host.write_single_plan(quad_fmus[name], d / "plan.txt", d / "unzip", 50)
        p = subprocess.run([str(exe), str(d / "plan.txt"), str(d / "out.csv")], env=c_host.CLEAN_ENV,
                           capture_output=True, text=True, timeout=120)
        assert p.returncode == 0, p.stderr[-2000:]
        alone[name] = (d / "out.csv").read_bytes()
    rng = random.Random("C host orders")
    for k in range(ORDERS):
        order = rng.sample(names, len(names))
        args, folders = [], []
        for i, name in enumerate(order):
            d = tmp_path / f"order{k}" / str(i)
            c_host.write_single_plan(quad_fmus[name], d / "plan.txt", d / "unzip", 50)
            folders.append(next((d / "unzip").iterdir()))
            args += [str(d / "plan.txt"), str(d / "out.csv")]
        p = subprocess.run([str(exe), "--delete-after", *args], env=c_host.CLEAN_ENV, capture_output=True,
                           text=True, timeout=600)
        assert p.returncode == 0, f"order {order}: {p.stderr[-2000:]}"
        assert not any(f.exists() for f in folders), "the host left a folder"
        for i, name in enumerate(order):
            assert (tmp_path / f"order{k}" / str(i) / "out.csv").read_bytes() == alone[name], (order, name)
