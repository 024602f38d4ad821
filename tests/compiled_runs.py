"""Runs every shipped scenario (every variant) in-process and saves what was recorded
(every scenario whose FMUs are all quadfmu's models: the counterpart scenarios fly native FMUs,
which have no in-process form; tests/test_counterpart_flights.py flies them):

    python -m tests.compiled_runs OUT.npz

The models are those ``quadfmu run --in-process`` would use in this process: the compiled
ones when they can be had, the pure-Python ones with ``QUADFMU_PURE=1``. The archive holds,
per run, the signal names, the time and the values, the run's status, and which models ran
(``models``). tests/test_compiled_models.py compares two such archives.
"""
from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
SCENARIOS = ROOT / "scenarios"


def main(out: str) -> int:
    from quadfmu import cli
    from quadfmu.fmus import compile as _compile
    from quadfmu.orchestrator import run_scenario

    classes = cli.slave_classes()
    data: dict[str, np.ndarray] = {"models": np.array(_compile.models_in_use())}
    from quadfmu.interop.counterparts import COUNTERPARTS
    from quadfmu.orchestrator import read_scenario

    for path in sorted(SCENARIOS.glob("*.toml")):
        if any(f.fmu in COUNTERPARTS for f in read_scenario(path).fmus.values()):
            continue
        res = run_scenario(path, resolver=classes, in_process=True, plots=False)
        runs = getattr(res, "runs", None) or {"": res}
        for variant, r in runs.items():
            key = f"{path.stem}/{variant}"
            data[key + "/names"] = np.array(r.names)
            data[key + "/time"] = r.time
            data[key + "/values"] = r.values
            data[key + "/status"] = np.array(str(r.status))
    np.savez(out, **data)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1]))
