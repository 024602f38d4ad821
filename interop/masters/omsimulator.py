"""OpenModelica's OMSimulator, as a program: it runs an SSP archive by itself (its fixed-step
master "ma" steps every FMU and then passes the values on: Jacobi) and writes a CSV result.

No package registry gives OMSimulator (PyPI's ``omsimulator`` downloads its binaries at
install), so the engine is there only where a binary is: the one named by the environment
variable ``OMS_BIN``, else ``OMSimulator`` on PATH. It runs archives only.

What the run reads of it: the command line sets the stop time (``--stopTime``; an archive's
DefaultExperiment is not used), ``--emitEvents=false`` writes one row per communication point
(the values after the FMUs stepped there, before they are passed on) and ``--stripRoot=true``
names the columns ``instance.variable``. OMSimulator exits 0 even when a step fails, so a line
of its output that starts with ``error:`` fails the run, as a result that ends before the stop
time does.
"""
from __future__ import annotations

import csv
import os
import shutil
import subprocess
import tempfile
from pathlib import Path

import numpy as np

from .system import EngineRun, SystemSpec, jacobi_only

ALGORITHMS = ("jacobi",)
ENV_VAR = "OMS_BIN"


def binary() -> str | None:
    """The OMSimulator program: ``$OMS_BIN``, else ``OMSimulator`` on PATH, else None."""
    named = os.environ.get(ENV_VAR)
    if named:
        return named if os.access(named, os.X_OK) else None
    return shutil.which("OMSimulator")


def available() -> tuple[bool, str]:
    named = os.environ.get(ENV_VAR)
    if named and not os.access(named, os.X_OK):
        return False, f"{ENV_VAR}={named} is not an executable file"
    if binary() is None:
        return False, ("no OMSimulator program: put OMSimulator on PATH or name it in OMS_BIN (it is built "
                       "from OpenModelica's source; no package registry has it)")
    return True, ""


def run_omsimulator(spec: SystemSpec, ssp: str | Path | None = None, algorithm: str = "jacobi",
                    timeout: float | None = None) -> EngineRun:
    """Run the archive ``ssp`` in OMSimulator to ``spec``'s stop time and read the signals of
    ``spec.record`` at its communication points."""
    jacobi_only("omsimulator", algorithm)
    if ssp is None:
        raise ValueError("OMSimulator runs SSP archives: give the archive (quadfmu masters --ssp)")
    program = binary()
    if program is None:
        raise RuntimeError(available()[1])
    t0, h, n = spec.start_time, spec.step_size, spec.n_steps
    stop = t0 + n * h
    with tempfile.TemporaryDirectory(prefix="quadfmu-oms-") as tmp:
        result = Path(tmp) / "result.csv"
        # OMSimulator unpacks the archive into its working folder: a private one
        cmd = [program, f"--startTime={t0!r}", f"--stopTime={stop!r}", f"--resultFile={result}",
               "--emitEvents=false", "--stripRoot=true", str(Path(ssp).resolve())]
        done = subprocess.run(cmd, cwd=tmp, capture_output=True, text=True, timeout=timeout)
        said = (done.stdout + done.stderr).splitlines()
        errors = [line.strip() for line in said if line.strip().lower().startswith("error:")]
        if done.returncode != 0:
            raise RuntimeError(f"OMSimulator exited with {done.returncode}"
                               + (f": {errors[0]}" if errors else ""))
        if errors:
            raise RuntimeError(f"OMSimulator: {errors[0]}")
        if not result.is_file():
            raise RuntimeError("OMSimulator wrote no result file")
        names, rows = _read(result)
    times = rows[:, 0]
    grid = t0 + np.arange(n + 1) * h
    # the first row at each communication point (a final forced write may repeat the last)
    idx = np.searchsorted(times, grid - h * 1e-3)
    if idx[-1] >= len(times) or np.any(np.abs(times[np.minimum(idx, len(times) - 1)] - grid) > h * 1e-3):
        raise RuntimeError(f"OMSimulator's result ends at t = {times[-1]:.6g} s, before the stop time "
                           f"{stop:.6g} s")
    col = {name: i for i, name in enumerate(names)}
    values = np.full((n + 1, len(spec.record)), np.nan)
    unrecorded = []
    for j, sig in enumerate(spec.record):
        i = col.get(sig)
        if i is None:
            unrecorded.append(sig)
        else:
            values[:, j] = rows[idx, i]
    notes = ["OMSimulator (program " + program + "), fixed-step master 'ma' (Jacobi), "
             "loaded from the SSP archive", "its CSV writes 12 significant digits"]
    if unrecorded:
        notes.append(f"{len(unrecorded)} recorded signal(s) are not in its result: {', '.join(unrecorded[:5])}")
    return EngineRun(engine="omsimulator", source=str(ssp), names=list(spec.record), time=grid,
                     values=values, notes=notes, unrecorded=unrecorded)


def _read(path: Path) -> tuple[list[str], np.ndarray]:
    with open(path, newline="") as f:
        reader = csv.reader(f, skipinitialspace=True)
        names = next(reader)
        rows = np.array([[float(x) for x in row] for row in reader if row])
    return names, rows
