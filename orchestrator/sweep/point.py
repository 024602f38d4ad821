"""One run of a sweep: :func:`run_point`, through which every engine runs a design point.

The parent process builds one :class:`SweepJob` (picklable): the scenario of each
variant, with every FMU given as an absolute ``.fmu`` path and its content hash, the
algorithm and the row layout. Each worker (this process with ``--workers 1``, a pool
process, a Dask worker) makes one :class:`WorkerContext` from it when it starts the
sweep and then calls ``run_point(context, point)`` once per design point.

FMU reuse: the context keeps one orchestrator :class:`~quadfmu.orchestrator.Session`
per variant, so a worker loads and instantiates each FMU once and resets it with
fmi2Reset between runs; a unit that failed with fmi2Error or fmi2Fatal is replaced by
the session. ``reuse=False`` (the benchmark's reference) gives every run fresh
instances instead. :meth:`WorkerContext.close`, which every engine calls when the worker
leaves the sweep, frees them.
"""
from __future__ import annotations

import copy
import dataclasses
import hashlib
import os
import tempfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping

from quadfmu.orchestrator import RunResult, ScenarioSpec, ScenarioError, Session, prepare_system
from quadfmu.orchestrator.metrics import evaluate_run

from .design import Point
from .rows import Layout

__all__ = ["SweepJob", "WorkerContext", "run_point", "file_digest", "scenario_for_variant",
           "with_fmu_paths", "local_fmu_copy"]


def _replace(obj: Any, **changes: Any) -> Any:
    if dataclasses.is_dataclass(obj):
        return dataclasses.replace(obj, **changes)
    out = copy.copy(obj)
    for k, v in changes.items():
        setattr(out, k, v)
    return out


def file_digest(path: Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for chunk in iter(lambda: f.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


def scenario_for_variant(scenario: ScenarioSpec, variant: str | None) -> ScenarioSpec:
    """The scenario as one system without variants: the variant's FMUs and parameters
    applied, only the criteria that apply to it, no comparisons."""
    if variant is None:
        return scenario
    criteria = [_replace(c, variants=None) for c in scenario.criteria
                if c.variants is None or variant in c.variants]
    return _replace(scenario, fmus=scenario.fmus_for_variant(variant), variants={},
                    connections=scenario.connections_for_variant(variant),
                    agree=scenario.agree_for_variant(variant), comparisons=[], criteria=criteria)


def with_fmu_paths(scenario: ScenarioSpec, paths: Mapping[str, str]) -> ScenarioSpec:
    """The scenario with each FMU key's model given by the .fmu path ``paths[key]``."""
    fmus = {k: _replace(spec, fmu=str(paths[k])) if k in paths else spec
            for k, spec in scenario.fmus.items()}
    return _replace(scenario, fmus=fmus)


@dataclass
class SweepJob:
    """What every worker needs for the sweep (picklable, built by the parent)."""
    job_id: str
    scenarios: dict[str | None, ScenarioSpec]     # variant (None: no variants) -> one system
    fmus: dict[str, str]                      # absolute .fmu path -> sha256 of its content
    layout: Layout
    algorithm: str | None = None
    options: dict[str, Any] = field(default_factory=dict)   # reuse; worker_init: a picklable
                                                            # function every worker calls first


class WorkerContext:
    """One worker's state for one sweep: the scenarios and a Session per variant.

    ``local_paths`` maps the job's .fmu paths to the files on this worker (a Dask
    worker on another machine gets copies, cached by content hash); by default the
    job's paths are used as they are. ``reuse`` (default: the job's ``options``, else
    True) keeps the FMU instances from run to run.
    """

    def __init__(self, job: SweepJob, local_paths: Mapping[str, str] | None = None,
                 reuse: bool | None = None):
        self.job = job
        self.layout = job.layout
        self.local_paths = dict(local_paths) if local_paths else {}
        self.reuse = job.options.get("reuse", True) if reuse is None else reuse
        init = job.options.get("worker_init")
        if init is not None:       # the application's set-up of a worker, before any FMU loads
            init()
        self._scenarios: dict[str | None, ScenarioSpec] = {}
        for variant, sc in job.scenarios.items():
            if self.local_paths:
                keys = {k: self.local_paths[spec.fmu] for k, spec in sc.fmus.items()
                        if spec.fmu in self.local_paths}
                sc = with_fmu_paths(sc, keys)
            self._scenarios[variant] = sc
        self._sessions: dict[str | None, Session] = {}
        self.runs = 0

    def scenario_at(self, point: Point) -> ScenarioSpec:
        """The scenario of the point's variant with the point's parameter values."""
        base = self._scenarios[point.variant]
        params = point.parameters()
        fmus = {}
        for key, spec in base.fmus.items():
            if key in params:
                fmus[key] = _replace(spec, parameters={**spec.parameters, **params[key]})
            else:
                fmus[key] = spec
        return _replace(base, fmus=fmus)

    def run(self, scenario: ScenarioSpec, variant: str | None = None) -> RunResult:
        """Run one system (the scenario of ``variant`` with a point's values) to its verdict,
        on the variant's session."""
        refs, _, plan = prepare_system(scenario, None, algorithm=self.job.algorithm)
        if self.reuse:
            session = self._sessions.get(variant)
            if session is None:
                session = self._sessions[variant] = Session(refs)
            result = session.run(plan)
        else:
            with Session(refs) as session:
                result = session.run(plan)
        evaluate_run(scenario, result)
        return result

    def close(self) -> None:
        """Terminate and free the FMU instances kept between runs."""
        sessions, self._sessions = list(self._sessions.values()), {}
        for s in sessions:
            s.close()


def run_point(context: WorkerContext, point: Point) -> dict[str, Any]:
    """Run one design point and return its row. A run that fails or diverges is a row
    with that status; an exception of the harness gives a row with executed = false.
    A ScenarioError (the scenario itself is invalid) is raised: it ends the sweep."""
    try:
        result = context.run(context.scenario_at(point), point.variant)
    except ScenarioError:
        raise
    except Exception as e:     # the harness, not the FMU: no verdict for this point
        return context.layout.lost_row(point, f"the run raised {type(e).__name__}: {e}")
    finally:
        context.runs += 1
    return context.layout.row(point, result)


def local_fmu_copy(digest: str, data: bytes, name: str, cache_dir: Path | None = None) -> Path:
    """An .fmu written once per content hash into this machine's cache folder."""
    root = Path(cache_dir) if cache_dir else Path(tempfile.gettempdir()) / f"quadfmu-sweep-{getattr(os, 'getuid', lambda: 0)()}"
    target = root / digest / name
    if target.is_file() and target.stat().st_size == len(data):
        return target
    target.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=target.parent, prefix=".partial-")
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(data)
        if hashlib.sha256(data).hexdigest() != digest:
            raise ValueError(f"the shipped {name} does not match its hash {digest[:12]}")
        os.replace(tmp, target)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)
    return target
