"""The worker side of a sweep on Dask: a worker plugin that carries the sweep's job and its
.fmu files to every worker once, and the task that runs a batch of design points.

Imported by a Dask worker when it unpickles the plugin or a task (so it needs quadfmu,
and dask.distributed, installed on every worker), and by :func:`engines.run_dask`.

* :class:`SweepPlugin` is registered on the scheduler at the start of a sweep and taken
  off at its end: the scheduler gives it to every worker, those that join later or that a
  nanny restarts included. Its ``setup`` keeps the job; the first task of the sweep on the
  worker writes the .fmu files into the worker's cache folder (by content hash) and makes
  the worker's :class:`~.point.WorkerContext` (its FMU instances, reset between runs). Its
  ``teardown`` frees them. So a task carries only the job's id and its points.
* :func:`run_batch` runs its points one after the other (one task at a time per process:
  pythonfmu FMUs share one interpreter) and returns the rows compactly, as tuples of the
  layout's column values, with the seconds the batch took.
"""
from __future__ import annotations

import threading
import time
from typing import Any, Sequence

from distributed.diagnostics.plugin import WorkerPlugin

from quadfmu.orchestrator import ScenarioError

from .design import Point
from .point import SweepJob, WorkerContext, local_fmu_copy, run_point

__all__ = ["SweepPlugin", "run_batch", "plugin_name"]

_LOCK = threading.Lock()


class _JobState:
    def __init__(self, job: SweepJob, files: dict[str, tuple[str, str, bytes]]):
        self.job = job
        self.files = files          # job path -> (sha256, file name, content)
        self.context: WorkerContext | None = None

    def ensure_context(self) -> WorkerContext:
        if self.context is None:
            local = {path: str(local_fmu_copy(digest, data, name))
                     for path, (digest, name, data) in self.files.items()}
            self.context = WorkerContext(self.job, local)
        return self.context

    def close(self) -> None:
        ctx, self.context = self.context, None
        if ctx is not None:
            ctx.close()


#: job id -> its state on this worker process
_JOBS: dict[str, _JobState] = {}


def plugin_name(job_id: str) -> str:
    return f"quadfmu-sweep-{job_id}"


class SweepPlugin(WorkerPlugin):
    """The job and the .fmu files of one sweep, on every worker of the cluster."""

    def __init__(self, job: SweepJob, files: dict[str, tuple[str, str, bytes]]):
        self.job = job
        self.files = files
        self.name = plugin_name(job.job_id)

    def setup(self, worker=None) -> None:
        with _LOCK:
            _JOBS.setdefault(self.job.job_id, _JobState(self.job, self.files))

    def teardown(self, worker=None) -> None:
        with _LOCK:
            state = _JOBS.pop(self.job.job_id, None)
            if state is not None:
                state.close()


def run_batch(job_id: str, points: Sequence[Point]) -> tuple:
    """``("rows", [values, ...], seconds)``, or ``("scenario-error", file, key, message)``
    when the scenario itself is invalid (which ends the sweep)."""
    with _LOCK:
        state = _JOBS.get(job_id)
        if state is None:
            raise RuntimeError(f"this worker has no sweep {job_id} (its plugin is not registered)")
        for other_id, other in _JOBS.items():       # one sweep's FMU instances at a time
            if other_id != job_id:
                other.close()
        ctx = state.ensure_context()
        names = ctx.layout.names
        t0 = time.perf_counter()
        out: list[tuple[Any, ...]] = []
        for p in points:
            try:
                row = run_point(ctx, p)
            except ScenarioError as e:
                return ("scenario-error", e.file, e.key, e.message)
            out.append(tuple(row[n] for n in names))
        return ("rows", out, time.perf_counter() - t0)
