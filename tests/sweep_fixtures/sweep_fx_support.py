"""Builds the sweep tests' probe FMU once per test process (module name sweep_fx_*:
all Python FMUs of a process share one interpreter, so module names must not collide)."""
from __future__ import annotations

import atexit
import shutil
import tempfile
from pathlib import Path

HERE = Path(__file__).resolve().parent
SCENARIOS = HERE.parent / "sweep_scenarios"

_dir: Path | None = None


def probe_fmu_dir() -> Path:
    """A folder holding SweepFxProbe.fmu (for --fmu-dir and resolvers)."""
    global _dir
    if _dir is None:
        from pythonfmu.builder import FmuBuilder

        out = Path(tempfile.mkdtemp(prefix="sweep-fx-fmus-"))
        atexit.register(shutil.rmtree, str(out), True)
        FmuBuilder.build_FMU(HERE / "sweep_fx_probe.py", out)
        _dir = out
    return _dir


def probe_resolver() -> dict[str, Path]:
    return {"SweepFxProbe": probe_fmu_dir() / "SweepFxProbe.fmu"}
