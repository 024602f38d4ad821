"""Reading scenario files: TOML, validated key by key into the dataclasses of
:mod:`quadfmu.orchestrator.schema`. Every problem is a :class:`ScenarioError` whose
``str()`` is one line naming the file and the key; array entries are numbered from 0."""
from __future__ import annotations

import copy
import difflib
import math
try:
    import tomllib
except ModuleNotFoundError:      # Python 3.10
    import tomli as tomllib
from pathlib import Path
from typing import Any, Iterable, Mapping, NamedTuple, Sequence

from .schema import (_FMU_KEY_RE, ALGORITHMS, CLAIM_ROLES, COMPARISON_OPS, METRIC_KINDS, PLOT_KINDS,
                     RESERVED_RESULT_KEYS, AbortSpec, AgreeSpec, ClaimSpec, ComparisonSpec, ConnectionSpec,
                     CriterionSpec, EventSpec, FmuSpec, MetricSpec, PlotSpec, ScenarioSpec,
                     ScenarioError, SystemSpec, VariantSpec, split_signal)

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


def _refuse_repeats(file: Path, specs: Sequence[Any], attr: str, what: str) -> None:
    """Refuse a second spec whose `attr` (a criterion's name, a plot's file) repeats an earlier one."""
    seen: set[Any] = set()
    for spec in specs:
        value = getattr(spec, attr)
        if value in seen:
            raise ScenarioError(file, f"{spec.key}.{attr}", f"{what} {value!r} is used twice")
        seen.add(value)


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

    def known(self, name: str, pool: Iterable[str], what: str) -> str:
        """The string ``name``, which must name one of ``pool`` (a metric, a variant)."""
        v = self.string(name)
        self.check_known(name, v, pool, what)
        return v

    def check_known(self, key: str, value: str, pool: Iterable[str], what: str) -> None:
        if value not in pool:
            raise self.err(key, f"unknown {what} {value!r} ({_suggest(value, pool)})")

    def all_known(self, name: str, values: Iterable[str], pool: Iterable[str], what: str) -> None:
        for j, v in enumerate(values):
            self.check_known(f"{name}[{j}]", v, pool, what)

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


# --------------------------------------------------------------------------- parsing


def _read_toml(path: Path, file: str) -> dict[str, Any]:
    try:
        text = path.read_bytes()
    except FileNotFoundError:
        raise ScenarioError(file, None, "file not found") from None
    except OSError as e:
        raise ScenarioError(file, None, f"cannot read: {e.strerror or e}") from None
    try:
        return tomllib.loads(text.decode("utf-8"))
    except UnicodeDecodeError as e:
        raise ScenarioError(file, None, f"not UTF-8 text: {e}") from None
    except tomllib.TOMLDecodeError as e:
        raise ScenarioError(file, None, f"TOML syntax error: {e}") from None


#: arrays of tables that a scenario extending another merges entry by entry, by this key
KEYED_ARRAYS = {"plots": "file", "criteria": "name", "comparisons": "name", "agree": "variables",
                "claims": "name"}


def _absolute_paths(data: dict[str, Any], folder: Path) -> None:
    """Relative file paths of a base scenario (an .fmu file, ``files`` values) made absolute
    from its own folder, before another file's keys are merged into it."""
    def fix_fmus(fmus: Any) -> None:
        if not isinstance(fmus, dict):
            return
        for spec in fmus.values():
            if not isinstance(spec, dict):
                continue
            fmu = spec.get("fmu")
            if isinstance(fmu, str) and fmu.lower().endswith(".fmu") and not Path(fmu).expanduser().is_absolute():
                spec["fmu"] = str((folder / Path(fmu).expanduser()).resolve())
            files = spec.get("files")
            if isinstance(files, dict):
                for k, v in list(files.items()):
                    if isinstance(v, str) and v.strip() and not Path(v).expanduser().is_absolute():
                        files[k] = str((folder / Path(v).expanduser()).resolve())
    fix_fmus(data.get("fmus"))
    variants = data.get("variants")
    if isinstance(variants, dict):
        for v in variants.values():
            if isinstance(v, dict):
                fix_fmus(v.get("fmus"))
                system = v.get("system")
                if isinstance(system, str) and system.strip() and not Path(system).expanduser().is_absolute():
                    v["system"] = str((folder / Path(system).expanduser()).resolve())


def _merge(base: dict[str, Any], child: dict[str, Any], file: str, top: bool = True,
           where: str = "") -> dict[str, Any]:
    """``child`` over ``base``: tables merge key by key (a child's ``{ remove = true }``
    deletes the base's key, a child's table with ``replace = true`` takes its place whole);
    the arrays of KEYED_ARRAYS merge entry by entry (see :func:`_merge_keyed`); any other
    value of the child replaces the base's."""
    out = dict(base)
    for k, v in child.items():
        key = f"{where}{k}"
        if isinstance(v, dict) and v == {"remove": True}:     # drop the base's entry
            if k not in out:
                raise ScenarioError(file, key, "remove: the scenario it extends has no such key")
            del out[k]
        elif isinstance(v, dict) and v.get("replace") is True:    # the base's entry replaced whole
            if k not in out:
                raise ScenarioError(file, f"{key}.replace", "the scenario it extends has no such key")
            out[k] = {kk: vv for kk, vv in v.items() if kk != "replace"}
        elif k in out and isinstance(out[k], dict) and isinstance(v, dict):
            out[k] = _merge(out[k], v, file, top=False, where=f"{key}.")
        elif top and k in KEYED_ARRAYS and isinstance(v, list) and isinstance(out.get(k), list):
            out[k] = _merge_keyed(out[k], v, k, KEYED_ARRAYS[k], file)
        else:
            out[k] = v
    return out


def _merge_keyed(base: list, child: list, name: str, key: str, file: str) -> list:
    """A child entry whose ``key`` (criteria and comparisons: ``name``, or the metric's name
    for a criterion without one; plots: ``file``) names a base entry changes that entry (its
    other keys over the base's); ``replace = "<key>"`` puts the entry in the named one's
    place; ``remove = true`` deletes the named entry; any other entry is appended."""
    def ident(entry: Any) -> Any:
        if not isinstance(entry, dict):
            return None
        return entry.get(key, entry.get("metric") if name == "criteria" else None)

    out = list(base)
    for j, entry in enumerate(child):
        where = f"{name}[{j}]"
        if not isinstance(entry, dict):
            raise ScenarioError(file, where, f"expected a table, got {_type_name(entry)}")
        target = entry.get("replace", ident(entry))
        pos = next((i for i, b in enumerate(out) if ident(b) == target), None) if target is not None else None
        if entry.get("remove") is True:
            if pos is None:
                raise ScenarioError(file, where, f"remove: the scenario it extends has no {name} entry "
                                                 f"with {key} {target!r}")
            del out[pos]
        elif "replace" in entry:
            if pos is None:
                raise ScenarioError(file, f"{where}.replace", f"the scenario it extends has no {name} "
                                                              f"entry with {key} {target!r}")
            out[pos] = {k: v for k, v in entry.items() if k != "replace"}
        elif pos is not None:
            out[pos] = {**out[pos], **entry}
        else:
            out.append(entry)
    return out


def read_scenario_data(path: str | Path, display_name: str | None = None, _seen: tuple = ()) -> dict[str, Any]:
    """The TOML of a scenario file with the scenario it ``extends`` (recursively) merged
    under it, as the dictionary :func:`parse_scenario` validates."""
    path = Path(path)
    file = display_name or str(path)
    data = _read_toml(path, file)
    base_name = data.pop("extends", None)
    if base_name is None:
        return data
    if not isinstance(base_name, str) or not base_name.strip():
        raise ScenarioError(file, "extends", f"expected the file name of a scenario, got {_type_name(base_name)}")
    base_path = (path.resolve().parent / Path(base_name).expanduser()).resolve()
    if base_path in _seen or base_path == path.resolve():
        raise ScenarioError(file, "extends", f"{base_name!r} extends this file again (a cycle)")
    if not base_path.is_file():
        raise ScenarioError(file, "extends", f"{base_name!r}: file not found ({base_path})")
    base = read_scenario_data(base_path, base_name, _seen + (path.resolve(),))
    _absolute_paths(base, base_path.parent)
    if isinstance(base.get("scenario"), dict):
        base["scenario"].pop("name", None)     # a scenario is named by its own file or key
    return _merge(base, data, file)


def read_scenario(path: str | Path, display_name: str | None = None) -> ScenarioSpec:
    """Read and validate a scenario file (no FMU is loaded); a scenario that ``extends``
    another is read with it merged in."""
    path = Path(path)
    file = display_name or str(path)
    data = read_scenario_data(path, display_name)
    return parse_scenario(data, file=file, base_dir=path.resolve().parent, path=path)


_TOP_KEYS = ("scenario", "fmus", "connections", "events", "record", "abort", "metrics",
             "criteria", "plots", "variants", "comparisons", "summary", "agree",
             "sweep", "claims")


def parse_scenario(data: Mapping[str, Any], file: str = "<scenario>",
                   base_dir: Path | None = None, path: Path | None = None) -> ScenarioSpec:
    """Validate a scenario given as the dictionary that tomllib returns: section by section
    in this order (one function each), so the error is the first problem of the first
    section that has one."""
    base_dir = base_dir or Path.cwd()
    top = _Table(file, "", dict(data))
    top.done(_TOP_KEYS)
    run = _parse_run(top.table("scenario"), path)
    fmus = _parse_fmus(top.table("fmus"), base_dir)
    refs = _References(file, fmus)
    connections = _parse_connections(top, refs)
    events = _parse_events(top, refs, run)
    record = _parse_record(top, refs)
    abort = _parse_abort(top, refs)
    metrics = _parse_metrics(top, refs, run)
    variants = _parse_variants(top, fmus, base_dir, file)
    criteria = _parse_criteria(top, metrics, variants)
    plots = _parse_plots(top, refs)
    comparisons = _parse_comparisons(top, metrics, variants)
    summary_metrics = _parse_summary(top, metrics)
    agree = _parse_agree(top, refs)
    claims = _parse_claims(top, metrics, variants)
    _refuse_repeats(file, claims, "name", "claim name")
    _check_sweep(top)
    return ScenarioSpec(path=path, file=file, name=run.name, description=run.description,
                    step_size=run.step, stop_time=run.stop, start_time=run.start,
                    algorithm=run.algorithm, fmus=fmus, connections=connections, events=events,
                    record=record, abort=abort, metrics=metrics, criteria=criteria, plots=plots,
                    variants=variants, comparisons=comparisons,
                    summary_metrics=summary_metrics, agree=agree, claims=claims,
                    source=copy.deepcopy(dict(data)))


class _Run(NamedTuple):
    """The [scenario] table: name, description, time grid (s) and algorithm."""
    name: str
    description: str
    step: float
    stop: float
    start: float
    algorithm: str

    def check_time(self, table: _Table, key: str, t: float) -> None:
        """Refuse a time outside [start, stop] (by more than a thousandth of a step)."""
        tol = self.step * 1e-3
        if t < self.start - tol or t > self.stop + tol:
            raise table.err(key, f"{t:g} s is outside the run [{self.start:g}, {self.stop:g}] s")


class _References:
    """Checks that a key names an FMU of [fmus], or a signal ``fmu.variable`` of one."""

    def __init__(self, file: str, fmus: Mapping[str, FmuSpec]):
        self.file = file
        self.fmus = fmus

    def fmu(self, key: str, fmu: str) -> None:
        if fmu not in self.fmus:
            raise ScenarioError(self.file, key, f"unknown FMU {fmu!r} ({_suggest(fmu, self.fmus)})")

    def signal(self, key: str, sig: str, wildcard: bool = False) -> None:
        f, v = split_signal(sig)
        if not v:
            raise ScenarioError(self.file, key, f"expected a signal 'fmu.variable', got {sig!r}")
        self.fmu(key, f)
        if v == "*" and not wildcard:
            raise ScenarioError(self.file, key, f"'{sig}': a wildcard is only allowed in [record] signals")

    def signals(self, table: _Table, name: str, sigs: Iterable[str], wildcard: bool = False) -> None:
        """Check each signal of the array ``name`` of ``table``."""
        for j, s in enumerate(sigs):
            self.signal(table.sub(f"{name}[{j}]"), s, wildcard)


def _parse_run(sc: _Table, path: Path | None) -> _Run:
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
    return _Run(name, description, step, stop, start, algorithm)


def _parse_fmus(fmus_t: _Table, base_dir: Path) -> dict[str, FmuSpec]:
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
    return fmus


def _parse_connections(top: _Table, refs: _References) -> list[ConnectionSpec]:
    connections: list[ConnectionSpec] = []
    for i, ct in enumerate(top.array_of_tables("connections")):
        src = ct.string("from")
        dst = ct.string("to")
        match = ct.string("match", None, choices=("name",))
        factor = ct.number("factor", 1.0)
        offset = ct.number("offset", 0.0)
        if match is None:
            for k, s in (("from", src), ("to", dst)):
                f, v = split_signal(s)
                if not v:
                    raise ct.err(k, f"expected 'fmu.variable', got {s!r} "
                                    "(connect whole FMUs with match = \"name\")")
                refs.fmu(ct.sub(k), f)
            ct.done(("from", "to", "factor", "offset"))
            (ff, fv), (tf, tv) = split_signal(src), split_signal(dst)
            connections.append(ConnectionSpec(i, ff, tf, fv, tv, factor=factor, offset=offset))
        else:
            for k, s in (("from", src), ("to", dst)):
                if "." in s:
                    raise ct.err(k, f"with match = \"name\" give an FMU name, got {s!r}")
                refs.fmu(ct.sub(k), s)
            pf = ct.string("prefix_from", "")
            pt = ct.string("prefix_to", "")
            exclude = ct.strings("exclude", [], nonempty=False)
            ct.done(("from", "to", "match", "prefix_from", "prefix_to", "exclude", "factor", "offset"))
            connections.append(ConnectionSpec(i, src, dst, None, None, match, pf, pt, tuple(exclude),
                                              factor, offset))
    return connections


def _parse_events(top: _Table, refs: _References, run: _Run) -> list[EventSpec]:
    events: list[EventSpec] = []
    for i, et in enumerate(top.array_of_tables("events")):
        t = et.number("time")
        run.check_time(et, "time", t)
        st = et.table("set")
        if not st.data:
            raise st.err(None, "must set at least one variable")
        sets = []
        for sig, (value, vkey) in _flatten(st).items():
            refs.signal(vkey, sig)
            f, v = split_signal(sig)
            sets.append((f, v, _check_value(refs.file, vkey, value)))
        et.done(("time", "set"))
        events.append(EventSpec(i, t, sets))
    return events


def _parse_record(top: _Table, refs: _References) -> list[str]:
    if "record" not in top.data:
        return []
    rt = top.table("record")
    record = rt.strings("signals", [], nonempty=False)
    refs.signals(rt, "signals", record, wildcard=True)
    rt.done(("signals",))
    return record


def _parse_abort(top: _Table, refs: _References) -> AbortSpec | None:
    if "abort" not in top.data:
        return None
    at = top.table("abort")
    sigs = at.strings("signals")
    refs.signals(at, "signals", sigs)
    max_abs = at.number("max_abs", None, positive=True, finite=False)
    at.done(("signals", "max_abs"))
    return AbortSpec(sigs, max_abs)


def _parse_metrics(top: _Table, refs: _References, run: _Run) -> dict[str, MetricSpec]:
    metrics: dict[str, MetricSpec] = {}
    if "metrics" not in top.data:
        return metrics
    mt = top.table("metrics")
    for mname in mt.data:
        m = _parse_metric(mt.table(mname), mname, run.start, run.stop, run.step, refs)
        if mname in RESERVED_RESULT_KEYS:
            raise mt.err(mname, f"{mname!r} is a reserved key of metrics.json; choose another name")
        for s in m.referenced_signals():
            refs.signal(f"metrics.{mname}", s)
        metrics[mname] = m
    mt.done(list(metrics))
    return metrics


def _parse_variants(top: _Table, fmus: Mapping[str, FmuSpec], base_dir: Path,
                    file: str) -> dict[str, VariantSpec]:
    variants: dict[str, VariantSpec] = {}
    if "variants" not in top.data:
        return variants
    vt = top.table("variants")
    if not vt.data:
        raise vt.err(None, "define at least one variant or leave the table out")
    for vname in vt.data:
        variants[vname] = _parse_variant(vt.table(vname), vname, fmus, base_dir, file)
    vt.done(list(variants))
    return variants


def _parse_criteria(top: _Table, metrics: Mapping[str, MetricSpec],
                    variants: Mapping[str, VariantSpec]) -> list[CriterionSpec]:
    criteria: list[CriterionSpec] = []
    for i, ct in enumerate(top.array_of_tables("criteria")):
        metric = ct.known("metric", metrics, "metric")
        cname = ct.string("name", metric)
        op = ct.string("op", choices=COMPARISON_OPS)
        limit = ct.number("limit", finite=False)
        if math.isnan(limit):
            raise ct.err("limit", "must be a number, got nan")
        cv = ct.strings("variants", None)
        if cv is not None:
            if not variants:
                raise ct.err("variants", "the scenario has no [variants]")
            ct.all_known("variants", cv, variants, "variant")
        ct.done(("name", "metric", "op", "limit", "variants"))
        criteria.append(CriterionSpec(i, cname, metric, op, limit, cv))
    _refuse_repeats(top.file, criteria, "name", "criterion name")
    return criteria


def _parse_plots(top: _Table, refs: _References) -> list[PlotSpec]:
    plots: list[PlotSpec] = []
    for i, pt in enumerate(top.array_of_tables("plots")):
        p = _parse_plot(pt, i)
        for s in p.referenced_signals():
            refs.signal(pt.key, s)
        plots.append(p)
    _refuse_repeats(top.file, plots, "file", "plot file")
    return plots


def _parse_comparisons(top: _Table, metrics: Mapping[str, MetricSpec],
                       variants: Mapping[str, VariantSpec]) -> list[ComparisonSpec]:
    comparisons: list[ComparisonSpec] = []
    for i, ct in enumerate(top.array_of_tables("comparisons")):
        if not variants:
            raise ct.err(None, "comparisons need [variants]")
        metric = ct.known("metric", metrics, "metric")
        variant = ct.known("variant", variants, "variant")
        op = ct.string("op", choices=COMPARISON_OPS)
        against = ct.strings("against")
        for j, v in enumerate(against):
            ct.check_known(f"against[{j}]", v, variants, "variant")
            if v == variant:
                raise ct.err(f"against[{j}]", f"a variant cannot be compared with itself ({v!r})")
        cname = ct.string("name", f"{variant} {metric} {op} {', '.join(against)}")
        ct.done(("name", "metric", "variant", "op", "against"))
        comparisons.append(ComparisonSpec(i, cname, metric, variant, op, against))
    return comparisons


def _parse_summary(top: _Table, metrics: Mapping[str, MetricSpec]) -> list[str] | None:
    if "summary" not in top.data:
        return None
    st = top.table("summary")
    summary_metrics = st.strings("metrics", None)
    st.all_known("metrics", summary_metrics or [], metrics, "metric")
    st.done(("metrics",))
    return summary_metrics


def _parse_agree(top: _Table, refs: _References) -> list[AgreeSpec]:
    agree: list[AgreeSpec] = []
    for i, at in enumerate(top.array_of_tables("agree")):
        variables = at.strings("variables")
        if len(variables) < 2:
            raise at.err("variables", f"needs two or more variables, got {len(variables)}")
        refs.signals(at, "variables", variables)
        note = at.string("note", "")
        rtol = at.number("rtol", 0.0)
        if rtol < 0:
            raise at.err("rtol", f"must be >= 0, got {rtol:g}")
        models = _parse_models(at, refs)
        at.done(("variables", "note", "rtol", "models"))
        agree.append(AgreeSpec(i, variables, note, rtol, models))
    return agree


def _check_sweep(top: _Table) -> None:
    """[sweep]: a design of runs for a sweep of this scenario; a single run ignores it, and
    the sweep (quadfmu.orchestrator.sweep) validates its keys from ``ScenarioSpec.source``."""
    sweep = top.raw("sweep", None)
    if sweep is not None and not isinstance(sweep, dict):
        raise top.err("sweep", f"expected a table ([sweep]), got {_type_name(sweep)}")


def _parse_claims(top: "_Table", metrics: Mapping[str, MetricSpec],
                  variants: Mapping[str, VariantSpec]) -> list[ClaimSpec]:
    """The [[claims]] entries: published results set against a metric (schema.ClaimSpec)."""
    claims: list[ClaimSpec] = []
    for i, ct in enumerate(top.array_of_tables("claims")):
        metric = ct.known("metric", metrics, "metric")
        name = ct.string("name", metric)
        paper_raw = ct.raw("paper")
        values = paper_raw if isinstance(paper_raw, list) else [paper_raw]
        if not values or not all(_is_number(x) and math.isfinite(float(x)) for x in values):
            raise ct.err("paper", "expected a finite number or an array of finite numbers, got "
                                  f"{paper_raw!r}")
        paper: float | list[float] = ([float(x) for x in values] if isinstance(paper_raw, list)
                                      else float(paper_raw))
        op = ct.string("op", None, choices=COMPARISON_OPS)
        rtol = ct.number("rtol", 0.25)
        if rtol < 0:
            raise ct.err("rtol", f"must be >= 0, got {rtol:g}")
        if op is not None and "rtol" in ct.data:
            raise ct.err("rtol", "a claim is a bound (op) or a value (rtol), not both")
        if op is None and any(float(x) == 0.0 for x in values):
            raise ct.err("paper", "a value claim needs a nonzero published value (its ratio); "
                                  "state a bound with op instead")
        component = ct.raw("component", None)
        if component is not None and (isinstance(component, bool) or not isinstance(component, int)
                                      or component < 0):
            raise ct.err("component", f"expected an integer >= 0, got {component!r}")
        if component is not None and isinstance(paper_raw, list):
            raise ct.err("component", "give one published value for one component")
        source = ct.string("source", "")
        role = ct.string("role", "prediction", choices=CLAIM_ROLES)
        note = ct.string("note", "")
        cv = ct.strings("variants", None)
        ct.all_known("variants", cv or [], variants, "variant")
        ct.done(("name", "metric", "paper", "op", "rtol", "component", "source", "role", "note",
                 "variants"))
        claims.append(ClaimSpec(i, name, metric, paper, op, rtol, component, source, role, note, cv))
    return claims


def _parse_fmu(ft: _Table, key: str, base_dir: Path) -> FmuSpec:
    fmu = ft.string("fmu")
    if not fmu.strip():
        raise ft.err("fmu", "must name a model or an .fmu file")
    params = _parse_parameters(ft)
    files = _parse_files(ft, base_dir, params)
    models = _parse_conditional(ft, "models", None)
    algorithms = _parse_conditional(ft, "algorithms", ALGORITHMS)
    feedthrough = ft.boolean("feedthrough", None)
    slot = ft.string("slot", None)
    if slot is not None and not slot.strip():
        raise ft.err("slot", "must name a slot")
    ft.done(("fmu", "parameters", "files", "models", "algorithms", "feedthrough", "slot"))
    return FmuSpec(name=key, fmu=fmu, parameters=params, key=ft.key, base_dir=base_dir,
                   files=frozenset(files), models=models, algorithms=algorithms,
                   feedthrough=feedthrough, slot=slot)


def _parse_conditional(ft: _Table, name: str, choices: Sequence[str] | None) -> dict[str, dict[str, Any]]:
    """``models.<model>.parameters`` or ``algorithms.<algorithm>.parameters``: start values
    that apply only where the FMU is that model, or when the run has that algorithm."""
    out: dict[str, dict[str, Any]] = {}
    if name not in ft.data:
        return out
    tt = ft.table(name)
    for cond in tt.data:
        if choices is not None and cond not in choices:
            raise tt.err(cond, f"{cond!r} is not one of " + ", ".join(repr(c) for c in choices))
        if not cond.strip():
            raise tt.err(cond, "must name a model")
        one = tt.table(cond)
        out[cond] = _parse_parameters(one)
        one.done(("parameters",))
    return out


def _parse_models(table: _Table, refs: "_References") -> dict[str, str] | None:
    """``models = { fmu key = "model name" }``: the models an entry was written for."""
    if "models" not in table.data:
        return None
    mt = table.table("models")
    out: dict[str, str] = {}
    for k, v in mt.data.items():
        refs.fmu(mt.sub(k), k)
        if not isinstance(v, str) or not v.strip():
            raise mt.err(k, f"expected a model name, got {_type_name(v)}")
        out[k] = v
    if not out:
        raise mt.err(None, "must name at least one FMU and its model")
    return out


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


def _parse_metric(mt: _Table, name: str, start: float, stop: float, step: float,
                  refs: "_References") -> MetricSpec:
    kind = mt.string("kind", choices=METRIC_KINDS)
    if kind == "value":                  # numbers written beside the computed metrics
        values = mt.strings_or_numbers("values")
        for j, x in enumerate(values):
            if isinstance(x, str):
                raise mt.err(f"values[{j}]", "expected a number, got a string")
        mt.done(("kind", "values"))
        return MetricSpec(name=name, kind=kind, signals=[], values=values)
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
    models = _parse_models(mt, refs)
    mt.done(("kind", "signals", "minus", "divide", "reduce", "window", "threshold", "wrap", "models"))
    return MetricSpec(name=name, kind=kind, signals=signals, minus=minus, divide=divide,
                      reduce=reduce, window=window, threshold=threshold, wrap=wrap, models=models)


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


def _parse_variant(vt: _Table, name: str, fmus: Mapping[str, FmuSpec], base_dir: Path,
                   file: str) -> VariantSpec:
    label = vt.string("label", name)
    description = vt.string("description", "")
    system = _parse_system(vt, base_dir, file)
    if system is not None:
        fmus = system.fmus
    out: dict[str, dict[str, Any]] = {}
    if "fmus" in vt.data:
        ft = vt.table("fmus")
        for key in ft.data:
            if key not in fmus:
                where = f"the FMUs of its system {system.file}" if system is not None else "[fmus]"
                raise ft.err(key, f"unknown FMU {key!r} ({_suggest(key, fmus)}); "
                                  f"a variant can only change {where}")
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
    vt.done(("label", "description", "system", "fmus"))
    return VariantSpec(name=name, label=label, description=description, fmus=out, system=system)


def _parse_system(vt: _Table, base_dir: Path, file: str) -> SystemSpec | None:
    """A variant's ``system = "file.toml"``: the FMUs, connections and [[agree]] entries of
    that scenario file (relative to the scenario's folder; it may extend another), checked as
    that file's own."""
    name = vt.string("system", None)
    if name is None:
        return None
    if not name.strip():
        raise vt.err("system", "must name a scenario file")
    path = (base_dir / Path(name).expanduser()).resolve()
    if not path.is_file():
        raise vt.err("system", f"{name!r}: file not found ({path})")
    shown = name if not Path(name).is_absolute() else (
        str(path.relative_to(base_dir)) if path.is_relative_to(base_dir) else str(path))
    return read_system(path, shown)


def read_system(path: str | Path, display_name: str | None = None) -> SystemSpec:
    """The FMUs, connections and [[agree]] entries of a scenario file (one that may extend
    another, or a file of those three sections alone): what a variant's ``system`` names."""
    path = Path(path)
    shown = display_name or str(path)
    data = read_scenario_data(path, shown)
    top = _Table(shown, "", {k: data[k] for k in ("fmus", "connections", "agree") if k in data})
    fmus = _parse_fmus(top.table("fmus"), path.parent)
    refs = _References(shown, fmus)
    return SystemSpec(file=shown, fmus=fmus, connections=_parse_connections(top, refs),
                      agree=_parse_agree(top, refs))
