"""Binding a scenario against the FMUs' model descriptions: every variable reference is
checked (causality, type, variability), connections are expanded to scalar links, and
the recorded signals are chosen. Problems are :class:`ScenarioError` lines naming the
file and the key."""
from __future__ import annotations

import dataclasses
import difflib
from dataclasses import dataclass, field
from typing import Any, Iterable, Mapping

from .schema import ConnectionSpec, FmuSpec, ScenarioSpec, ScenarioError, split_signal
from .reader import _is_number, _type_name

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
    # the same for the initial values (ModelStructure/InitialUnknowns) of the outputs listed there
    initial_dependencies: dict[str, tuple[str, ...] | None] = field(default_factory=dict)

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
        initial: dict[str, tuple[str, ...] | None] = {}
        for u in getattr(md, "initialUnknowns", None) or ():
            if u.variable.causality == "output":
                initial[u.variable.name] = None if u.dependencies is None else \
                    tuple(d.name for d in u.dependencies)
        ident = md.coSimulation.modelIdentifier if md.coSimulation is not None else md.modelName
        return cls(model_name=md.modelName, guid=md.guid, model_identifier=ident,
                   variables=variables, dependencies=deps, initial_dependencies=initial)

    def names(self, causality: str, type_: str | None = None) -> list[str]:
        return [v.name for v in self.variables.values()
                if v.causality == causality and (type_ is None or v.type == type_)]

    @property
    def inputs(self) -> list[str]:
        return self.names("input")

    @property
    def outputs(self) -> list[str]:
        return self.names("output")

    def initial_follows_inputs(self) -> bool:
        """True when the initial value of an output depends on an input (InitialUnknowns): a
        controller's, whether or not its outputs have direct feedthrough in the steps."""
        for deps in self.initial_dependencies.values():
            names = self.inputs if deps is None else deps
            if any(self.variables[d].causality == "input" for d in names if d in self.variables):
                return True
        return False

    def has_feedthrough(self, output: str) -> bool:
        """True when the output depends directly on at least one input."""
        deps = self.dependencies.get(output)
        if deps is None:
            return bool(self.inputs)
        return any(self.variables[d].causality == "input" for d in deps if d in self.variables)


# --------------------------------------------------------------------------- resolution


#: the variable types the master connects and records each step (an Enumeration goes as an
#: Integer); they travel in the master's float64 buffer, which holds every 32-bit integer
#: exactly
EXCHANGED = ("Real", "Integer", "Boolean", "Enumeration")


def _kind(type_: str) -> str:
    return "Integer" if type_ == "Enumeration" else type_


@dataclass
class Link:
    """One resolved scalar connection (Real, Integer or Boolean, the same at both ends)."""
    key: str                   # connections[i]
    src: Variable
    src_fmu: str
    dst: Variable
    dst_fmu: str
    feedthrough: bool          # the source output depends directly on an input
    factor: float = 1.0        # the input takes factor * output + offset
    offset: float = 0.0

    @property
    def converts(self) -> bool:
        return self.factor != 1.0 or self.offset != 0.0


@dataclass
class ResolvedSystem:
    scenario: ScenarioSpec
    variant: str | None
    fmus: dict[str, FmuSpec]
    infos: dict[str, ModelInfo]
    links: list[Link]
    parameters: dict[str, list[tuple[Variable, Any]]]     # fmu -> typed start values
    events: list[tuple[int, float, list[tuple[str, Variable, Any]]]]   # (index, time, sets)
    recorded: list[str]            # "fmu.var" in buffer order (grouped by FMU)
    record_vars: dict[str, list[Variable]]   # fmu -> variables read after each step (Real first,
                                             # then Integer, then Boolean)
    notes: list[str] = field(default_factory=list)   # [[agree]] entries whose values differ
    # metrics that do not apply to this system (written for other models, whose signals
    # these FMUs lack): metric -> why
    not_applicable: dict[str, str] = field(default_factory=dict)
    algorithm: str | None = None   # the algorithm the start values were chosen for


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


def resolve_system(scenario: ScenarioSpec, infos: Mapping[str, ModelInfo],
                   variant: str | None = None,
                   fmus: Mapping[str, FmuSpec] | None = None,
                   algorithm: str | None = None) -> ResolvedSystem:
    """Check every variable reference against the FMUs' model descriptions: start values
    (those of ``algorithm`` too), connections, events, recorded signals and [[agree]], in
    this order. A ``feedthrough`` given to an FMU replaces its output dependencies."""
    fmus = dict(fmus) if fmus is not None else scenario.fmus_for_variant(variant)
    infos = {name: with_feedthrough(scenario, fmus[name], info) if name in fmus else info
             for name, info in infos.items()}
    r = _Resolver(scenario, infos, variant, fmus, algorithm)
    parameters = r.parameters()
    links, into = r.links()
    events = r.events(into)
    not_applicable = r.not_applicable()
    record_vars, recorded = r.recorded(links, not_applicable)
    notes = r.agree_notes(parameters)
    return ResolvedSystem(scenario=scenario, variant=variant, fmus=fmus, infos=dict(infos),
                          links=links, parameters=parameters, events=events,
                          recorded=recorded, record_vars=record_vars, notes=notes,
                          not_applicable=not_applicable, algorithm=algorithm)


def with_feedthrough(scenario: ScenarioSpec, spec: FmuSpec, info: ModelInfo) -> ModelInfo:
    """The model info with the scenario's ``feedthrough`` for the FMU: False, no output
    depends directly on an input (refused where the model description declares such a
    dependency); True, every output on every input."""
    if spec.feedthrough is None:
        return info
    if spec.feedthrough:
        deps: dict[str, tuple[str, ...] | None] = {o: None for o in info.dependencies}
    else:
        for out, d in info.dependencies.items():
            through = [x for x in (d or ()) if x in info.variables and info.variables[x].causality == "input"]
            if through:
                shown = ", ".join(through[:5]) + (", ..." if len(through) > 5 else "")
                raise scenario.error(f"{spec.key}.feedthrough",
                                     f"'{spec.name}.{out}' depends on the input(s) {shown} by its model "
                                     "description (ModelStructure/Outputs): feedthrough = false "
                                     "contradicts it")
        deps = {o: () for o in info.dependencies}
    return dataclasses.replace(info, dependencies=deps)


def _article(word: str) -> str:
    return ("an " if word[0] in "aeiou" else "a ") + word


class _Resolver:
    """The checks of :func:`resolve_system`, one method per part of the scenario."""

    def __init__(self, scenario: ScenarioSpec, infos: Mapping[str, ModelInfo], variant: str | None,
                 fmus: Mapping[str, FmuSpec], algorithm: str | None = None):
        self.scenario = scenario
        self.file = scenario.file
        self.infos = infos
        self.variant = variant
        self.fmus = fmus
        self.algorithm = algorithm
        self.where = f" in variant '{variant}'" if variant else ""

    def is_model(self, models: Mapping[str, str] | None) -> bool:
        """True when each FMU named in ``models`` is that model (or nothing is named)."""
        return all(self.infos[k].model_name == m for k, m in (models or {}).items())

    def error(self, key: str, message: str) -> ScenarioError:
        return ScenarioError(self.file, key, message)

    def lookup(self, key: str, fmu: str, var: str, causality: Iterable[str] | None) -> Variable:
        info = self.infos[fmu]
        v = info.variables.get(var)
        if v is None:
            raise _unknown_variable(self.file, key, fmu, var, info, causality, self.where)
        return v

    # ------------------------------------------------------------------ start values
    def parameters(self) -> dict[str, list[tuple[Variable, Any]]]:
        """The start values of each FMU: its parameters, those for its model (``models``)
        and those for the run's algorithm (``algorithms``)."""
        parameters: dict[str, list[tuple[Variable, Any]]] = {}
        for name, spec in self.fmus.items():
            info = self.infos[name]
            have = info.variables
            given = spec.parameters_for(info.model_name, self.algorithm)
            parameters[name] = [self.start_value(name, spec, pname, value, key)
                                for pname, (value, key) in given.items()
                                if pname in have or pname not in spec.optional]
        return parameters

    def start_value(self, name: str, spec: FmuSpec, pname: str, value: Any,
                    key: str | None = None) -> tuple[Variable, Any]:
        variant, where = self.variant, self.where
        group = "files" if pname in spec.files else "parameters"
        key = key or f"fmus.{name}.{group}.{pname}"
        if variant and pname in self.scenario.variants[variant].fmus.get(name, {}).get("parameters", {}) \
                and key.endswith(f".{group}.{pname}") and ".models." not in key and ".algorithms." not in key:
            key = f"variants.{variant}.fmus.{name}.{group}.{pname}"
        v = self.lookup(key, name, pname, ("parameter", "input"))
        if v.causality not in ("parameter", "input"):
            raise self.error(key, f"'{name}.{pname}' is {_article(v.causality)}{where}; "
                                  "only parameters and inputs can be given start values")
        if v.variability == "constant":
            raise self.error(key, f"'{name}.{pname}' is a constant{where}")
        return (v, _typed_value(self.file, key, v, value, name))

    # ------------------------------------------------------------------ connections
    def links(self) -> tuple[list[Link], dict[tuple[str, str], Link]]:
        """The scalar links of [[connections]], and the link into each connected input."""
        links: list[Link] = []
        into: dict[tuple[str, str], Link] = {}
        for c in self.scenario.connections_for_variant(self.variant):
            for key, sf, sv, tf, tv in self.connection_pairs(c):
                link = self.link(key, sf, sv, tf, tv, into, c.factor, c.offset)
                into[(tf, tv.name)] = link
                links.append(link)
        return links, into

    def connection_pairs(self, c: ConnectionSpec) -> list[tuple[str, str, Variable, str, Variable]]:
        """(key, source FMU, output, target FMU, input) of one connection: its one pair, or
        the outputs matched to inputs by name."""
        if c.match is None:
            sv = self.lookup(f"{c.key}.from", c.from_fmu, c.from_var, ("output",))
            tv = self.lookup(f"{c.key}.to", c.to_fmu, c.to_var, ("input",))
            return [(c.key, c.from_fmu, sv, c.to_fmu, tv)]
        src_info, dst_info = self.infos[c.from_fmu], self.infos[c.to_fmu]
        inputs = set(dst_info.inputs)
        outputs = set(src_info.outputs)
        for j, ex in enumerate(c.exclude):
            if ex not in inputs and ex not in outputs:
                raise self.error(f"{c.key}.exclude[{j}]",
                                 f"{ex!r} is neither an output of '{c.from_fmu}' nor an input "
                                 f"of '{c.to_fmu}'{self.where}")
        pairs = []
        for out in src_info.outputs:
            if not out.startswith(c.prefix_from):
                continue
            target = c.prefix_to + out[len(c.prefix_from):]
            if target in inputs and out not in c.exclude and target not in c.exclude:
                pairs.append((c.key, c.from_fmu, src_info.variables[out], c.to_fmu,
                              dst_info.variables[target]))
        if not pairs:
            raise self.error(c.key, f"no output of '{c.from_fmu}' matches an input of "
                                    f"'{c.to_fmu}' by name{self.where}")
        return pairs

    def link(self, key: str, sf: str, sv: Variable, tf: str, tv: Variable,
             into: Mapping[tuple[str, str], Link], factor: float = 1.0, offset: float = 0.0) -> Link:
        where = self.where
        for fmu, var, side, want in ((sf, sv, "from", "output"), (tf, tv, "to", "input")):
            if var.causality != want:
                raise self.error(f"{key}.{side}",
                                 f"'{fmu}.{var.name}' is {_article(var.causality)}{where}; "
                                 "connections go from an output to an input")
        for fmu, var, side in ((sf, sv, "from"), (tf, tv, "to")):
            if var.type not in EXCHANGED:
                raise self.error(f"{key}.{side}",
                                 f"'{fmu}.{var.name}' is {var.type}{where}; only Real, Integer and Boolean "
                                 "variables can be connected (set Strings with parameters or events)")
        if _kind(sv.type) != _kind(tv.type):
            raise self.error(key, f"'{sf}.{sv.name}' is {sv.type} and '{tf}.{tv.name}' is "
                                  f"{tv.type}{where}; a connection joins two variables of one type")
        prev = into.get((tf, tv.name))
        if prev is not None:
            raise self.error(f"{key}.to", f"input '{tf}.{tv.name}' is already connected from "
                                          f"'{prev.src_fmu}.{prev.src.name}' ({prev.key})")
        if (factor != 1.0 or offset != 0.0) and sv.type != "Real":
            raise self.error(f"{key}.{'factor' if factor != 1.0 else 'offset'}",
                             f"'{sf}.{sv.name}' is {sv.type}{where}; a factor and an offset apply to "
                             "Real connections only (as SSP's LinearTransformation)")
        return Link(key=key, src=sv, src_fmu=sf, dst=tv, dst_fmu=tf,
                    feedthrough=self.infos[sf].has_feedthrough(sv.name), factor=factor, offset=offset)

    # ------------------------------------------------------------------ events
    def events(self, into: Mapping[tuple[str, str], Link]
               ) -> list[tuple[int, float, list[tuple[str, Variable, Any]]]]:
        events = []
        for e in self.scenario.events:
            sets = [self.event_value(f"{e.key}.set.{fmu}.{var}", fmu, var, value, into)
                    for fmu, var, value in e.sets]
            events.append((e.index, e.time, sets))
        return events

    def event_value(self, key: str, fmu: str, var: str, value: Any,
                    into: Mapping[tuple[str, str], Link]) -> tuple[str, Variable, Any]:
        where = self.where
        v = self.lookup(key, fmu, var, ("input", "parameter"))
        if v.causality == "input":
            link = into.get((fmu, var))
            if link is not None:
                raise self.error(key, f"input '{fmu}.{var}' is connected from "
                                      f"'{link.src_fmu}.{link.src.name}' ({link.key}); "
                                      "an event cannot set it")
        elif v.causality == "parameter":
            if v.variability != "tunable":
                raise self.error(key, f"parameter '{fmu}.{var}' is {v.variability}{where}; "
                                      "only tunable parameters can change during the run")
        else:
            raise self.error(key, f"'{fmu}.{var}' is {_article(v.causality)}{where}; "
                                  "events set inputs or tunable parameters")
        return (fmu, v, _typed_value(self.file, key, v, value, fmu))

    # ------------------------------------------------------------------ recorded signals
    def not_applicable(self) -> dict[str, str]:
        """The metrics written for other models (``models``) whose signals these FMUs lack:
        metric -> why it does not apply."""
        out = {}
        for m in self.scenario.metrics.values():
            if self.is_model(m.models):
                continue
            lacking = []
            for s in m.referenced_signals():
                fmu, var = split_signal(s)
                if var not in self.infos[fmu].variables and s not in lacking:
                    lacking.append(s)
            if lacking:
                written = ", ".join(f"{k} = {v}" for k, v in m.models.items())
                have = ", ".join(f"{k} is {self.infos[k].model_name}" for k in m.models)
                out[m.name] = (f"n/a: {', '.join(lacking)} not in the system{self.where} (written for "
                               f"{written}; {have})")
        return out

    def recorded(self, links: Iterable[Link], skip: Iterable[str] = ()) -> tuple[dict[str, list[Variable]], list[str]]:
        """The variables read after each step, grouped per FMU in model-description order
        (Real first, then Integer, then Boolean), and their names "fmu.var" in that order;
        the metrics in ``skip`` (not applicable) are left out."""
        sc = self.scenario
        skip = set(skip)
        wanted: dict[str, set[str]] = {name: set() for name in self.fmus}
        for link in links:
            wanted[link.src_fmu].add(link.src.name)
        for j, s in enumerate(sc.record):
            self.want(wanted, f"record.signals[{j}]", s, wildcard=True)
        if sc.abort is not None:
            for j, s in enumerate(sc.abort.signals):
                self.want(wanted, f"abort.signals[{j}]", s)
        for m in sc.metrics.values():
            if m.name in skip:
                continue
            for s in m.referenced_signals():
                self.want(wanted, m.key, s)
        for p in sc.plots:
            for s in p.referenced_signals():
                self.want(wanted, p.key, s)

        record_vars: dict[str, list[Variable]] = {}
        recorded: list[str] = []
        for name in self.fmus:
            # each type is one run of buffer columns
            vs = sorted((self.infos[name].variables[v] for v in wanted[name]),
                        key=lambda v: (EXCHANGED.index(v.type) if v.type != "Enumeration" else 1, v.index))
            record_vars[name] = vs
            recorded += [f"{name}.{v.name}" for v in vs]
        return record_vars, recorded

    def want(self, wanted: dict[str, set[str]], key: str, sig: str, wildcard: bool = False) -> None:
        fmu, var = split_signal(sig)
        info = self.infos[fmu]
        if wildcard and var == "*":
            wanted[fmu].update(n for t in EXCHANGED for n in info.names("output", t))
            return
        v = self.lookup(key, fmu, var, None)
        if v.type not in EXCHANGED:
            raise self.error(key, f"'{sig}' is {v.type}{self.where}; only Real, Integer and Boolean "
                                  "variables are recorded")
        wanted[fmu].add(var)

    # ------------------------------------------------------------------ [[agree]]
    def agree_notes(self, parameters: Mapping[str, list[tuple[Variable, Any]]]) -> list[str]:
        """A note for each [[agree]] entry whose variables start with different values (as
        set here, else their start values)."""
        notes = []
        for a in self.scenario.agree_for_variant(self.variant):
            if not self.is_model(a.models):
                continue
            values = []
            for j, sig in enumerate(a.variables):
                fmu, var = split_signal(sig)
                v = self.lookup(f"{a.key}.variables[{j}]", fmu, var, None)
                given = [x for w, x in parameters[fmu] if w.name == var]
                if given:
                    values.append(given[-1])
                elif v.start is not None:
                    values.append(_start_value(v))
                else:
                    raise self.error(f"{a.key}.variables[{j}]",
                                     f"'{sig}' has no start value{self.where} and the scenario sets none")
            if not _agree(values, a.rtol):
                parts = [f"{sig} = {_show(x)}" for sig, x in zip(a.variables, values)]
                shown = ", ".join(parts[:-1]) + " and " + parts[-1]
                notes.append(f"{shown} differ ({a.key}){': ' + a.note if a.note else ''}")
        return notes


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
