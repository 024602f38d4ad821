"""Runs every shipped scenario (every variant) in-process and saves what was recorded:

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
    for path in sorted(SCENARIOS.glob("*.toml")):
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
