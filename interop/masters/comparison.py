"""Our orchestrator's runs against the engines': the largest difference per signal
(:func:`compare`), one :class:`Column` per engine, algorithm and source, the scenario's
criteria on an engine's record (:func:`engine_criteria`), and the whole comparison
(:func:`agreement_report`)."""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Sequence

import numpy as np

from .engines import ENGINE_ALGORITHMS, ENGINES, SSP_ONLY, engine_available
from .system import EngineRun, system_from_scenario, system_from_ssp


@dataclass
class Agreement:
    signal: str
    max_abs: float            # largest |a - b| over the compared rows
    scale: float              # max(1, largest |a|)
    at_time: float
    compared: bool = True     # False: the engine could not record the signal


def compare(names: Sequence[str], a: np.ndarray, b: np.ndarray, time: np.ndarray,
            first_row: int = 0, skip: Sequence[str] = ()) -> list[Agreement]:
    """Per signal: the largest absolute difference of two records on the same grid, from
    row ``first_row`` on; the signals in ``skip`` (not recorded by the engine) are not
    compared (difference 0, ``compared=False``)."""
    if a.shape != b.shape:
        raise ValueError(f"records differ in shape: {a.shape} vs {b.shape}")
    a, b, time = a[first_row:], b[first_row:], time[first_row:]
    d = np.abs(a - b)
    d[np.isnan(a) & np.isnan(b)] = 0.0
    d[np.isnan(d)] = np.inf
    out = []
    for j, name in enumerate(names):
        if name in skip:
            out.append(Agreement(signal=name, max_abs=0.0, scale=1.0, at_time=float(time[0]), compared=False))
            continue
        i = int(np.argmax(d[:, j]))
        out.append(Agreement(signal=name, max_abs=float(d[i, j]),
                             scale=max(1.0, float(np.nanmax(np.abs(a[:, j])))), at_time=float(time[i])))
    return out


@dataclass
class Column:
    """One engine run against our run of the same algorithm."""
    engine: str
    algorithm: str
    source: str                       # "system" or "SSP"
    agreement: list[Agreement]        # from ``first_row`` on
    first_row: int                    # 1 when the first row is not compared (see ``first_row_note``)
    first_row_note: str = ""
    criteria: list | None = None      # the scenario's criteria on the engine's record (SSP runs)
    notes: list[str] = field(default_factory=list)

    @property
    def label(self) -> str:
        ssp = " (SSP)" if self.source == "SSP" else ""
        return f"{self.engine} {self.algorithm}{ssp}"


def _first_row_differs(engine: str, names: Sequence[str], ours: np.ndarray, theirs: np.ndarray) -> str:
    d = np.abs(ours - theirs)
    bad = [(names[j], float(d[j])) for j in np.flatnonzero(~(d == 0) & ~(np.isnan(ours) & np.isnan(theirs)))]
    if not bad:
        return ""
    worst = max(bad, key=lambda x: x[1])
    return (f"row 0 not compared: {len(bad)} signal(s) differ after initialization (largest "
            f"{worst[0]}, by {worst[1]:.3g}): the {engine} initializes its FMUs in the listed "
            f"(stepping) order and ignores dependencies=\"\", so a unit listed before the sources "
            f"of its inputs is initialized without their values")


def engine_criteria(scenario, system, run: EngineRun, variant: str | None = None) -> list:
    """The scenario's criteria evaluated on an engine's record, with our metrics code.

    ``run`` holds the values read after initialization and after each of (at least)
    N + 1 steps, N the scenario's steps: what the engine's user records. They are
    time-aligned as our orchestrator aligns its own record
    (:func:`quadfmu.orchestrator.master.align_rows`): a signal an FMU computes in
    doStep(t_k, h) from the inputs at t_k (an output with direct feedthrough) belongs to
    t_k, one computed over the step (a state) to t_k + h; so the step past the stop time
    gives the feedthrough outputs at t_N, as our orchestrator's final step does."""
    from quadfmu.orchestrator.master import align_rows, sampled_at_step_start
    from quadfmu.orchestrator.metrics import evaluate_criteria, evaluate_metrics

    n = scenario.n_steps
    if run.values.shape[0] < n + 2:
        raise ValueError(f"{run.engine}: {run.values.shape[0]} rows recorded, {n + 2} needed")
    values = align_rows(run.values[:n + 2], sampled_at_step_start(system))
    metrics = evaluate_metrics(scenario, run.time[:n + 1], run.names, values, system.not_applicable)
    return evaluate_criteria(scenario.criteria, metrics, variant)


def _reference(sc, resolver, algorithm: str, variant: str | None):
    from quadfmu.orchestrator import run_scenario

    out = run_scenario(sc, resolver=resolver, algorithm=algorithm, plots=False,
                       variants=[variant] if variant else None)
    ref = out.runs[variant] if variant else out
    if ref.status != "completed":
        raise RuntimeError(f"our {algorithm} run {ref.status}: {ref.message}")
    return ref


def _column(engine: str, algorithm: str, source: str, spec, archive, ref, sc, system,
            variant: str | None) -> Column:
    """Run one engine from one source ("system": ``spec`` built in code; "SSP": the plain
    ``archive``) and set its record against our run ``ref`` of the same algorithm."""
    run = ENGINES[engine](spec, ssp=archive, algorithm=algorithm)
    rows = run.values[:ref.steps + 1]
    note = _first_row_differs(engine, ref.names, ref.exchanged[0], rows[0]) \
        if engine == "container" and algorithm == "gauss-seidel" else ""
    first = 1 if note else 0
    col = Column(engine, algorithm, source,
                 compare(ref.names, ref.exchanged, rows, ref.time, first, run.unrecorded),
                 first, note, notes=list(run.notes[1:]) if run.unrecorded else [])
    if source == "SSP":
        col.criteria = engine_criteria(sc, system, run, variant)
        if sc.events:
            col.notes.append(f"the scenario's {len(sc.events)} [[events]] are not in the "
                             f"archive's standard content and were not applied")
    return col


def agreement_report(scenario, resolver, engines=None, ssp: bool = False,
                     algorithms: Sequence[str] = ("jacobi", "gauss-seidel"),
                     variant: str | None = None, step_size: float | None = None) -> dict:
    """Run the scenario (a path or a ScenarioSpec; one variant: ``variant``, by default the
    first one) with our orchestrator under each algorithm and on each available engine
    that has it, from the system built in code (the scenario's events applied between
    steps); with ``ssp`` also from the archive ``quadfmu export-ssp`` writes by default,
    loaded by the engine itself with nothing applied from here, and the scenario's
    criteria evaluated on what the engine recorded (:func:`engine_criteria`). Compares
    the raw records (RunResult.exchanged, what was read after initialization and after
    each step). ``step_size`` runs the scenario at another step (the stop time kept on
    its grid). An algorithm under which our own run fails or diverges is not compared.
    Returns {"references": {algorithm: RunResult}, "columns": [Column, ...], "skipped":
    {engine: reason}, "failed": {algorithm: message}, "engine_failed": {run label: message},
    "variant": variant}."""
    import dataclasses
    import tempfile

    from quadfmu.orchestrator import ScenarioSpec, read_scenario, prepare_system

    sc = scenario if isinstance(scenario, ScenarioSpec) else read_scenario(scenario)
    if step_size is not None:
        n = int(round((sc.stop_time - sc.start_time) / step_size))
        sc = dataclasses.replace(sc, step_size=float(step_size), stop_time=sc.start_time + n * float(step_size))
    failed: dict[str, str] = {}
    if variant is None and sc.variants:
        variant = next(iter(sc.variants))
    refs: dict[str, Any] = {}
    columns: list[Column] = []
    skipped: dict[str, str] = {}
    engine_failed: dict[str, str] = {}        # engine run label -> why it failed
    wanted = list(engines or ENGINES)
    for engine in wanted:
        ok, why = engine_available(engine)
        if not ok:
            skipped[engine] = why
        elif engine in SSP_ONLY and not ssp:
            skipped[engine] = "runs SSP archives only (--ssp)"
    with tempfile.TemporaryDirectory(prefix="quadfmu_ssp_") as tmp:
        for algorithm in algorithms:
            runnable = [e for e in wanted if e not in skipped and algorithm in ENGINE_ALGORITHMS[e]]
            if not runnable:
                continue
            try:
                ref = _reference(sc, resolver, algorithm, variant)
            except RuntimeError as e:
                failed[algorithm] = str(e)
                continue
            refs[algorithm] = ref
            spec = system_from_scenario(sc, resolver, variant, record=ref.names, algorithm=algorithm)
            archive = system = None
            if ssp:
                from ..ssp import export_ssp
                archive = Path(tmp) / f"{algorithm}.ssp"
                export_ssp(sc, archive, resolver=resolver, variant=variant, algorithm=algorithm)
                _, system, _ = prepare_system(sc, resolver, variant=variant, algorithm=algorithm)
            for engine in runnable:
                sources = [] if engine in SSP_ONLY else [("system", spec, None)]
                if ssp:
                    # the plain archive: no events from here, one step past the stop time
                    sources.append(("SSP", system_from_ssp(archive, ref.names, n_steps=ref.steps + 1,
                                                           events=False), archive))
                for source, sp, a in sources:
                    try:
                        columns.append(_column(engine, algorithm, source, sp, a, ref, sc, system, variant))
                    except (RuntimeError, ValueError, OSError) as e:
                        label = f"{engine} {algorithm}" + (" (SSP)" if source == "SSP" else "")
                        engine_failed[label] = " ".join(str(e).split())
    return {"references": refs, "columns": columns, "skipped": skipped, "failed": failed,
            "engine_failed": engine_failed, "variant": variant, "scenario": sc}
