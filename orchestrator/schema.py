"""The scenario schema: what a scenario file describes, as plain dataclasses.

A scenario is a TOML file that describes one co-simulation experiment: which FMUs take
part, how their variables are connected, timed events, what to record, a divergence
guard, metrics, pass/fail criteria, plots and optionally several variants of the same
system to compare. ``quadfmu.orchestrator.reader.load_scenario``
parses a file into these dataclasses without loading any FMU;
``quadfmu.orchestrator.resolve.resolve_system`` then checks every variable reference
against each FMU's model description. Every problem is reported as a
:class:`ScenarioError` whose ``str()`` is one line naming the file and the key::

    scenarios/x.toml: connections[3].to: unknown variable 'position.p_q' (...)

Array entries are numbered from 0, as in ``connections[0]`` for the first
``[[connections]]`` table.

Schema (all times in seconds)::

    extends = "FILE"      optional: the scenario this one changes, merged under it by
                          quadfmu.orchestrator.reader.read_scenario_data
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
    [[criteria]]          name, metric, op, limit, variants (optional subset): what the
                          simulation itself must satisfy; they decide the exit code
    [[claims]]            name, metric, paper, and op (a bound: the simulation agrees when
                          metric op paper) or rtol (a value, default 0.25: agrees when
                          |metric / paper - 1| <= rtol); component (one component of a
                          vector metric), source, role = "prediction" | "calibration",
                          note, variants: a published result about the hardware, shown
                          paper against simulation with "agrees" or "differs" and the
                          ratio; a claim never decides the exit code
    [[plots]]             file, title, kind = time|xy|xyz, signals, minus, labels,
                          xlabel, ylabel, overlay, hline, invert = ["z"],
                          unwrap = true (time plots of angles)
    [variants.NAME]       label, description, fmus.KEY.fmu, fmus.KEY.parameters
    [[comparisons]]       name, metric, variant, op, against = [variant names]
    [summary]             metrics = [names] shown in the variant summary table
    [[agree]]             variables = ["a.p", "b.p"], note, rtol: values that should be
                          equal (as set or as the model descriptions' start values);
                          a run where they differ prints a note (not an error)
"""
from __future__ import annotations

import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

ALGORITHMS = ("gauss-seidel", "jacobi")
METRIC_KINDS = ("rmse", "max", "min", "final", "mean", "settle_time", "integral", "max_abs",
                "change", "ratio", "slope", "value")
COMPARISON_OPS = ("<=", "<", ">=", ">")
CLAIM_ROLES = ("prediction", "calibration")
PLOT_KINDS = ("time", "xy", "xyz")
# Keys of metrics.json that a metric name may not take.
RESERVED_RESULT_KEYS = frozenset({
    "scenario", "description", "variant", "passed", "status", "message", "criteria",
    "wall_s", "total_s", "sim_s", "algorithm", "steps", "step_size", "start_time",
    "stop_time", "notes", "variants", "comparisons", "fmu_messages", "in_process",
    "failure", "signals", "metrics", "nonfinite", "order", "description", "scenario_notes",
    "claims",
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
    # parameters a variant's system takes from the scenario's FMU of the same key, another
    # model: left out where this model has no such variable (the scenario's run checks them)
    optional: frozenset[str] = frozenset()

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
    values: list[float] | None = None    # kind = "value": numbers given by the scenario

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
class ClaimSpec:
    """A published result about the hardware (a paper's measured value or stated bound), set
    against the simulation's metric. It is reported as agreeing or differing; it never decides
    whether a run passed."""
    index: int
    name: str
    metric: str
    paper: float | list[float]          # the published value (or bound), per component
    op: str | None = None               # a bound claim: agrees when metric op paper
    rtol: float = 0.25                  # a value claim: agrees when |metric/paper - 1| <= rtol
    component: int | None = None        # one component of a vector metric
    source: str = ""                    # where the paper states it
    role: str = "prediction"            # "calibration": the model was fitted on this claim
    note: str = ""
    variants: list[str] | None = None

    @property
    def key(self) -> str:
        return f"claims[{self.index}]"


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
    # ``system = "file.toml"``: the variant flies that file's FMUs, connections and [[agree]]
    system: "SystemSpec | None" = None


@dataclass
class SystemSpec:
    """The FMUs, connections and [[agree]] entries of another scenario file, flown by a variant."""
    file: str
    fmus: dict[str, "FmuSpec"]
    connections: list["ConnectionSpec"]
    agree: list["AgreeSpec"]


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
    claims: list[ClaimSpec] = field(default_factory=list)
    source: dict[str, Any] | None = None   # the TOML as read, with what it extends merged in

    @property
    def n_steps(self) -> int:
        return int(round((self.stop_time - self.start_time) / self.step_size))

    def error(self, key: str, message: str) -> ScenarioError:
        return ScenarioError(self.file, key, message)

    def fmus_for_variant(self, variant: str | None) -> dict[str, FmuSpec]:
        """The FMU specs of the system a variant flies, with its replacements applied: the
        scenario's own, or those of the variant's ``system`` file, where an FMU takes the
        parameters of the scenario's FMU of the same key too (over its own; those of another
        model only where it has them)."""
        if variant is None:
            return dict(self.fmus)
        v = self.variants[variant]
        out: dict[str, FmuSpec] = {}
        for name, spec in self._variant_base_fmus(v).items():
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
                                base_dir=spec.base_dir, files=frozenset(files),
                                optional=spec.optional - set(override.get("parameters", {})))
        return out

    def _variant_base_fmus(self, v: VariantSpec) -> dict[str, FmuSpec]:
        if v.system is None:
            return self.fmus
        out: dict[str, FmuSpec] = {}
        for name, spec in v.system.fmus.items():
            own = self.fmus.get(name)
            if own is not None:
                same = own.fmu == spec.fmu
                spec = FmuSpec(name=name, fmu=spec.fmu, parameters={**spec.parameters, **own.parameters},
                               key=own.key if same else spec.key, base_dir=spec.base_dir,
                               files=frozenset((spec.files - set(own.parameters)) | own.files),
                               optional=frozenset() if same else frozenset(set(own.parameters) - set(spec.parameters)))
            out[name] = spec
        return out

    def connections_for_variant(self, variant: str | None) -> list[ConnectionSpec]:
        """The connections of the system a variant flies (see :meth:`fmus_for_variant`)."""
        v = self.variants[variant] if variant is not None else None
        return list(v.system.connections) if v is not None and v.system is not None else list(self.connections)

    def agree_for_variant(self, variant: str | None) -> list[AgreeSpec]:
        """The [[agree]] entries of the system a variant flies."""
        v = self.variants[variant] if variant is not None else None
        return list(v.system.agree) if v is not None and v.system is not None else list(self.agree)


def split_signal(name: str) -> tuple[str, str]:
    """Split "fmu.variable" at the first dot (variable names may contain dots)."""
    fmu, _, var = name.partition(".")
    return fmu, var
