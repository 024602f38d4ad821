"""Scenario files: parsing, validation and resolution against model descriptions.

A scenario is a TOML file that describes one co-simulation experiment: which FMUs take
part, how their variables are connected, timed events, what to record, a divergence
guard, metrics, pass/fail criteria, plots and optionally several variants of the same
system to compare. ``load_scenario`` parses the whole file into plain dataclasses
without loading any FMU; ``resolve_system`` then checks every variable reference
against each FMU's model description. Every problem is reported as a
:class:`ScenarioError` whose ``str()`` is one line naming the file and the key::

    scenarios/x.toml: connections[3].to: unknown variable 'position.p_q' (...)

Array entries are numbered from 0, as in ``connections[0]`` for the first
``[[connections]]`` table.

Schema (all times in seconds)::

    [scenario]            name, description, step_size > 0, stop_time > start_time,
                          start_time = 0, algorithm = "gauss-seidel" | "jacobi"
    [fmus.KEY]            fmu = model name (resolved by the caller's resolver) or a
                          path ending in .fmu (relative to the scenario file);
                          parameters = {var = value}: start values set before
                          initialization, typed by the model description;
                          files = {var = "path"}: String start values that are file
                          paths, relative to the scenario file, passed as absolute paths
    [[connections]]       from = "a.y", to = "b.u"   (one scalar Real connection), or
                          from = "a", to = "b", match = "name" with optional
                          prefix_from, prefix_to and exclude = [names]: every output
                          prefix_from+X of a connected to the input prefix_to+X of b
    [[events]]            time, set = {"fmu.var" = value}: inputs or tunable
                          parameters set at the communication point `time`
    [record]              signals = ["fmu.var", "fmu.*"]: recorded in addition to
                          every connection source and every signal used by the
                          abort guard, metrics and plots
    [abort]               signals, max_abs (optional): stop when a signal is
                          NaN/Inf or its magnitude exceeds max_abs
    [metrics.NAME]        kind, signals, minus, divide, reduce, window, threshold, wrap
                          (see quadfmu.orchestrator.metrics)
    [[criteria]]          name, metric, op, limit, variants (optional subset)
    [[plots]]             file, title, kind = time|xy|xyz, signals, minus, labels,
                          xlabel, ylabel, overlay, hline, invert = ["z"],
                          unwrap = true (time plots of angles)
    [variants.NAME]       label, description, fmus.KEY.fmu, fmus.KEY.parameters
    [[comparisons]]       name, metric, variant, op, against = [variant names]
    [summary]             metrics = [names] shown in the variant summary table
    [[agree]]             variables = ["a.p", "b.p"], note, rtol: values that should be
                          equal (as set or as the model descriptions' start values);
                          a run where they differ prints a note (not an error)
    [sweep]               a design of runs for ``quadfmu sweep``; read and validated by
                          quadfmu.orchestrator.sweep, ignored by a single run
"""
from __future__ import annotations

import difflib
import math
import re
try:
    import tomllib
except ModuleNotFoundError:      # Python 3.10
    import tomli as tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterable, Mapping

__all__ = [
    "ScenarioError",
    "Scenario",
    "FmuSpec",
    "ConnectionSpec",
    "EventSpec",
    "MetricSpec",
    "CriterionSpec",
    "PlotSpec",
    "VariantSpec",
    "AgreeSpec",
    "ComparisonSpec",
    "AbortSpec",
    "Variable",
    "ModelInfo",
    "ResolvedSystem",
    "load_scenario",
    "parse_scenario",
    "resolve_system",
    "METRIC_KINDS",
    "ALGORITHMS",
    "RESERVED_RESULT_KEYS",
]

ALGORITHMS = ("gauss-seidel", "jacobi")
METRIC_KINDS = ("rmse", "max", "min", "final", "mean", "settle_time", "integral", "max_abs",
                "change", "ratio", "slope")
COMPARISON_OPS = ("<=", "<", ">=", ">")
PLOT_KINDS = ("time", "xy", "xyz")
# Keys of metrics.json that a metric name may not take.
RESERVED_RESULT_KEYS = frozenset({
    "scenario", "description", "variant", "passed", "status", "message", "criteria",
    "wall_s", "total_s", "sim_s", "algorithm", "steps", "step_size", "start_time",
    "stop_time", "notes", "variants", "comparisons", "fmu_messages", "in_process",
    "failure", "signals", "metrics", "nonfinite", "order", "description", "scenario_notes",
})

_FMU_KEY_RE = re.compile(r"^[A-Za-z_][A-Za-z0-9_\-]*$")


class ScenarioError(Exception):
    """A problem in a scenario file, reported as one line naming file and key."""

    def __init__(self, file: str | Path | None, key: str | None, message: str):
        self.file = str(file) if file is not None else "<scenario>"
        self.key = key or ""
        self.message = message
        super().__init__(str(self))

    def __str__(self) -> str:
        msg = " ".join(self.message.split())  # always one line
        if self.key:
            return f"{self.file}: {self.key}: {msg}"
        return f"{self.file}: {msg}"


# --------------------------------------------------------------------------- dataclasses


@dataclass
class FmuSpec:
    """One FMU instance of the scenario; ``name`` is its key and instance name."""
    name: str
    fmu: str                       # model name or path ending in .fmu
    parameters: dict[str, Any]
    key: str                       # e.g. "fmus.plant" or "variants.x.fmus.plant"
    base_dir: Path                 # for relative .fmu paths
    files: frozenset[str] = frozenset()   # parameters given under files = {...}

    @property
    def is_path(self) -> bool:
        return self.fmu.lower().endswith(".fmu")

    @property
    def path(self) -> Path:
        p = Path(self.fmu).expanduser()
        return p if p.is_absolute() else (self.base_dir / p)


@dataclass
class ConnectionSpec:
    index: int
    from_fmu: str
    to_fmu: str
    from_var: str | None = None    # None for match = "name"
    to_var: str | None = None
    match: str | None = None
    prefix_from: str = ""
    prefix_to: str = ""
    exclude: tuple[str, ...] = ()

    @property
    def key(self) -> str:
        return f"connections[{self.index}]"


@dataclass
class EventSpec:
    index: int
    time: float
    sets: list[tuple[str, str, Any]]   # (fmu, variable, value) in file order

    @property
    def key(self) -> str:
        return f"events[{self.index}]"


@dataclass
class AbortSpec:
    signals: list[str]
    max_abs: float | None = None


@dataclass
class MetricSpec:
    name: str
    kind: str
    signals: list[str]
    minus: list[str | float] | None = None
    divide: str | float | None = None
    reduce: str | None = None
    window: tuple[float | None, float | None] = (None, None)   # None = start / end
    threshold: float | None = None
    wrap: bool = False

    @property
    def key(self) -> str:
        return f"metrics.{self.name}"

    def referenced_signals(self) -> list[str]:
        out = list(self.signals)
        out += [m for m in (self.minus or []) if isinstance(m, str)]
        if isinstance(self.divide, str):
            out.append(self.divide)
        return out


@dataclass
class CriterionSpec:
    index: int
    name: str
    metric: str
    op: str
    limit: float
    variants: list[str] | None = None

    @property
    def key(self) -> str:
        return f"criteria[{self.index}]"


@dataclass
class PlotSpec:
    index: int
    file: str
    kind: str = "time"
    title: str = ""
    signals: list[str] = field(default_factory=list)
    minus: list[str | float] | None = None
    labels: list[str] | None = None
    xlabel: str | None = None
    ylabel: str | None = None
    overlay: list[str] | None = None
    hline: list[str | float] | None = None
    invert: list[str] | None = None     # axes drawn inverted: "x", "y", "z"
    unwrap: bool = False                # angles: drawn unwrapped, on the branch of the overlay

    @property
    def key(self) -> str:
        return f"plots[{self.index}]"

    def referenced_signals(self) -> list[str]:
        out = list(self.signals)
        out += [m for m in (self.minus or []) if isinstance(m, str)]
        out += list(self.overlay or [])
        out += [m for m in (self.hline or []) if isinstance(m, str)]
        return out


@dataclass
class AgreeSpec:
    """Variables that should hold the same value (e.g. a plant's mass and the mass a
    controller assumes). A difference is reported as a note, not as an error."""
    index: int
    variables: list[str]
    note: str = ""
    rtol: float = 0.0

    @property
    def key(self) -> str:
        return f"agree[{self.index}]"


@dataclass
class VariantSpec:
    name: str
    label: str
    description: str
    fmus: dict[str, dict[str, Any]]   # fmu key -> {"fmu": str|None, "parameters": {...}}


@dataclass
class ComparisonSpec:
    index: int
    name: str
    metric: str
    variant: str
    op: str
    against: list[str]

    @property
    def key(self) -> str:
        return f"comparisons[{self.index}]"


@dataclass
class Scenario:
    path: Path | None
    file: str                      # the file name used in messages
    name: str
    description: str
    step_size: float
    stop_time: float
    start_time: float
    algorithm: str
    fmus: dict[str, FmuSpec]
    connections: list[ConnectionSpec]
    events: list[EventSpec]
    record: list[str]
    abort: AbortSpec | None
    metrics: dict[str, MetricSpec]
    criteria: list[CriterionSpec]
    plots: list[PlotSpec]
    variants: dict[str, VariantSpec]
    comparisons: list[ComparisonSpec]
    summary_metrics: list[str] | None
    agree: list[AgreeSpec] = field(default_factory=list)

    @property
    def n_steps(self) -> int:
        return int(round((self.stop_time - self.start_time) / self.step_size))

    def error(self, key: str, message: str) -> ScenarioError:
        return ScenarioError(self.file, key, message)

    def fmus_for_variant(self, variant: str | None) -> dict[str, FmuSpec]:
        """The FMU specs of the base system with a variant's replacements applied."""
        if variant is None:
            return dict(self.fmus)
        v = self.variants[variant]
        out: dict[str, FmuSpec] = {}
        for name, spec in self.fmus.items():
            override = v.fmus.get(name)
            if not override:
                out[name] = spec
                continue
            params = dict(spec.parameters)
            params.update(override.get("parameters", {}))
            files = (spec.files - set(override.get("parameters", {}))) | override.get("files", frozenset())
            fmu = override.get("fmu") or spec.fmu
            key = f"variants.{variant}.fmus.{name}" if override.get("fmu") else spec.key
            out[name] = FmuSpec(name=name, fmu=fmu, parameters=params, key=key,
                                base_dir=spec.base_dir, files=frozenset(files))
        return out


# --------------------------------------------------------------------------- TOML reading


_MISSING = object()


def _type_name(value: Any) -> str:
    if isinstance(value, bool):
        return "a boolean"
    if isinstance(value, int):
        return "an integer"
    if isinstance(value, float):
        return "a number"
    if isinstance(value, str):
        return "a string"
    if isinstance(value, list):
        return "an array"
    if isinstance(value, dict):
        return "a table"
    return f"a {type(value).__name__}"


def _is_number(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def _suggest(name: str, choices: Iterable[str]) -> str:
    choices = list(choices)
    close = difflib.get_close_matches(name, choices, n=3, cutoff=0.6)
    if close:
        return "did you mean " + ", ".join(repr(c) for c in close) + "?"
    if not choices:
        return "there are none"
    shown = ", ".join(choices[:40]) + (", ..." if len(choices) > 40 else "")
    return f"known: {shown}"


class _Table:
    """Typed access to one TOML table that reports unknown keys and wrong types."""

    def __init__(self, file: str, key: str, data: Any, what: str = "a table"):
        self.file = file
        self.key = key
        if not isinstance(data, dict):
            raise ScenarioError(file, key, f"expected {what}, got {_type_name(data)}")
        self.data = data
        self.used: set[str] = set()

    def sub(self, name: str) -> str:
        return f"{self.key}.{name}" if self.key else name

    def err(self, name: str | None, message: str) -> ScenarioError:
        return ScenarioError(self.file, self.sub(name) if name else self.key, message)

    def raw(self, name: str, default: Any = _MISSING) -> Any:
        self.used.add(name)
        if name in self.data:
            return self.data[name]
        if default is _MISSING:
            raise self.err(name, "required key is missing")
        return default

    def string(self, name: str, default: Any = _MISSING, choices: Iterable[str] | None = None) -> Any:
        v = self.raw(name, default)
        if name not in self.data:
            return v
        if not isinstance(v, str):
            raise self.err(name, f"expected a string, got {_type_name(v)}")
        if choices is not None and v not in choices:
            raise self.err(name, f"{v!r} is not one of " + ", ".join(repr(c) for c in choices))
        return v

    def number(self, name: str, default: Any = _MISSING, positive: bool = False,
               finite: bool = True) -> Any:
        v = self.raw(name, default)
        if name not in self.data:
            return v
        if not _is_number(v):
            raise self.err(name, f"expected a number, got {_type_name(v)}")
        v = float(v)
        if finite and not math.isfinite(v):
            raise self.err(name, f"must be finite, got {v}")
        if positive and not v > 0:
            raise self.err(name, f"must be > 0, got {v:g}")
        return v

    def boolean(self, name: str, default: Any = _MISSING) -> Any:
        v = self.raw(name, default)
        if name not in self.data:
            return v
        if not isinstance(v, bool):
            raise self.err(name, f"expected true or false, got {_type_name(v)}")
        return v

    def strings(self, name: str, default: Any = _MISSING, allow_single: bool = True,
                nonempty: bool = True) -> Any:
        v = self.raw(name, default)
        if name not in self.data:
            return v
        if isinstance(v, str) and allow_single:
            v = [v]
        if not isinstance(v, list):
            raise self.err(name, f"expected an array of strings, got {_type_name(v)}")
        for i, s in enumerate(v):
            if not isinstance(s, str):
                raise self.err(f"{name}[{i}]", f"expected a string, got {_type_name(s)}")
        if nonempty and not v:
            raise self.err(name, "must not be empty")
        return list(v)

    def strings_or_numbers(self, name: str, default: Any = _MISSING,
                           allow_single: bool = True) -> Any:
        v = self.raw(name, default)
        if name not in self.data:
            return v
        if (isinstance(v, str) or _is_number(v)) and allow_single:
            v = [v]
        if not isinstance(v, list):
            raise self.err(name, f"expected an array of signal names or numbers, got {_type_name(v)}")
        out: list[str | float] = []
        for i, s in enumerate(v):
            if isinstance(s, str):
                out.append(s)
            elif _is_number(s):
                out.append(float(s))
            else:
                raise self.err(f"{name}[{i}]", f"expected a signal name or a number, got {_type_name(s)}")
        if not out:
            raise self.err(name, "must not be empty")
        return out

    def table(self, name: str, default: Any = _MISSING) -> Any:
        v = self.raw(name, default)
        if name not in self.data:
            return v
        return _Table(self.file, self.sub(name), v)

    def array_of_tables(self, name: str) -> list["_Table"]:
        v = self.raw(name, [])
        if isinstance(v, dict):
            raise self.err(name, f"expected an array of tables ([[{self.sub(name)}]]), got a table")
        if not isinstance(v, list):
            raise self.err(name, f"expected an array of tables, got {_type_name(v)}")
        return [_Table(self.file, f"{self.sub(name)}[{i}]", item) for i, item in enumerate(v)]

    def done(self, allowed: Iterable[str] | None = None) -> None:
        allowed = list(allowed) if allowed is not None else sorted(self.used)
        for k in self.data:
            if k not in allowed:
                raise self.err(k, "unknown key (" + _suggest(k, allowed) + ")")


def _flatten(table: _Table, prefix: str = "") -> dict[str, tuple[Any, str]]:
    """Flatten nested tables to dotted names: {a = {b = 1}} -> {"a.b": (1, key)}.

    TOML reads the unquoted key ``a.b = 1`` as a nested table, so both spellings of a
    dotted variable name end up the same.
    """
    out: dict[str, tuple[Any, str]] = {}
    for k, v in table.data.items():
        if isinstance(v, dict):
            out.update(_flatten(_Table(table.file, table.sub(k), v), f"{prefix}{k}."))
        else:
            out[f"{prefix}{k}"] = (v, table.sub(k))
    return out


def _check_value(file: str, key: str, value: Any) -> Any:
    if isinstance(value, (bool, int, float, str)):
        return value
    raise ScenarioError(file, key, f"expected a number, boolean or string, got {_type_name(value)}")


def split_signal(name: str) -> tuple[str, str]:
    """Split "fmu.variable" at the first dot (variable names may contain dots)."""
    fmu, _, var = name.partition(".")
    return fmu, var


# --------------------------------------------------------------------------- parsing


def load_scenario(path: str | Path, display_name: str | None = None) -> Scenario:
    """Read and validate a scenario file (no FMU is loaded)."""
    path = Path(path)
    file = display_name or str(path)
    try:
        text = path.read_bytes()
    except FileNotFoundError:
        raise ScenarioError(file, None, "file not found") from None
    except OSError as e:
        raise ScenarioError(file, None, f"cannot read: {e.strerror or e}") from None
    try:
        data = tomllib.loads(text.decode("utf-8"))
    except UnicodeDecodeError as e:
        raise ScenarioError(file, None, f"not UTF-8 text: {e}") from None
    except tomllib.TOMLDecodeError as e:
        raise ScenarioError(file, None, f"TOML syntax error: {e}") from None
    return parse_scenario(data, file=file, base_dir=path.resolve().parent, path=path)


_TOP_KEYS = ("scenario", "fmus", "connections", "events", "record", "abort", "metrics",
             "criteria", "plots", "variants", "comparisons", "summary", "agree",
             "sweep")    # [sweep]: read and validated by quadfmu.orchestrator.sweep


def parse_scenario(data: Mapping[str, Any], file: str = "<scenario>",
                   base_dir: Path | None = None, path: Path | None = None) -> Scenario:
    """Validate a scenario given as the dictionary that tomllib returns."""
    base_dir = base_dir or Path.cwd()
    top = _Table(file, "", dict(data))
    top.done(_TOP_KEYS)

    # [scenario]
    sc = top.table("scenario")
    default_name = path.stem if path is not None else "scenario"
    name = sc.string("name", default_name)
    if not name.strip() or "/" in name or "\\" in name:
        raise sc.err("name", f"must be a non-empty name without slashes, got {name!r}")
    description = sc.string("description", "")
    step = sc.number("step_size", positive=True)
    stop = sc.number("stop_time", positive=True)
    start = sc.number("start_time", 0.0)
    if start < 0:
        raise sc.err("start_time", f"must be >= 0, got {start:g}")
    if not stop > start:
        raise sc.err("stop_time", f"must be greater than start_time ({start:g}), got {stop:g}")
    n = (stop - start) / step
    if abs(n - round(n)) > 1e-6 * max(1.0, n):
        raise sc.err("stop_time", f"stop_time - start_time ({stop - start:g}) is not a whole "
                                  f"number of steps of step_size {step:g}")
    algorithm = sc.string("algorithm", "gauss-seidel", choices=ALGORITHMS)
    sc.done(("name", "description", "step_size", "stop_time", "start_time", "algorithm"))

    # [fmus]
    fmus_t = top.table("fmus")
    if not fmus_t.data:
        raise fmus_t.err(None, "at least one FMU is required")
    fmus: dict[str, FmuSpec] = {}
    for key in fmus_t.data:
        ft = fmus_t.table(key)
        if not _FMU_KEY_RE.match(key):
            raise ft.err(None, "FMU keys must be names of letters, digits, '_' or '-' "
                               "starting with a letter or '_'")
        fmus[key] = _parse_fmu(ft, key, base_dir)
    fmus_t.done(list(fmus))

    def check_fmu(key: str, fmu: str) -> None:
        if fmu not in fmus:
            raise ScenarioError(file, key, f"unknown FMU {fmu!r} ({_suggest(fmu, fmus)})")

    def check_signal(key: str, sig: str, wildcard: bool = False) -> None:
        f, v = split_signal(sig)
        if not v:
            raise ScenarioError(file, key, f"expected a signal 'fmu.variable', got {sig!r}")
        check_fmu(key, f)
        if v == "*" and not wildcard:
            raise ScenarioError(file, key, f"'{sig}': a wildcard is only allowed in [record] signals")

    # [[connections]]
    connections: list[ConnectionSpec] = []
    for i, ct in enumerate(top.array_of_tables("connections")):
        src = ct.string("from")
        dst = ct.string("to")
        match = ct.string("match", None, choices=("name",))
        if match is None:
            for k, s in (("from", src), ("to", dst)):
                f, v = split_signal(s)
                if not v:
                    raise ct.err(k, f"expected 'fmu.variable', got {s!r} "
                                    "(connect whole FMUs with match = \"name\")")
                check_fmu(ct.sub(k), f)
            ct.done(("from", "to"))
            (ff, fv), (tf, tv) = split_signal(src), split_signal(dst)
            connections.append(ConnectionSpec(i, ff, tf, fv, tv))
        else:
            for k, s in (("from", src), ("to", dst)):
                if "." in s:
                    raise ct.err(k, f"with match = \"name\" give an FMU name, got {s!r}")
                check_fmu(ct.sub(k), s)
            pf = ct.string("prefix_from", "")
            pt = ct.string("prefix_to", "")
            exclude = ct.strings("exclude", [], nonempty=False)
            ct.done(("from", "to", "match", "prefix_from", "prefix_to", "exclude"))
            connections.append(ConnectionSpec(i, src, dst, None, None, match, pf, pt, tuple(exclude)))

    # [[events]]
    events: list[EventSpec] = []
    for i, et in enumerate(top.array_of_tables("events")):
        t = et.number("time")
        tol = step * 1e-3
        if t < start - tol or t > stop + tol:
            raise et.err("time", f"{t:g} s is outside the run [{start:g}, {stop:g}] s")
        st = et.table("set")
        if not st.data:
            raise st.err(None, "must set at least one variable")
        sets = []
        for sig, (value, vkey) in _flatten(st).items():
            check_signal(vkey, sig)
            f, v = split_signal(sig)
            sets.append((f, v, _check_value(file, vkey, value)))
        et.done(("time", "set"))
        events.append(EventSpec(i, t, sets))

    # [record]
    record: list[str] = []
    if "record" in top.data:
        rt = top.table("record")
        record = rt.strings("signals", [], nonempty=False)
        for j, s in enumerate(record):
            check_signal(rt.sub(f"signals[{j}]"), s, wildcard=True)
        rt.done(("signals",))
    else:
        top.used.add("record")

    # [abort]
    abort = None
    if "abort" in top.data:
        at = top.table("abort")
        sigs = at.strings("signals")
        for j, s in enumerate(sigs):
            check_signal(at.sub(f"signals[{j}]"), s)
        max_abs = at.number("max_abs", None, positive=True, finite=False)
        at.done(("signals", "max_abs"))
        abort = AbortSpec(sigs, max_abs)

    # [metrics]
    metrics: dict[str, MetricSpec] = {}
    if "metrics" in top.data:
        mt = top.table("metrics")
        for mname in mt.data:
            m = _parse_metric(mt.table(mname), mname, start, stop, step)
            if mname in RESERVED_RESULT_KEYS:
                raise mt.err(mname, f"{mname!r} is a reserved key of metrics.json; choose another name")
            for j, s in enumerate(m.referenced_signals()):
                check_signal(f"metrics.{mname}", s)
            metrics[mname] = m
        mt.done(list(metrics))

    # [variants]
    variants: dict[str, VariantSpec] = {}
    if "variants" in top.data:
        vt = top.table("variants")
        if not vt.data:
            raise vt.err(None, "define at least one variant or leave the table out")
        for vname in vt.data:
            variants[vname] = _parse_variant(vt.table(vname), vname, fmus, base_dir)
        vt.done(list(variants))

    # [[criteria]]
    criteria: list[CriterionSpec] = []
    for i, ct in enumerate(top.array_of_tables("criteria")):
        metric = ct.string("metric")
        if metric not in metrics:
            raise ct.err("metric", f"unknown metric {metric!r} ({_suggest(metric, metrics)})")
        cname = ct.string("name", metric)
        op = ct.string("op", choices=COMPARISON_OPS)
        limit = ct.number("limit", finite=False)
        if math.isnan(limit):
            raise ct.err("limit", "must be a number, got nan")
        cv = ct.strings("variants", None)
        if cv is not None:
            if not variants:
                raise ct.err("variants", "the scenario has no [variants]")
            for j, v in enumerate(cv):
                if v not in variants:
                    raise ct.err(f"variants[{j}]", f"unknown variant {v!r} ({_suggest(v, variants)})")
        ct.done(("name", "metric", "op", "limit", "variants"))
        criteria.append(CriterionSpec(i, cname, metric, op, limit, cv))
    names = [c.name for c in criteria]
    for c in criteria:
        if names.count(c.name) > 1:
            raise ScenarioError(file, f"{c.key}.name", f"criterion name {c.name!r} is used twice")

    # [[plots]]
    plots: list[PlotSpec] = []
    for i, pt in enumerate(top.array_of_tables("plots")):
        p = _parse_plot(pt, i)
        for s in p.referenced_signals():
            check_signal(pt.key, s)
        plots.append(p)
    files = [p.file for p in plots]
    for p in plots:
        if files.count(p.file) > 1:
            raise ScenarioError(file, f"{p.key}.file", f"plot file {p.file!r} is used twice")

    # [[comparisons]]
    comparisons: list[ComparisonSpec] = []
    for i, ct in enumerate(top.array_of_tables("comparisons")):
        if not variants:
            raise ct.err(None, "comparisons need [variants]")
        metric = ct.string("metric")
        if metric not in metrics:
            raise ct.err("metric", f"unknown metric {metric!r} ({_suggest(metric, metrics)})")
        variant = ct.string("variant")
        if variant not in variants:
            raise ct.err("variant", f"unknown variant {variant!r} ({_suggest(variant, variants)})")
        op = ct.string("op", choices=COMPARISON_OPS)
        against = ct.strings("against")
        for j, v in enumerate(against):
            if v not in variants:
                raise ct.err(f"against[{j}]", f"unknown variant {v!r} ({_suggest(v, variants)})")
            if v == variant:
                raise ct.err(f"against[{j}]", f"a variant cannot be compared with itself ({v!r})")
        cname = ct.string("name", f"{variant} {metric} {op} {', '.join(against)}")
        ct.done(("name", "metric", "variant", "op", "against"))
        comparisons.append(ComparisonSpec(i, cname, metric, variant, op, against))

    # [summary]
    summary_metrics = None
    if "summary" in top.data:
        st = top.table("summary")
        summary_metrics = st.strings("metrics", None)
        for j, m in enumerate(summary_metrics or []):
            if m not in metrics:
                raise st.err(f"metrics[{j}]", f"unknown metric {m!r} ({_suggest(m, metrics)})")
        st.done(("metrics",))

    # [[agree]]
    agree: list[AgreeSpec] = []
    for i, at in enumerate(top.array_of_tables("agree")):
        variables = at.strings("variables")
        if len(variables) < 2:
            raise at.err("variables", f"needs two or more variables, got {len(variables)}")
        for j, s in enumerate(variables):
            check_signal(at.sub(f"variables[{j}]"), s)
        note = at.string("note", "")
        rtol = at.number("rtol", 0.0)
        if rtol < 0:
            raise at.err("rtol", f"must be >= 0, got {rtol:g}")
        at.done(("variables", "note", "rtol"))
        agree.append(AgreeSpec(i, variables, note, rtol))

    return Scenario(path=path, file=file, name=name, description=description,
                    step_size=step, stop_time=stop, start_time=start, algorithm=algorithm,
                    fmus=fmus, connections=connections, events=events, record=record,
                    abort=abort, metrics=metrics, criteria=criteria, plots=plots,
                    variants=variants, comparisons=comparisons,
                    summary_metrics=summary_metrics, agree=agree)


def _parse_fmu(ft: _Table, key: str, base_dir: Path) -> FmuSpec:
    fmu = ft.string("fmu")
    if not fmu.strip():
        raise ft.err("fmu", "must name a model or an .fmu file")
    params = _parse_parameters(ft)
    files = _parse_files(ft, base_dir, params)
    ft.done(("fmu", "parameters", "files"))
    return FmuSpec(name=key, fmu=fmu, parameters=params, key=ft.key, base_dir=base_dir,
                   files=frozenset(files))


def _parse_files(ft: _Table, base_dir: Path, params: dict[str, Any]) -> list[str]:
    """``files = {var = "path"}``: String values that name files. A relative path is taken
    relative to the scenario file's folder; the FMU gets the absolute path (it reads the
    file itself, and reports a missing or malformed one as an invalid parameter)."""
    names: list[str] = []
    if "files" in ft.data:
        fl = ft.table("files")
        for name, (value, vkey) in _flatten(fl).items():
            if not isinstance(value, str) or not value.strip():
                raise ScenarioError(ft.file, vkey, f"expected a file path (a string), got "
                                                   f"{_type_name(value) if not isinstance(value, str) else 'an empty string'}")
            if name in params:
                raise ScenarioError(ft.file, vkey, f"{name!r} is also given under parameters")
            p = Path(value).expanduser()
            params[name] = str(p if p.is_absolute() else (base_dir / p).resolve())
            names.append(name)
    return names


def _parse_parameters(ft: _Table) -> dict[str, Any]:
    params: dict[str, Any] = {}
    if "parameters" in ft.data:
        pt = ft.table("parameters")
        for name, (value, vkey) in _flatten(pt).items():
            params[name] = _check_value(ft.file, vkey, value)
    return params


def _parse_window(mt: _Table, start: float, stop: float, step: float) -> tuple[float | None, float | None]:
    v = mt.raw("window", None)
    if v is None:
        return (None, None)
    if not isinstance(v, list) or len(v) != 2:
        raise mt.err("window", "expected [t0, t1] with numbers, \"start\" or \"end\"")
    out: list[float | None] = []
    for j, (x, word) in enumerate(zip(v, ("start", "end"))):
        if isinstance(x, str):
            if x not in ("start", "end"):
                raise mt.err(f"window[{j}]", f"expected a number, \"start\" or \"end\", got {x!r}")
            out.append(None if x == word else (start if x == "start" else stop))
        elif _is_number(x):
            x = float(x)
            tol = step * 1e-3
            if not (start - tol <= x <= stop + tol):
                raise mt.err(f"window[{j}]", f"{x:g} s is outside the run [{start:g}, {stop:g}] s")
            out.append(x)
        else:
            raise mt.err(f"window[{j}]", f"expected a number, \"start\" or \"end\", got {_type_name(x)}")
    t0 = start if out[0] is None else out[0]
    t1 = stop if out[1] is None else out[1]
    if not t1 > t0:
        raise mt.err("window", f"the window end ({t1:g}) must be after its start ({t0:g})")
    return (out[0], out[1])


def _parse_metric(mt: _Table, name: str, start: float, stop: float, step: float) -> MetricSpec:
    kind = mt.string("kind", choices=METRIC_KINDS)
    signals = mt.strings("signals")
    minus = mt.strings_or_numbers("minus", None)
    if minus is not None and len(minus) != len(signals):
        raise mt.err("minus", f"has {len(minus)} entries for {len(signals)} signals")
    divide = mt.raw("divide", None)
    if divide is not None and not (isinstance(divide, str) or _is_number(divide)):
        raise mt.err("divide", f"expected a signal name or a number, got {_type_name(divide)}")
    if _is_number(divide):
        divide = float(divide)
        if divide == 0.0:
            raise mt.err("divide", "cannot divide by zero")
    reduce = mt.string("reduce", None, choices=("norm", "angle"))
    if reduce == "norm" and len(signals) < 2:
        raise mt.err("reduce", "needs two or more signals")
    if reduce == "angle" and len(signals) != 2:
        raise mt.err("reduce", f"\"angle\" needs two signals (the vector's components), got {len(signals)}")
    window = _parse_window(mt, start, stop, step)
    threshold = mt.number("threshold", None)
    if kind == "settle_time":
        if threshold is None:
            raise mt.err("threshold", "required key is missing (kind = \"settle_time\")")
        if not threshold > 0:
            raise mt.err("threshold", f"must be > 0, got {threshold:g}")
    elif threshold is not None:
        raise mt.err("threshold", f"only used by kind = \"settle_time\", not {kind!r}")
    wrap = mt.boolean("wrap", False)
    mt.done(("kind", "signals", "minus", "divide", "reduce", "window", "threshold", "wrap"))
    return MetricSpec(name=name, kind=kind, signals=signals, minus=minus, divide=divide,
                      reduce=reduce, window=window, threshold=threshold, wrap=wrap)


def _parse_plot(pt: _Table, index: int) -> PlotSpec:
    file = pt.string("file")
    if not file.lower().endswith(".png"):
        raise pt.err("file", f"must end with .png, got {file!r}")
    fp = Path(file)
    if fp.is_absolute() or ".." in fp.parts:
        raise pt.err("file", f"must be a relative path inside the output folder, got {file!r}")
    kind = pt.string("kind", "time", choices=PLOT_KINDS)
    title = pt.string("title", "")
    signals = pt.strings("signals")
    need = {"xy": 2, "xyz": 3}.get(kind)
    if need and len(signals) != need:
        raise pt.err("signals", f"a {kind!r} plot needs {need} signals, got {len(signals)}")
    minus = pt.strings_or_numbers("minus", None)
    if minus is not None and len(minus) != len(signals):
        raise pt.err("minus", f"has {len(minus)} entries for {len(signals)} signals")
    labels = pt.strings("labels", None)
    if labels is not None and kind == "time" and len(labels) != len(signals):
        raise pt.err("labels", f"has {len(labels)} entries for {len(signals)} signals")
    xlabel = pt.string("xlabel", None)
    ylabel = pt.string("ylabel", None)
    overlay = pt.strings("overlay", None)
    if overlay is not None and len(overlay) != len(signals):
        raise pt.err("overlay", f"has {len(overlay)} entries for {len(signals)} signals")
    hline = pt.strings_or_numbers("hline", None)
    if hline is not None and kind != "time":
        raise pt.err("hline", "only used by kind = \"time\" plots")
    invert = pt.strings("invert", None)
    allowed = ("x", "y", "z") if kind == "xyz" else ("x", "y")
    for j, a in enumerate(invert or []):
        if a not in allowed:
            raise pt.err(f"invert[{j}]", f"{a!r} is not one of " + ", ".join(repr(x) for x in allowed))
    unwrap = pt.boolean("unwrap", False)
    if unwrap and kind != "time":
        raise pt.err("unwrap", "only used by kind = \"time\" plots")
    pt.done(("file", "kind", "title", "signals", "minus", "labels", "xlabel", "ylabel",
             "overlay", "hline", "invert", "unwrap"))
    return PlotSpec(index=index, file=file, kind=kind, title=title, signals=signals,
                    minus=minus, labels=labels, xlabel=xlabel, ylabel=ylabel,
                    overlay=overlay, hline=hline, invert=invert, unwrap=unwrap)


def _parse_variant(vt: _Table, name: str, fmus: Mapping[str, FmuSpec], base_dir: Path) -> VariantSpec:
    label = vt.string("label", name)
    description = vt.string("description", "")
    out: dict[str, dict[str, Any]] = {}
    if "fmus" in vt.data:
        ft = vt.table("fmus")
        for key in ft.data:
            if key not in fmus:
                raise ft.err(key, f"unknown FMU {key!r} ({_suggest(key, fmus)}); "
                                  "a variant can only change FMUs of [fmus]")
            one = ft.table(key)
            entry: dict[str, Any] = {}
            fmu = one.string("fmu", None)
            if fmu is not None:
                if not fmu.strip():
                    raise one.err("fmu", "must name a model or an .fmu file")
                entry["fmu"] = fmu
            entry["parameters"] = _parse_parameters(one)
            entry["files"] = frozenset(_parse_files(one, base_dir, entry["parameters"]))
            one.done(("fmu", "parameters", "files"))
            out[key] = entry
        ft.done(list(out))
    vt.done(("label", "description", "fmus"))
    return VariantSpec(name=name, label=label, description=description, fmus=out)


# --------------------------------------------------------------------------- model info


@dataclass(frozen=True)
class Variable:
    name: str
    vr: int
    type: str              # Real | Integer | Boolean | String | Enumeration
    causality: str         # parameter | calculatedParameter | input | output | local | independent
    variability: str       # constant | fixed | tunable | discrete | continuous
    index: int             # 1-based position in ModelVariables
    description: str = ""
    start: str | None = None   # the start value as written in the model description


@dataclass
class ModelInfo:
    """What the orchestrator needs from a modelDescription."""
    model_name: str
    guid: str
    model_identifier: str
    variables: dict[str, Variable]
    # output name -> names of the variables it depends on; None = all inputs (FMI 2.0
    # rule for a missing dependencies attribute)
    dependencies: dict[str, tuple[str, ...] | None]

    @classmethod
    def from_fmpy(cls, md: Any) -> "ModelInfo":
        variables: dict[str, Variable] = {}
        index_of: dict[int, str] = {}
        for i, v in enumerate(md.modelVariables):
            variables[v.name] = Variable(
                name=v.name, vr=int(v.valueReference), type=v.type,
                causality=v.causality or "local", variability=v.variability or "continuous",
                index=i + 1, description=v.description or "",
                start=None if v.start is None else str(v.start))
            index_of[id(v)] = v.name
        deps: dict[str, tuple[str, ...] | None] = {}
        for u in md.outputs:
            if u.dependencies is None:
                deps[u.variable.name] = None
            else:
                deps[u.variable.name] = tuple(d.name for d in u.dependencies)
        for v in variables.values():
            if v.causality == "output" and v.name not in deps:
                deps[v.name] = None
        ident = md.coSimulation.modelIdentifier if md.coSimulation is not None else md.modelName
        return cls(model_name=md.modelName, guid=md.guid, model_identifier=ident,
                   variables=variables, dependencies=deps)

    def names(self, causality: str, type_: str | None = None) -> list[str]:
        return [v.name for v in self.variables.values()
                if v.causality == causality and (type_ is None or v.type == type_)]

    @property
    def inputs(self) -> list[str]:
        return self.names("input")

    @property
    def outputs(self) -> list[str]:
        return self.names("output")

    def has_feedthrough(self, output: str) -> bool:
        """True when the output depends directly on at least one input."""
        deps = self.dependencies.get(output)
        if deps is None:
            return bool(self.inputs)
        return any(self.variables[d].causality == "input" for d in deps if d in self.variables)


# --------------------------------------------------------------------------- resolution


@dataclass
class Link:
    """One resolved scalar Real connection."""
    key: str                   # connections[i]
    src: Variable
    src_fmu: str
    dst: Variable
    dst_fmu: str
    feedthrough: bool          # the source output depends directly on an input


@dataclass
class ResolvedSystem:
    scenario: Scenario
    variant: str | None
    fmus: dict[str, FmuSpec]
    infos: dict[str, ModelInfo]
    links: list[Link]
    parameters: dict[str, list[tuple[Variable, Any]]]     # fmu -> typed start values
    events: list[tuple[int, float, list[tuple[str, Variable, Any]]]]   # (index, time, sets)
    recorded: list[str]            # "fmu.var" in buffer order (grouped by FMU)
    record_vars: dict[str, list[Variable]]   # fmu -> Real variables read after each step
    notes: list[str] = field(default_factory=list)   # [[agree]] entries whose values differ


def _typed_value(file: str, key: str, var: Variable, value: Any, fmu: str) -> Any:
    t = var.type
    where = f"'{fmu}.{var.name}' is {t}"
    if t == "Real":
        if not _is_number(value):
            raise ScenarioError(file, key, f"{where}: expected a number, got {_type_name(value)}")
        return float(value)
    if t in ("Integer", "Enumeration"):
        if isinstance(value, bool) or not isinstance(value, int):
            if isinstance(value, float) and value.is_integer():
                return int(value)
            raise ScenarioError(file, key, f"{where}: expected an integer, got {_type_name(value)}")
        if not -2**31 <= value < 2**31:
            raise ScenarioError(file, key, f"{where}: {value} does not fit a 32-bit integer")
        return value
    if t == "Boolean":
        if not isinstance(value, bool):
            raise ScenarioError(file, key, f"{where}: expected true or false, got {_type_name(value)}")
        return value
    if t == "String":
        if not isinstance(value, str):
            raise ScenarioError(file, key, f"{where}: expected a string, got {_type_name(value)}")
        return value
    raise ScenarioError(file, key, f"{where}: variables of this type are not supported")


def _unknown_variable(file: str, key: str, fmu: str, var: str, info: ModelInfo,
                      causality: str | Iterable[str] | None, where: str) -> ScenarioError:
    if isinstance(causality, str):
        causality = (causality,)
    pool = [v.name for v in info.variables.values()
            if causality is None or v.causality in causality]
    kinds = "variables" if causality is None else "/".join(c + "s" for c in causality)
    close = difflib.get_close_matches(var, pool, n=3, cutoff=0.6)
    if close:
        hint = "did you mean " + ", ".join(repr(c) for c in close) + "?"
    else:
        shown = ", ".join(pool[:40]) + (", ..." if len(pool) > 40 else "")
        hint = f"FMU '{fmu}' has {kinds}: {shown or 'none'}"
    return ScenarioError(file, key, f"unknown variable '{fmu}.{var}'{where} ({hint})")


def resolve_system(scenario: Scenario, infos: Mapping[str, ModelInfo],
                   variant: str | None = None,
                   fmus: Mapping[str, FmuSpec] | None = None) -> ResolvedSystem:
    """Check every variable reference against the FMUs' model descriptions."""
    file = scenario.file
    fmus = dict(fmus) if fmus is not None else scenario.fmus_for_variant(variant)
    where = f" in variant '{variant}'" if variant else ""

    def lookup(key: str, fmu: str, var: str, causality: Iterable[str] | None) -> Variable:
        info = infos[fmu]
        v = info.variables.get(var)
        if v is None:
            raise _unknown_variable(file, key, fmu, var, info, causality, where)
        return v

    def article(word: str) -> str:
        return ("an " if word[0] in "aeiou" else "a ") + word

    # parameters
    parameters: dict[str, list[tuple[Variable, Any]]] = {}
    for name, spec in fmus.items():
        out = []
        for pname, value in spec.parameters.items():
            group = "files" if pname in spec.files else "parameters"
            key = f"fmus.{name}.{group}.{pname}"
            if variant and pname in scenario.variants[variant].fmus.get(name, {}).get("parameters", {}):
                key = f"variants.{variant}.fmus.{name}.{group}.{pname}"
            v = lookup(key, name, pname, ("parameter", "input"))
            if v.causality not in ("parameter", "input"):
                raise ScenarioError(file, key, f"'{name}.{pname}' is {article(v.causality)}{where}; "
                                               "only parameters and inputs can be given start values")
            if v.variability == "constant":
                raise ScenarioError(file, key, f"'{name}.{pname}' is a constant{where}")
            out.append((v, _typed_value(file, key, v, value, name)))
        parameters[name] = out

    # connections
    links: list[Link] = []
    into: dict[tuple[str, str], Link] = {}

    def add_link(key: str, sf: str, sv: Variable, tf: str, tv: Variable) -> None:
        for fmu, var, side, want in ((sf, sv, "from", "output"), (tf, tv, "to", "input")):
            if var.causality != want:
                raise ScenarioError(file, f"{key}.{side}",
                                    f"'{fmu}.{var.name}' is {article(var.causality)}{where}; "
                                    "connections go from an output to an input")
        for fmu, var, side in ((sf, sv, "from"), (tf, tv, "to")):
            if var.type != "Real":
                raise ScenarioError(file, f"{key}.{side}",
                                    f"'{fmu}.{var.name}' is {var.type}{where}; only Real variables can be "
                                    "connected (set Integer/Boolean variables with parameters or events)")
        prev = into.get((tf, tv.name))
        if prev is not None:
            raise ScenarioError(file, f"{key}.to",
                                f"input '{tf}.{tv.name}' is already connected from "
                                f"'{prev.src_fmu}.{prev.src.name}' ({prev.key})")
        link = Link(key=key, src=sv, src_fmu=sf, dst=tv, dst_fmu=tf,
                    feedthrough=infos[sf].has_feedthrough(sv.name))
        into[(tf, tv.name)] = link
        links.append(link)

    for c in scenario.connections:
        if c.match is None:
            sv = lookup(f"{c.key}.from", c.from_fmu, c.from_var, ("output",))
            tv = lookup(f"{c.key}.to", c.to_fmu, c.to_var, ("input",))
            add_link(c.key, c.from_fmu, sv, c.to_fmu, tv)
            continue
        src_info, dst_info = infos[c.from_fmu], infos[c.to_fmu]
        inputs = set(dst_info.inputs)
        outputs = set(src_info.outputs)
        for j, ex in enumerate(c.exclude):
            if ex not in inputs and ex not in outputs:
                raise ScenarioError(file, f"{c.key}.exclude[{j}]",
                                    f"{ex!r} is neither an output of '{c.from_fmu}' nor an input "
                                    f"of '{c.to_fmu}'{where}")
        pairs = []
        for out in src_info.outputs:
            if not out.startswith(c.prefix_from):
                continue
            target = c.prefix_to + out[len(c.prefix_from):]
            if target in inputs and out not in c.exclude and target not in c.exclude:
                pairs.append((out, target))
        if not pairs:
            raise ScenarioError(file, c.key, f"no output of '{c.from_fmu}' matches an input of "
                                             f"'{c.to_fmu}' by name{where}")
        for out, target in pairs:
            add_link(c.key, c.from_fmu, src_info.variables[out], c.to_fmu, dst_info.variables[target])

    # events
    events = []
    for e in scenario.events:
        sets = []
        for fmu, var, value in e.sets:
            key = f"{e.key}.set.{fmu}.{var}"
            v = lookup(key, fmu, var, ("input", "parameter"))
            if v.causality == "input":
                link = into.get((fmu, var))
                if link is not None:
                    raise ScenarioError(file, key, f"input '{fmu}.{var}' is connected from "
                                                   f"'{link.src_fmu}.{link.src.name}' ({link.key}); "
                                                   "an event cannot set it")
            elif v.causality == "parameter":
                if v.variability != "tunable":
                    raise ScenarioError(file, key, f"parameter '{fmu}.{var}' is {v.variability}{where}; "
                                                   "only tunable parameters can change during the run")
            else:
                raise ScenarioError(file, key, f"'{fmu}.{var}' is {article(v.causality)}{where}; "
                                               "events set inputs or tunable parameters")
            sets.append((fmu, v, _typed_value(file, key, v, value, fmu)))
        events.append((e.index, e.time, sets))

    # recorded signals, grouped per FMU in model-description order
    wanted: dict[str, set[str]] = {name: set() for name in fmus}
    for link in links:
        wanted[link.src_fmu].add(link.src.name)

    def want(key: str, sig: str, wildcard: bool = False) -> None:
        fmu, var = split_signal(sig)
        info = infos[fmu]
        if wildcard and var == "*":
            wanted[fmu].update(info.names("output", "Real"))
            return
        v = lookup(key, fmu, var, None)
        if v.type != "Real":
            raise ScenarioError(file, key, f"'{sig}' is {v.type}{where}; only Real variables are recorded")
        wanted[fmu].add(var)

    for j, s in enumerate(scenario.record):
        want(f"record.signals[{j}]", s, wildcard=True)
    if scenario.abort is not None:
        for j, s in enumerate(scenario.abort.signals):
            want(f"abort.signals[{j}]", s)
    for m in scenario.metrics.values():
        for s in m.referenced_signals():
            want(m.key, s)
    for p in scenario.plots:
        for s in p.referenced_signals():
            want(p.key, s)

    record_vars: dict[str, list[Variable]] = {}
    recorded: list[str] = []
    for name in fmus:
        vs = sorted((infos[name].variables[v] for v in wanted[name]), key=lambda v: v.index)
        record_vars[name] = vs
        recorded += [f"{name}.{v.name}" for v in vs]

    # [[agree]]: the value each variable starts with (as set here, else its start value)
    notes = []
    for a in scenario.agree:
        values = []
        for j, sig in enumerate(a.variables):
            fmu, var = split_signal(sig)
            v = lookup(f"{a.key}.variables[{j}]", fmu, var, None)
            given = [x for w, x in parameters[fmu] if w.name == var]
            if given:
                values.append(given[-1])
            elif v.start is not None:
                values.append(_start_value(v))
            else:
                raise ScenarioError(file, f"{a.key}.variables[{j}]",
                                    f"'{sig}' has no start value{where} and the scenario sets none")
        if not _agree(values, a.rtol):
            parts = [f"{sig} = {_show(x)}" for sig, x in zip(a.variables, values)]
            shown = ", ".join(parts[:-1]) + " and " + parts[-1]
            notes.append(f"{shown} differ ({a.key}){': ' + a.note if a.note else ''}")

    return ResolvedSystem(scenario=scenario, variant=variant, fmus=fmus, infos=dict(infos),
                          links=links, parameters=parameters, events=events,
                          recorded=recorded, record_vars=record_vars, notes=notes)


def _start_value(v: Variable) -> Any:
    """A start value of the model description in its Python type."""
    text = v.start or ""
    if v.type == "Real":
        try:
            return float(text)
        except ValueError:
            return text
    if v.type in ("Integer", "Enumeration"):
        try:
            return int(text)
        except ValueError:
            return text
    if v.type == "Boolean":
        return text.strip().lower() in ("true", "1")
    return text


def _agree(values: list[Any], rtol: float) -> bool:
    first = values[0]
    for x in values[1:]:
        if _is_number(first) and _is_number(x):
            if not abs(float(x) - float(first)) <= rtol * max(abs(float(x)), abs(float(first))):
                return False
        elif x != first:
            return False
    return True


def _show(x: Any) -> str:
    return f"{x:g}" if isinstance(x, float) else repr(x) if isinstance(x, str) else str(x)
