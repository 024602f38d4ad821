"""The co-simulation master: fixed-step Gauss-Seidel or Jacobi over FMI 2.0 units.

Time grid
    Communication points t_k = start_time + k * h for k = 0 .. N with
    N = (stop_time - start_time) / h.

Semantics of one step
    ``doStep(t, h)`` advances a unit from t to t + h. A unit whose outputs have direct
    feedthrough (a controller, a gain) computes them during the step from the inputs set
    before it, i.e. sampled at t, and holds them over [t, t + h). A unit whose outputs
    have no direct feedthrough (a plant's state, a signal source) gives at t + h the
    result of integrating over [t, t + h] with its inputs held.

Records
    Row k holds every signal at t_k: outputs without feedthrough as read after the step
    that ends at t_k (row 0: after initialization), inputs and outputs with feedthrough
    as read after the step that starts at t_k (see :func:`align_rows`). For the last
    row, the units with feedthrough take one more step from t_N (declared to them as
    their stop time t_N + h). ``RunResult.exchanged`` keeps the raw reads.

Gauss-Seidel (default)
    Units step one after another. Before each ``doStep`` a unit's inputs are set from
    the latest outputs of their sources. The order follows from the connections and
    each output's direct feedthrough, taken from the model description
    (ModelStructure/Outputs/Unknown: ``dependencies=""`` means the output depends on
    no input; a missing attribute means it depends on all inputs). For a connection
    A -> B: if A's output has direct feedthrough, A steps before B, so that B uses
    A's fresh result (no delay); if it has none, B steps before A, so that B samples
    A's output at the communication point t before A advances to t + h. The
    precedences are sorted topologically (ties keep scenario order); a cycle is an
    algebraic loop that cannot be ordered and is refused.

Jacobi
    All units read the outputs of the previous communication point, then all step:
    every connection carries its source's value at t. Compared with Gauss-Seidel, a
    connection from a feedthrough output is one step later.

Initialization
    Instantiate (instance name = scenario key, logging on), setupExperiment, start
    values of parameters and inputs, enterInitializationMode, read every unit's
    outputs, then in feedthrough order set each unit's connected inputs and read its
    outputs again, repeating the pass until nothing changes (FMI 2.0 allows a get after
    a set in initialization mode: an FMU with calculated initial outputs then answers
    for the inputs it was given), exitInitializationMode and read all outputs for the
    record at start_time.

Events
    An event at time t_e takes effect at the first communication point t_k with
    t_k >= t_e - h/1000, before the step that starts there; events at one point apply
    in file order. An event at stop_time comes after the last step and has no effect.

Failures
    A step status other than fmi2OK/fmi2Warning (fmi2Discard, fmi2Error, fmi2Fatal)
    stops the run; the record keeps every communication point up to the last
    completed step and the message names the unit, the call, the time and the
    unit's own log message explaining it. An instance that returned fmi2Fatal is not
    called again and is not freed (nor are other instances of the same FMU); after
    fmi2Error only fmi2FreeInstance is called. Outside the stepping loop (initialization,
    start values, events) a message that a unit logs with fmi2Error or fmi2Fatal status
    fails the call even when it returned fmi2OK: a pythonfmu slave cannot return an
    error from exit_initialization_mode, so logging one is how it refuses a parameter.
    A failure before the first step counts as bad input. The [abort] guard stops the run at the
    first recorded point where a guarded signal is NaN/Inf or exceeds max_abs; the
    record ends at that point. It looks at the new records every ABORT_CHECK_EVERY steps;
    a step that fails after such a point (an FMU refusing the NaN it was given, say) ends
    the run as diverged at that point, and the message names the failure that followed.
"""
from __future__ import annotations

import math
import time as _time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Iterable, Mapping, Sequence

import numpy as np

from .ordering import exchanged_at_points, stepping_order
from .resolve import ModelInfo, ResolvedSystem, Variable, resolve_system
from . import metrics as _metrics
from .fmi2 import status_name
from .results import RunResult, RunStatus, VariantsResult
from .schema import ALGORITHMS, FmuSpec, ScenarioSpec, ScenarioError
from .units import FmuUnit, InProcessUnit, Unit, UnitError, model_info_from_class, model_info_from_fmu
from .reader import read_scenario

__all__ = ["RunResult", "VariantsResult", "Plan", "Session", "run_scenario", "run_system",
           "prepare_system", "stepping_order", "Resolver"]

Resolver = Callable[[str], Any] | Mapping[str, Any]

ABORT_CHECK_EVERY = 64      # steps between divergence checks of the new records


# --------------------------------------------------------------------------- plan


@dataclass
class Plan:
    system: ResolvedSystem
    algorithm: str
    order: list[str]
    init_order: list[str]
    offsets: dict[str, int]                         # first buffer column of each FMU
    inputs: dict[str, list[tuple[Variable, int]]]   # connected input <- buffer column
    events: list[tuple[int, str, list[tuple[Variable, Any]]]]   # (step k, fmu, values)
    abort_cols: list[int]
    max_abs: float
    n_steps: int
    # Gauss-Seidel: buffer columns past the recorded ones that hold, during a step, the
    # value at its communication point of an output without feedthrough whose unit steps
    # before a destination (``held[i]`` copies column ``held_from[i]`` before every step)
    held: np.ndarray | None = None
    held_from: np.ndarray | None = None
    # connections with a factor and an offset: per destination unit, (buffer columns its
    # inputs read, the source columns, factors, offsets); those columns follow the held ones
    # and take factor * source + offset before the unit's inputs are set
    conversions: dict[str, tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]] | None = None
    extra_columns: int = 0                          # buffer columns past the recorded ones


def make_plan(system: ResolvedSystem, algorithm: str) -> Plan:
    sc = system.scenario
    order, init_order = stepping_order(system, algorithm)
    col = {n: i for i, n in enumerate(system.recorded)}
    offsets, pos = {}, 0
    for name in system.fmus:
        offsets[name] = pos
        pos += len(system.record_vars[name])
    inputs: dict[str, list[tuple[Variable, int]]] = {n: [] for n in system.fmus}
    at_points = {id(link) for link in exchanged_at_points(system, order)} if algorithm == "gauss-seidel" else set()
    held: dict[int, int] = {}                     # source column -> its held column
    sources: list[tuple[Any, int]] = []
    for link in system.links:
        c = col[f"{link.src_fmu}.{link.src.name}"]
        if id(link) in at_points:
            c = held.setdefault(c, len(col) + len(held))
        sources.append((link, c))
    converted: dict[str, list[tuple[int, int, float, float]]] = {}
    n_conv = 0
    for link, c in sources:
        if link.converts:
            dst = len(col) + len(held) + n_conv
            n_conv += 1
            converted.setdefault(link.dst_fmu, []).append((dst, c, link.factor, link.offset))
            c = dst
        inputs[link.dst_fmu].append((link.dst, c))
    conversions = {name: tuple(np.array(x, dtype=np.intp if i < 2 else float) for i, x in enumerate(zip(*rows)))
                   for name, rows in converted.items()}
    h, t0, n = sc.step_size, sc.start_time, sc.n_steps
    evs = []
    for index, t, sets in system.events:
        k = int(math.ceil((t - t0) / h - 1e-3))
        k = min(max(k, 0), n)
        per_fmu: dict[str, list[tuple[Variable, Any]]] = {}
        for fmu, var, value in sets:
            per_fmu.setdefault(fmu, []).append((var, value))
        for fmu, pairs in per_fmu.items():
            evs.append((k, t, index, fmu, pairs))
    evs.sort(key=lambda e: (e[0], e[1], e[2]))
    abort_cols, max_abs = [], math.inf
    if sc.abort is not None:
        abort_cols = [col[s] for s in sc.abort.signals]
        max_abs = sc.abort.max_abs if sc.abort.max_abs is not None else math.inf
    return Plan(system=system, algorithm=algorithm, order=order, init_order=init_order,
                offsets=offsets, inputs=inputs,
                events=[(k, fmu, pairs) for k, _, _, fmu, pairs in evs],
                abort_cols=abort_cols, max_abs=max_abs, n_steps=n,
                held=np.array(list(held.values()), dtype=np.intp) if held else None,
                held_from=np.array(list(held), dtype=np.intp) if held else None,
                conversions=conversions or None, extra_columns=len(held) + n_conv)


# --------------------------------------------------------------------------- resolution


def _resolver_lookup(resolver: Resolver, name: str) -> Any:
    if isinstance(resolver, Mapping):
        return resolver[name]
    return resolver(name)


def _known_models(resolver: Resolver) -> str:
    if isinstance(resolver, Mapping):
        try:
            names = sorted(resolver)
        except Exception:
            return ""
        return f" (known models: {', '.join(names) or 'none'})"
    return ""


def _is_slave_class(obj: Any) -> bool:
    try:
        from pythonfmu import Fmi2Slave
    except ImportError:   # pragma: no cover
        return isinstance(obj, type)
    return isinstance(obj, type) and issubclass(obj, Fmi2Slave)


def resolve_fmus(scenario: ScenarioSpec, fmus: Mapping[str, FmuSpec], resolver: Resolver | None,
                 in_process: bool) -> dict[str, tuple[Any, ModelInfo]]:
    """Each FMU key -> (path or slave class, model info); errors name the fmu key."""
    out: dict[str, tuple[Any, ModelInfo]] = {}
    for name, spec in fmus.items():
        key = f"{spec.key}.fmu"
        if spec.is_path:
            if in_process:
                raise scenario.error(key, f"{spec.fmu!r} is an .fmu file; in-process runs need a "
                                          "model name that the resolver maps to a Fmi2Slave class")
            ref: Any = spec.path
        else:
            if resolver is None:
                raise scenario.error(key, f"{spec.fmu!r} is a model name and no FMU resolver was "
                                          "given (give a path ending in .fmu)")
            try:
                ref = _resolver_lookup(resolver, spec.fmu)
            except LookupError:
                ref = None
            if ref is None:
                raise scenario.error(key, f"unknown FMU model {spec.fmu!r}{_known_models(resolver)}")
        if in_process:
            if isinstance(ref, (str, Path)) and str(ref).lower().endswith(".fmu"):
                raise scenario.error(key, f"{spec.fmu!r} is the FMU file {Path(ref).name}, which runs through FMI "
                                          "only; in-process runs need a pythonfmu Fmi2Slave subclass")
            if not _is_slave_class(ref):
                raise scenario.error(key, f"the resolver gave {type(ref).__name__} for {spec.fmu!r}; "
                                          "in-process runs need a pythonfmu Fmi2Slave subclass")
            try:
                info = model_info_from_class(ref)
            except Exception as e:
                raise scenario.error(key, f"cannot build the model description of {ref.__name__}: "
                                          f"{type(e).__name__}: {e}") from None
        else:
            if _is_slave_class(ref):
                raise scenario.error(key, f"the resolver gave the class {ref.__name__} for "
                                          f"{spec.fmu!r}; FMI runs need a path to an .fmu file")
            try:
                ref = Path(ref)
            except TypeError:
                raise scenario.error(key, f"the resolver gave {type(ref).__name__} for {spec.fmu!r}, "
                                          "not a path") from None
            if not ref.is_file():
                raise scenario.error(key, f"FMU file not found: {ref}")
            try:
                info = model_info_from_fmu(ref)
            except Exception as e:
                raise scenario.error(key, f"cannot read the model description of {ref}: "
                                          f"{' '.join(str(e).split()) or type(e).__name__}") from None
        out[name] = (ref, info)
    return out


def prepare_system(scenario: ScenarioSpec, resolver: Resolver | None = None, in_process: bool = False,
                   variant: str | None = None, algorithm: str | None = None,
                   check: Callable[..., None] | None = None):
    """Resolve FMUs and variables and order the units; raises ScenarioError. ``check(scenario,
    fmus, refs, system)``, an application's own checks, may raise one too: it is called once
    the FMUs' model descriptions are read (``system`` None) and again with the resolved system."""
    algorithm = algorithm or scenario.algorithm
    if algorithm not in ALGORITHMS:
        raise scenario.error("scenario.algorithm", f"{algorithm!r} is not one of "
                                                   + ", ".join(repr(a) for a in ALGORITHMS))
    fmus = scenario.fmus_for_variant(variant)
    refs = resolve_fmus(scenario, fmus, resolver, in_process)
    check_model_names(scenario, fmus, {n: info for n, (_, info) in refs.items()}, resolver)
    if check is not None:
        check(scenario, fmus, refs, None)
    system = resolve_system(scenario, {n: info for n, (_, info) in refs.items()}, variant, fmus, algorithm)
    if check is not None:
        check(scenario, fmus, refs, system)
    plan = make_plan(system, algorithm)
    return refs, system, plan


def check_model_names(scenario: ScenarioSpec, fmus: Mapping[str, FmuSpec], infos: Mapping[str, ModelInfo],
                      resolver: Resolver | None) -> None:
    """A model named in ``models`` (of an FMU, an [[agree]] entry or a metric) must be one the
    resolver knows or the model of an FMU of the system: a misspelt name would never apply."""
    in_system = {info.model_name for info in infos.values()}
    named = [(f"{spec.key}.models.{m}", m) for spec in fmus.values() for m in spec.models]
    named += [(f"{a.key}.models.{k}", m) for a in scenario.agree + [x for v in scenario.variants.values()
                                                                    if v.system for x in v.system.agree]
              for k, m in (a.models or {}).items()]
    named += [(f"{mt.key}.models.{k}", m) for mt in scenario.metrics.values() for k, m in (mt.models or {}).items()]
    named = [(key, m) for key, m in named if m not in in_system]
    if not named or not isinstance(resolver, Mapping):     # the resolver is asked only when needed
        return
    known = set(resolver) | in_system
    for key, m in named:
        if m not in known:
            from .reader import _suggest
            raise scenario.error(key, f"unknown model {m!r} ({_suggest(m, sorted(known))})")


# --------------------------------------------------------------------------- running


def _first_bad_row(rec: np.ndarray, r0: int, r1: int, cols: list[int], max_abs: float) -> int | None:
    if r1 <= r0 or not cols:
        return None
    blk = rec[r0:r1][:, cols]
    ok = np.isfinite(blk)
    if max_abs < math.inf:
        with np.errstate(invalid="ignore"):
            ok &= np.abs(blk) <= max_abs
    bad = np.flatnonzero(~ok.all(axis=1))
    return r0 + int(bad[0]) if bad.size else None


def _fmt(x: float) -> str:
    return f"{x:.6g}"


#: Largest number of passes of the initialization exchange (it stops when nothing changes).
MAX_INIT_PASSES = 20


def sampled_at_step_start(system: ResolvedSystem) -> np.ndarray:
    """Per recorded signal: True when the value read after ``doStep(t_k, h)`` is the one
    that holds at t_k (an input, sampled at t_k, or an output with direct feedthrough,
    computed from those inputs and held over [t_k, t_k + h)); False when it is the
    value at t_k + h (an output without direct feedthrough: a state, a source)."""
    out = []
    for name in system.fmus:
        info = system.infos[name]
        for v in system.record_vars[name]:
            out.append(v.causality == "input" or (v.causality == "output" and info.has_feedthrough(v.name)))
    return np.array(out, dtype=bool)


def align_rows(raw: np.ndarray, at_start: np.ndarray) -> np.ndarray:
    """Time-aligned rows from the buffer read after initialization (row 0) and after each
    step (row k + 1): row k holds every signal at t_k. Columns sampled at the start of a
    step come from the read after step k, the others from the read after step k - 1; the
    result has one row fewer than ``raw``."""
    out = raw[:-1].copy()
    out[:, at_start] = raw[1:, at_start]
    return out


def _exchange(units: Mapping[str, Any], order: Sequence[str], gauss_seidel: bool) -> None:
    """Set every unit's connected inputs from the buffer and read its outputs: in
    ``order``, one unit after the other (each sees the fresh outputs of those before it),
    or all inputs first and then all outputs (Jacobi)."""
    if gauss_seidel:
        for name in order:
            _ok(units[name].set_inputs(), units[name])
            _ok(units[name].read_outputs(), units[name])
    else:
        for name in order:
            _ok(units[name].set_inputs(), units[name])
        for name in order:
            _ok(units[name].read_outputs(), units[name])


def _convert_inputs(unit: Any, buf: np.ndarray, conversion: tuple[np.ndarray, ...]) -> None:
    """The unit's calls that set its inputs, preceded by the conversions of its connections
    with a factor and an offset: buf[dst] = factor * buf[src] + offset."""
    dst, src, factor, offset = conversion
    set_inputs, set_and_step = unit.set_inputs, unit.set_and_step

    def convert_and_set() -> int:
        buf[dst] = buf[src] * factor + offset
        return set_inputs()

    def convert_set_and_step(t: float, h: float) -> int:
        buf[dst] = buf[src] * factor + offset
        return set_and_step(t, h)

    unit.set_inputs = convert_and_set
    unit.set_and_step = convert_set_and_step


def _final_step(units: Mapping[str, Any], plan: Plan, final_units: Sequence[str], buf: np.ndarray,
                t: float, h: float) -> np.ndarray:
    """The buffer as a step from ``t`` would read it, for the signals sampled at ``t``:
    the units with feedthrough step once more (in the algorithm's order); the connected
    inputs of the other units get the values their sources carry at ``t``. NaN where a
    unit cannot take that step."""
    gs = plan.algorithm == "gauss-seidel"
    system = plan.system
    carried = buf.copy()             # Jacobi: every input reads the values before the step
    try:
        if gs:
            if plan.held is not None:
                buf[plan.held] = buf[plan.held_from]
            for name in plan.order:
                if name in final_units:
                    _ok(units[name].set_and_step(t, h), units[name])
        else:
            names = [n for n in system.fmus if n in final_units]
            for name in names:
                _ok(units[name].set_inputs(), units[name])
            for name in names:
                _ok(units[name].step(t, h), units[name])
    except UnitError:
        return np.full_like(buf, np.nan)
    out = buf.copy()
    col = {n: i for i, n in enumerate(system.recorded)}
    source = buf if gs else carried
    for link in system.links:
        if link.dst_fmu not in final_units:
            j = col.get(f"{link.dst_fmu}.{link.dst.name}")
            if j is not None:
                out[j] = source[col[f"{link.src_fmu}.{link.src.name}"]] * link.factor + link.offset
    return out


@dataclass
class _Stepped:
    """How the stepping loop ended."""
    filled: int                      # raw rows written
    wall: float                      # seconds in the loop
    failed_k: int = -1               # the step that failed (-1: none)
    error: UnitError | None = None
    diverged_row: int | None = None  # first raw row the abort guard flagged
    after: UnitError | None = None   # a failure after the diverged row (not the run's end)


def _failure(err: UnitError, phase: str) -> dict[str, Any]:
    return {"phase": phase, "fmu": err.unit, "call": err.call, "status": status_name(err.status),
            "t": err.t}


class Session:
    """The units of one system, loaded once and reused from run to run.

    ``run(plan)`` runs a plan of this system (the same FMUs; parameters, events and the
    time grid may differ from run to run): the units are instantiated at the first run
    and reset with fmi2Reset before each later one; a unit that returned fmi2Error or
    fmi2Fatal is replaced by a new instance. ``close()`` terminates and frees them (a
    library that returned fmi2Fatal is not called again, not even freed).
    """

    def __init__(self, refs: Mapping[str, tuple[Any, ModelInfo]], in_process: bool = False):
        self.refs = dict(refs)
        self.in_process = in_process
        self.units: dict[str, Unit] = {}
        self.runs = 0

    def _new_unit(self, name: str) -> Unit:
        ref, info = self.refs[name]
        return InProcessUnit(name, ref, info) if self.in_process else FmuUnit(name, Path(ref), info)

    def _prepare_units(self, names: Sequence[str]) -> None:
        """Fresh or reset instances of the units, instantiated (raises UnitError)."""
        for name in names:
            u = self.units.get(name)
            if u is not None and u.instantiated and not (u.fatal or u.errored):
                u.reset()
                continue
            if u is not None and not u.fatal:
                u.free()
            u = self.units[name] = self._new_unit(name)
            u.instantiate()

    def __enter__(self) -> "Session":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def close(self) -> None:
        units = list(self.units.values())
        fatal_libs = {u.library for u in units if u.fatal}
        for u in units:
            if u.library not in fatal_libs:
                u.terminate()
        for u in units:
            if u.library not in fatal_libs:
                u.free()
        self.units = {}

    # ---- one run ---------------------------------------------------------------------
    def run(self, plan: Plan) -> RunResult:
        system, sc = plan.system, plan.system.scenario
        t_total = _time.perf_counter()
        names = system.recorded
        n_sig, n = len(names), plan.n_steps
        h, t0 = sc.step_size, sc.start_time
        at_start = sampled_at_step_start(system)
        # units with direct feedthrough take one more step from t_N, so that the last row
        # holds the outputs they compute from the values at t_N (FMI 2.0 computes outputs
        # in doStep)
        final_units = [name for name in system.fmus
                       if any(system.infos[name].has_feedthrough(o) for o in system.infos[name].outputs)]
        buf = np.zeros(n_sig + plan.extra_columns)
        # raw[0]: read after initialization; raw[k + 1]: read after step k; one extra row
        # for the step from the last point, which completes the signals sampled at t_N
        raw = np.empty((n + 2, n_sig))
        marks = {name: u.log.mark() for name, u in self.units.items()}
        status, message, failure = RunStatus.COMPLETED, "", None
        stepped = _Stepped(filled=0, wall=0.0)
        phase = "instantiation"
        try:
            self._prepare_units(system.fmus)
            for name in system.fmus:
                marks.setdefault(name, 0)
            phase = "initialization"
            self._initialize(plan, buf, final_units)
        except UnitError as e:
            status, failure = RunStatus.FAILED, _failure(e, phase)
            message = str(e) if phase == "initialization" or e.call != "fmi2Instantiate" else \
                f"{e.unit}: instantiation failed: {e.message}"
        else:
            raw[0] = buf[:n_sig]
            stepped = self._step(plan, buf, raw)
            if stepped.error is not None:
                status, failure, message = RunStatus.FAILED, _failure(stepped.error, "step"), str(stepped.error)
        units = self.units

        # ---- time-aligned record: row k holds every signal at t_k -----------------
        filled = stepped.filled
        rows = filled if stepped.diverged_row is None else min(filled, stepped.diverged_row + 1)
        if rows and status == RunStatus.COMPLETED and not (rows == filled and stepped.failed_k >= 0):
            # the signals sampled at t_{rows-1} come from the read after step rows-1; after
            # the last step the units with feedthrough take one more step (and only they)
            if rows == filled:
                raw[filled] = _final_step(units, plan, final_units, buf, t0 + (filled - 1) * h, h)[:n_sig]
        elif rows:
            raw[rows] = np.nan       # not computed: the run stopped at that point
        values = align_rows(raw[:rows + 1], at_start) if rows else np.empty((0, n_sig))
        if plan.abort_cols and rows and (stepped.diverged_row is not None or status == RunStatus.COMPLETED):
            bad = _first_bad_row(values, 0, rows, plan.abort_cols, plan.max_abs)
            if bad is not None:
                rows = bad + 1
                values = values[:rows]
                status, message = RunStatus.DIVERGED, _diverged_message(plan, names, values[bad], t0 + bad * h)
                if stepped.after is not None:
                    message += f"; then {stepped.after}"
        if stepped.after is not None and status == RunStatus.COMPLETED:     # not diverged after all
            status, failure, message = RunStatus.FAILED, _failure(stepped.after, "step"), str(stepped.after)

        self.runs += 1
        result = RunResult(
            scenario=sc.name, variant=system.variant, algorithm=plan.algorithm,
            in_process=self.in_process, step_size=h, start_time=t0, stop_time=sc.stop_time,
            names=list(names), time=t0 + np.arange(rows) * h, values=values, status=status,
            message=message, failure=failure, steps=max(rows - 1, 0), wall_s=stepped.wall,
            order=list(plan.order),
            logs={name: list(units[name].log.entries[marks.get(name, 0):]) for name in system.fmus
                  if name in units},
            exchanged=raw[:filled].copy(), sampled_at_start=at_start, notes=list(system.notes),
            not_applicable=dict(system.not_applicable))
        result.total_s = _time.perf_counter() - t_total
        return result

    def _initialize(self, plan: Plan, buf: np.ndarray, final_units: Sequence[str]) -> None:
        system, sc = plan.system, plan.system.scenario
        units = self.units
        t0, t_end = sc.start_time, sc.start_time + plan.n_steps * sc.step_size
        for name in system.fmus:
            u = units[name]
            u.setup_experiment(t0, t_end + sc.step_size if name in final_units else t_end)
            if system.parameters[name]:
                u.set_values(system.parameters[name])
        for name in system.fmus:
            units[name].enter_initialization_mode()
        for name in system.fmus:
            ins = plan.inputs[name]
            units[name].bind(buf, [v for v, _ in ins], [c for _, c in ins],
                             system.record_vars[name], plan.offsets[name])
            if plan.conversions and name in plan.conversions:
                _convert_inputs(units[name], buf, plan.conversions[name])
        # consistent initial values: propagate outputs to inputs in the feedthrough order
        # until nothing changes (one pass settles an acyclic system)
        for name in plan.init_order:
            _ok(units[name].read_outputs(), units[name])
        for _ in range(MAX_INIT_PASSES):
            if plan.held is not None:
                buf[plan.held] = buf[plan.held_from]
            before = buf.copy()
            _exchange(units, plan.init_order, True)
            if np.array_equal(before, buf, equal_nan=True):
                break
        for name in system.fmus:
            units[name].exit_initialization_mode()
        for name in system.fmus:
            _ok(units[name].read_outputs(), units[name])

    def _step(self, plan: Plan, buf: np.ndarray, raw: np.ndarray) -> _Stepped:
        """The stepping loop: events, then every unit's step, then the record of the point;
        the abort guard looks at the new records every ABORT_CHECK_EVERY steps."""
        sc, units = plan.system.scenario, self.units
        n, h, t0 = plan.n_steps, sc.step_size, sc.start_time
        ordered = [units[name] for name in plan.order]
        gs = plan.algorithm == "gauss-seidel"
        step_fns = [u.set_and_step if gs else u.step for u in ordered]
        set_fns = [] if gs else [u.set_inputs for u in ordered if u.has_inputs]
        events = plan.events
        ev_i = 0
        next_ev = events[0][0] if events else -1
        check_every = ABORT_CHECK_EVERY if plan.abort_cols else n + 1
        next_check = check_every
        checked = 0
        w0 = _time.perf_counter()
        held, held_from = plan.held, plan.held_from
        rec = buf[:raw.shape[1]]       # the recorded columns (a view)
        for k in range(n):
            if held is not None:       # the values at t_k of outputs stepped before their destinations
                buf[held] = buf[held_from]
            if k == next_ev:
                try:
                    while ev_i < len(events) and events[ev_i][0] == k:
                        _, fmu, pairs = events[ev_i]
                        units[fmu].set_values(pairs, t0 + k * h)
                        ev_i += 1
                except UnitError as e:
                    return self._stopped(plan, raw, checked, k, w0, e)
                next_ev = events[ev_i][0] if ev_i < len(events) else -1
            t = t0 + k * h
            failed = False
            for f in set_fns:          # Jacobi only: every FMU reads the previous point first
                if f() > 1:
                    failed = True
                    break
            if not failed:
                for f in step_fns:
                    if f(t, h) > 1:
                        failed = True
                        break
            if failed:
                err = next(u.failure for u in ordered if u.failure is not None)
                if err.t is None:
                    err.t = t
                return self._stopped(plan, raw, checked, k, w0, err)
            raw[k + 1] = rec
            if k >= next_check:
                next_check = k + check_every
                bad = _first_bad_row(raw, checked, k + 2, plan.abort_cols, plan.max_abs)
                checked = k + 2
                if bad is not None:
                    return _Stepped(filled=k + 2, wall=_time.perf_counter() - w0, diverged_row=bad)
        wall = _time.perf_counter() - w0
        bad = _first_bad_row(raw, checked, n + 1, plan.abort_cols, plan.max_abs)
        return _Stepped(filled=n + 1, wall=wall, diverged_row=bad)

    @staticmethod
    def _stopped(plan: Plan, raw: np.ndarray, checked: int, k: int, w0: float, err: UnitError) -> _Stepped:
        """Step k failed. When a row before it, not yet checked, already broke the abort
        guard, the run diverged there (the guard looks every ABORT_CHECK_EVERY steps, and
        stops a run at the first point that breaks it): the failure came after."""
        wall = _time.perf_counter() - w0
        bad = _first_bad_row(raw, checked, k + 1, plan.abort_cols, plan.max_abs)
        if bad is not None:
            return _Stepped(filled=k + 1, wall=wall, failed_k=k, diverged_row=bad, after=err)
        return _Stepped(filled=k + 1, wall=wall, failed_k=k, error=err)


def _diverged_message(plan: Plan, names: Sequence[str], row: np.ndarray, t: float) -> str:
    vals = row[plan.abort_cols]
    bad_cols = [c for c, v in zip(plan.abort_cols, vals) if not (math.isfinite(v) and abs(v) <= plan.max_abs)]
    what = ", ".join(f"{names[c]} = {_fmt(row[c])}" for c in bad_cols[:3])
    more = f" (and {len(bad_cols) - 3} more)" if len(bad_cols) > 3 else ""
    limit = f" (|value| > {_fmt(plan.max_abs)} or not finite)" if plan.max_abs < math.inf else ""
    return f"diverged at t = {_fmt(t)} s: {what}{more}{limit}"


def run_system(refs: Mapping[str, tuple[Any, ModelInfo]], plan: Plan, in_process: bool = False) -> RunResult:
    """Instantiate, initialize and step the units of a prepared system, then free them."""
    with Session(refs, in_process) as session:
        return session.run(plan)


def _ok(status: int, unit: Unit) -> None:
    if status > 1:
        raise unit.failure


# --------------------------------------------------------------------------- entry point


def run_scenario(path_or_scenario: str | Path | ScenarioSpec, resolver: Resolver | None = None,
                 out_dir: str | Path | None = None, algorithm: str | None = None,
                 in_process: bool = False, variants: Iterable[str] | None = None,
                 plots: bool = True, check=None) -> RunResult | VariantsResult:
    """Run a scenario (all its variants, if it has any) and evaluate its metrics.

    ``resolver`` maps the model names used in [fmus] to .fmu paths (FMI runs) or to
    pythonfmu Fmi2Slave subclasses (``in_process=True``); a dict or a callable.
    With ``out_dir`` the time series, metrics.json and plots are written there
    (each variant's time series in ``out_dir/<variant>/``). Scenario errors raise
    ScenarioError before any FMU is instantiated; failures of FMUs are reported in
    the result (``status``, ``message``, ``failure``) with the records up to the
    failure. ``check``: an application's checks of each resolved system (see
    :func:`prepare_system`).
    """
    scenario = path_or_scenario if isinstance(path_or_scenario, ScenarioSpec) else read_scenario(path_or_scenario)
    if algorithm is not None and algorithm not in ALGORITHMS:
        raise ScenarioError(scenario.file, None, f"unknown algorithm {algorithm!r} (one of "
                                                 + ", ".join(ALGORITHMS) + ")")
    selected = list(variants) if variants is not None else list(scenario.variants)
    for v in selected:
        if v not in scenario.variants:
            raise ScenarioError(scenario.file, "variants", f"unknown variant {v!r}")
    if not scenario.variants:
        selected = []

    if not selected:
        t = _time.perf_counter()
        refs, system, plan = prepare_system(scenario, resolver, in_process, None, algorithm, check)
        result = run_system(refs, plan, in_process)
        _metrics.evaluate_run(scenario, result)
        result.total_s = _time.perf_counter() - t
        out: RunResult | VariantsResult = result
    else:
        # validate every variant before running any
        prepared, prep_s = {}, {}
        for v in selected:
            t = _time.perf_counter()
            prepared[v] = prepare_system(scenario, resolver, in_process, v, algorithm, check)
            prep_s[v] = _time.perf_counter() - t
        runs: dict[str, RunResult] = {}
        for v, (refs, system, plan) in prepared.items():
            t = _time.perf_counter()
            r = run_system(refs, plan, in_process)
            _metrics.evaluate_run(scenario, r)
            r.total_s = _time.perf_counter() - t + prep_s[v]
            runs[v] = r
        comps = _metrics.evaluate_comparisons(scenario, runs)
        passed = all(r.passed for r in runs.values()) and all(c.passed for c in comps)
        out = VariantsResult(scenario=scenario.name, variants=runs, comparisons=comps, passed=passed)
    if out_dir is not None:
        from . import outputs          # matplotlib, only when files are written
        outputs.write_outputs(scenario, out, Path(out_dir), plots=plots)
    return out
