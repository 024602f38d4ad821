"""The scenario file format: what a scenario file says, read into the dataclasses of this
module.

This docstring is the one description of the format; ``python -m
quadfmu.orchestrator.schemadoc > docs/scenario-format.md`` makes its page (a test keeps the
page current, and checks that the example below is a scenario the reader takes and names every
key the reader takes).

A scenario is a TOML file that describes one co-simulation experiment: which FMUs take
part, how their variables are connected, timed events, what to record, a divergence
guard, metrics, pass/fail criteria, published results to set against them, plots and
optionally several variants of the same system to compare.
``quadfmu.orchestrator.read_scenario`` reads a file into these dataclasses without loading
any FMU; ``quadfmu.orchestrator.resolve.resolve_system`` then checks every variable reference
against each FMU's model description. Every problem is a :class:`ScenarioError` whose ``str()``
is one line naming the file and the key, array entries numbered from 0 (``connections[0]`` is
the first ``[[connections]]``)::

    scenarios/x.toml: connections[3].to: unknown variable 'position.p_q' (did you mean 'p_x'?)

The keys
--------

Every key, with an example value (times in seconds; "optional" keys may be left out)::

    [scenario]
    name = "lemniscate"            # optional, default: the file name
    description = "..."            # optional
    step_size = 0.01               # s, > 0
    stop_time = 55.0               # s, > start_time, a whole number of steps
    start_time = 0.0               # optional, default 0
    algorithm = "gauss-seidel"     # optional: "gauss-seidel" (default) or "jacobi"

    [fmus.plant]                   # the key is the instance name
    fmu = "QuadPlant"              # model name (resolved by the caller's resolver) or a path
                                   # ending in .fmu, relative to the scenario file
    parameters = { m = 0.55, ground = true }   # optional: start values of parameters and
                                   # inputs, set before initialization, typed by the model
                                   # description; dotted names may be written quoted
                                   # ("body.m" = 1) or as nested tables
    files = { table_file = "path.csv" }        # optional: String start values that name
                                   # files, relative to the scenario file, passed as absolute
                                   # paths (see Files below)
    slot = "plant"                 # optional: the place the FMU takes in the application's
                                   # system (see Models, algorithms and slots below)
    feedthrough = false            # optional: no output depends directly on an input (for an
                                   # FMU that declares no ModelStructure/Outputs dependencies)

    [fmus.plant.models.QuadPlant]  # optional: start values only where this FMU is the model
    parameters = { substeps = 4 }  # QuadPlant (its modelName), checked there as any other

    [fmus.plant.algorithms.jacobi] # optional: start values only for runs of this algorithm
    parameters = { substeps = 8 }  # ("gauss-seidel" or "jacobi"), over the others

    [fmus.reference]
    fmu = "QuadReference"

    [fmus.position]
    fmu = "QuadPositionController"

    [[connections]]                # one scalar connection, output -> input (Real, Integer or
    from = "plant.p_x"             # Boolean, the same type at both ends)
    to = "position.p_x"
    factor = -1.0                  # optional, Real only: the input takes factor * output +
    offset = 0.0                   # offset (SSP's LinearTransformation); default 1 and 0

    [[connections]]                # every output P+X of `from` to the input Q+X of `to`
    from = "reference"
    to = "position"
    match = "name"
    prefix_from = ""               # P, optional
    prefix_to = ""                 # Q, optional
    exclude = ["psi_d_ddot"]       # optional, output or input names
    factor = 1.0                   # optional: on every pair, as above
    offset = 0.0

    [[events]]                     # set inputs (not connected) or tunable parameters at the
    time = 4.5                     # communication point of `time`
    set = { "position.mode" = 1 }

    [record]                       # recorded besides every connection source and every
    signals = ["position.T", "plant.*"]   # signal used by [abort], metrics and plots

    [abort]                        # stop when a signal is NaN/Inf or |value| > max_abs
    signals = ["plant.p_x", "plant.p_y", "plant.p_z"]
    max_abs = 1000.0               # optional

    [metrics.rmse_m]
    kind = "rmse"                  # rmse | max | min | final | mean | settle_time | integral
                                   # | max_abs | change | ratio | slope | value
    signals = ["plant.p_x", "plant.p_y", "plant.p_z"]
    minus = ["reference.p_d_x", "reference.p_d_y", "reference.p_d_z"]  # optional: signals
                                   # or numbers
    window = [15.0, "end"]         # optional: [t0, t1], numbers, "start" or "end"

    [metrics.settle_s]
    kind = "settle_time"
    signals = ["plant.p_x", "plant.p_y", "plant.p_z"]
    minus = ["reference.p_d_x", "reference.p_d_y", "reference.p_d_z"]
    divide = "plant.m"             # optional signal or number; samples with a zero divisor
                                   # are left out
    reduce = "norm"                # optional: Euclidean norm across the components per
                                   # sample, or "angle": atan2(v_1, v_0) of two signals,
                                   # unwrapped
    window = [12.0, "end"]
    threshold = 0.1                # settle_time only: the bound |v| enters and stays below
    wrap = true                    # optional: wrap the difference to (-pi, pi]
    models = { plant = "QuadPlant" }   # optional: written for these models; where another
                                   # model lacks a signal, the metric is n/a (see below)

    [metrics.published_rmse_m]     # kind = "value": numbers written beside the computed
    kind = "value"                 # metrics (no signals), e.g. a published figure
    values = [0.0373, 0.058, 0.0189]

    [[criteria]]                   # what the simulation itself must satisfy; the criteria
    name = "tracking_rmse"         # decide the exit code. name: optional, default the metric
    metric = "rmse_m"
    op = "<="                      # <=, <, >=, >
    limit = 0.01
    variants = ["ours"]            # optional: the variants it applies to (default: all)

    [[claims]]                     # a published result set against a metric: shown paper
    name = "RMSE z"                # against simulation with the ratio and "agrees" or
    metric = "rmse_m"              # "differs"; a claim never decides the exit code.
    paper = 0.0189                 # name: optional, default the metric; paper: a number or,
                                   # for a vector metric, an array
    rtol = 0.5                     # a value: agrees when |metric / paper - 1| <= rtol
                                   # (optional, default 0.25)
    component = 2                  # optional: one component of a vector metric
    source = "Table 2"             # optional: where the paper says it
    role = "prediction"            # optional: "prediction" (default) or "calibration" (what
                                   # a parameter was fitted to; quadfmu calibrate reads these)
    note = "..."                   # optional
    variants = ["ours"]            # optional: the variants it applies to (default: all)

    [[claims]]
    name = "convergence within 3 s"
    metric = "settle_s"
    paper = 3.0
    op = "<="                      # a bound instead of rtol: agrees when metric op paper

    [[plots]]
    file = "position_error.png"    # relative to the output folder
    title = "Position error"       # optional
    kind = "time"                  # optional: time (default) | xy | xyz
    signals = ["plant.p_x"]
    minus = ["reference.p_d_x"]    # optional
    labels = ["e_x [m]"]           # optional
    xlabel = "time [s]"            # optional
    ylabel = "m"                   # optional
    overlay = ["reference.p_d_x"]  # optional dashed references, one per signal
    hline = [0.1, "position.T_max"]   # optional numbers or signals drawn as bounds (time)
    invert = ["y"]                 # optional axes drawn inverted ("x", "y"; "z" for xyz)
    unwrap = true                  # optional, time plots of angles: each signal drawn
                                   # without its 2 pi jumps and on the branch of its overlay

    [variants.ours]                # optional: a comparison of variants of the system
    label = "ours"                 # optional legend label (default: the name)
    description = "..."            # optional
    fmus.position.fmu = "QuadPositionController"     # optional: another FMU for a key
    fmus.position.parameters = { use_integral = false }   # optional, merged over the base's
    fmus.reference.files = { table_file = "other.csv" }   # optional

    [variants.nested]
    fmus.position.fmu = "QuadPositionNested"

    [variants.split]               # optional: the variant flies another system: the FMUs,
    label = "two controller FMUs"  # connections and [[agree]] of that file (relative to this
    system = "base/split.toml"     # one; it may extend another); an FMU of the same key takes
                                   # the scenario's parameters too (of another model: those it has)

    [[comparisons]]                # a variant's metric against other variants'
    name = "ours no worse than nested"   # optional
    metric = "rmse_m"
    variant = "ours"
    op = "<="
    against = ["nested"]

    [summary]
    metrics = ["rmse_m"]           # columns of the variant table (default: all scalar metrics)

    [[agree]]                      # values that should be the same
    variables = ["plant.m", "position.m"]   # two or more variables with start values
    note = "the controller assumes another mass than the plant has"   # optional
    rtol = 0.0                     # optional relative tolerance for numbers
    models = { plant = "QuadPlant" }   # optional: only where these FMUs are these models

    [sweep]                        # optional: a design of runs for quadfmu sweep (its grammar:
    samples = 10                   # orchestrator/README.md, "Sweeps"); a single run ignores it
    seed = 7
    map = ["plant.m", "plant.b_x"]
    color = "rmse_m"
    grid = { "plant.m" = "0.5:0.6:3", "plant.b_x" = [0.0, 0.5] }
    sample = { "plant.b_y" = "uniform(-1, 1)" }
    tie = { "position.m" = "plant.m" }

Composition: ``extends``
------------------------

A scenario can start from another one and say only what differs::

    extends = "base/quadrotor.toml"    # relative to this file; the base may extend another

    [scenario]
    name = "circle"                    # a base's name is never inherited
    stop_time = 22.0

    [fmus.plant]
    parameters = { ground = false }    # merged key by key into the base's parameters

    [metrics]
    final_error_m = { remove = true }  # a value { remove = true } deletes the base's key

    [[criteria]]                       # names one of the base's criteria: these keys change it
    name = "yaw: final yaw error"
    limit = 0.01

    [[criteria]]                       # a new entry in the named one's place
    replace = "tracking decays: final ||e_p|| < 0.1 mm"
    name = "tracking: final ||e_p|| < 0.5 mm"
    metric = "final_error_m"
    op = "<"
    limit = 5e-4

    [[plots]]
    file = "yaw.png"
    remove = true                      # deletes the named entry

    [fmus.controller]                  # a table with replace = true takes the base's place
    replace = true                     # whole (its keys are not merged with the base's)
    fmu = "QuadPositionController"

Tables merge key by key (a table with ``replace = true`` is taken whole); any other value
replaces the base's. Five arrays of tables merge
entry by entry, each by one key: ``[[criteria]]``, ``[[comparisons]]`` and ``[[claims]]`` by
``name`` (a criterion without one by its ``metric``), ``[[plots]]`` by ``file``, ``[[agree]]``
by ``variables``. An entry that names one of the base's changes it, ``replace = "<name>"``
swaps the named entry for the new one, ``remove = true`` deletes it, and any other entry is
appended. Other arrays (``[[connections]]``, ``[[events]]``) replace the base's whole. Relative
paths in a base (``.fmu`` files, ``files = {...}``) stay relative to the base's own folder. A
missing base, a cycle, and a ``remove`` or ``replace`` of something the base lacks are errors
that name the file and key. ``quadfmu run`` writes the merged scenario to ``scenario.json`` in
the output folder, so what was flown can be read in one place. A scenario that extends another
inherits its ``[sweep]`` table, merged key by key like any table (``sweep = { remove = true }``
drops it).

Models, algorithms and slots
----------------------------

A system is written for its FMUs, and an FMU of another model may take one's place: a
variant's ``fmus.KEY.fmu``, a scenario that extends another and names another ``fmu``, or
``quadfmu.Scenario.swap``. What is said for one model only says so with ``models``, so
that another model in that place is not asked for variables it does not have, while a
misspelt name is still an error where the entry applies:

* ``[fmus.KEY.models.MODEL]`` ``parameters``: start values set only where the FMU ``KEY``
  is the model ``MODEL`` (the ``modelName`` of its model description), checked there as
  any other start value and left out elsewhere. The FMU's own ``parameters`` apply to any
  model in its place, and over the model's: a value that a scenario extending this one, a
  variant, a sweep or ``Scenario.set`` gives the FMU wins.
* ``[[agree]]`` with ``models = { KEY = "MODEL", ... }``: the entry applies only where each
  of these FMUs is that model.
* ``[metrics.NAME]`` with ``models``: where the FMUs are those models the metric's signals
  are checked as any other; where another model is in a place and lacks one of them, the
  metric is n/a: its value is NaN with the note ``n/a: plant.on_ground not in the system
  (written for plant = QuadPlant; plant is ...)``, and a criterion, claim or comparison on
  it is reported n/a with that note; an n/a criterion does not fail the run.
* A model named in ``models`` must be one the resolver knows or the model of an FMU of
  the system.

``[fmus.KEY.algorithms.ALGORITHM]`` ``parameters`` are start values for runs of that
algorithm only (``quadfmu run --algorithm jacobi``, a scenario's ``algorithm``, and
``quadfmu export-ssp`` for that algorithm, which writes them into the archive): a setting
that depends on the master, such as a controller told how many steps of lag a Jacobi
master adds, is taken from the master. They apply over ``parameters`` and ``models``, and
are checked as any other.

``slot`` names the place an FMU takes in the application's system. The orchestrator only
carries it: quadfmu checks an FMU of another model than its own in a slot against the
slot's contract before a run (docs/slots/): a required port the FMU lacks, or does not
connect, is one line naming the port.

``feedthrough = false`` tells the master that no output of the FMU depends directly on an
input, for an FMU whose model description declares no ModelStructure/Outputs dependencies
(which FMI 2.0 reads as every output depending on every input, so that Gauss-Seidel
refuses a loop through it); a model description that declares such a dependency is not
overridden (an error names it). ``feedthrough = true`` makes every output depend on every
input.

Conversions on connections
--------------------------

A connection with a ``factor`` and an ``offset`` gives the input ``factor * output +
offset``, computed by the master when the input is set: at the communication point the
connection carries, as a connection without one. They apply to Real connections (SSP 1.0's
``ssc:LinearTransformation``, which is for continuous values); on a connection by name,
to every pair. ``quadfmu export-ssp`` writes them as ``ssc:LinearTransformation`` on the
``ssd:Connection``; docs/interop.md says which engines apply them.

Files
-----

FMI 2.0 has no file type: a file reaches an FMU as a String parameter holding its path,
and nothing in a model description says which Strings are paths. A scenario says so with
``files = { name = "path" }`` next to ``parameters`` (also in a variant's ``fmus.KEY.files``): a
relative path is taken relative to the scenario file's folder, and the FMU gets the absolute
path as the start value of ``name``, so the scenario works from any working directory. The FMU
reads the file itself, in the process that runs it, so the path must be valid there: an FMU run
by a host on another machine needs the file at the same path on that machine. The orchestrator
does not open the file: a missing or malformed file is the FMU's to report, as an invalid
parameter when initialization ends (one line naming the parameter and the file, exit code 2).

Agreements and warnings
-----------------------

FMUs often carry one physical value as separate parameters, such as
the mass of the plant and the mass the controller assumes. An ``[[agree]]`` entry lists such
variables; their values are taken before the run (the scenario's value, else the start value
in the model description). When they differ, the run prints one note naming them and their
values (``note: plant.m = 0.6 and position.m = 0.55 differ (agree[0]): ...``) and metrics.json
lists it under ``scenario_notes``. It is a note and not an error: a mismatch is a legitimate
model-error experiment, and it does not change the exit code. The run summary also shows every
distinct message that an FMU logged with status fmi2Warning (at most five per FMU;
metrics.json keeps them under ``fmu_messages``): an FMU that had to deviate from what it was
asked to do, such as a plant clipping a command at its actuator limit, says so there.

Plots
-----

``unwrap = true`` is for angles that a unit outputs wrapped (a yaw from Euler angles)
and compares with one that is not: each signal is unwrapped along its samples (a change of more
than pi from one sample to the next is taken as a wrap) and shifted by the multiple of 2 pi that
puts its first sample within pi of its overlay; the overlay is drawn as it is. A signal that
really turns a full turn away from its overlay still shows it.

Metrics
-------

Per sample ``v_i = wrap((s_i - minus_i) / divide)``, optionally reduced to the norm
or, for two signals, to the angle atan2(v_1, v_0) unwrapped along the window; only samples in
the window count. ``final`` is the value at the window end, ``change`` and ``ratio`` compare it
with the value at the window start (``v(t1) - v(t0)``, ``v(t1) / v(t0)``), ``slope`` is the
least-squares slope dv/dt (with ``reduce = "angle"``: an angular rate). ``settle_time`` is the
time from the window start until ``|v|`` enters and stays below ``threshold`` up to the window
end: ``t_j - t0`` with ``t_j`` the first sample after the last one at or above the threshold; 0
if always below, +inf if not below at the end. Several signals without ``reduce`` give a list.
In metrics.json +inf, -inf and NaN are written as ``null``, with ``"nonfinite": {metric:
"+inf"}`` and an explanation under ``"notes"``. A list metric passes a criterion when every
component passes; the reported value is the worst component. NaN never passes.
"""
from __future__ import annotations

import dataclasses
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
    # ``models.M.parameters``: start values applied only where the FMU is the model M (the
    # modelName of its model description), checked there as any other
    models: dict[str, dict[str, Any]] = field(default_factory=dict)
    # ``algorithms.A.parameters``: start values applied only when the run's algorithm is A
    algorithms: dict[str, dict[str, Any]] = field(default_factory=dict)
    # ``feedthrough``: None (the model description's ModelStructure), False (no output
    # depends directly on an input) or True (every output on every input)
    feedthrough: bool | None = None
    slot: str | None = None        # the place the FMU takes in the application's system

    def parameters_for(self, model: str, algorithm: str | None) -> dict[str, tuple[Any, str]]:
        """Name -> (value, key) of the start values for the model ``model`` under
        ``algorithm``: ``models.<model>`` (the model's values in this place), then
        ``parameters`` and ``files`` over them (what any file or a script sets for the place),
        then ``algorithms.<algorithm>`` over both."""
        out = {name: (value, f"{self.key}.models.{model}.parameters.{name}")
               for name, value in self.models.get(model, {}).items()}
        for name, value in self.parameters.items():
            out[name] = (value, f"{self.key}.{'files' if name in self.files else 'parameters'}.{name}")
        for name, value in (self.algorithms.get(algorithm, {}) if algorithm else {}).items():
            out[name] = (value, f"{self.key}.algorithms.{algorithm}.parameters.{name}")
        return out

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
    factor: float = 1.0            # target = factor * source + offset (ssc:LinearTransformation)
    offset: float = 0.0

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
    # FMU key -> model the metric was written for: where another model is in that place and
    # lacks one of its signals, the metric is n/a (with a note), not an error
    models: dict[str, str] | None = None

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
    # FMU key -> model: the entry applies only where each of these FMUs is that model
    models: dict[str, str] | None = None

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
class ScenarioSpec:
    """What a scenario file describes, validated (:func:`quadfmu.orchestrator.read_scenario`).
    The Python API's ``quadfmu.Scenario`` holds one of these and makes changed copies."""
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
            out[name] = dataclasses.replace(spec, fmu=fmu, parameters=params, key=key,
                                            files=frozenset(files),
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
                mine = {a: dict(p) for a, p in spec.algorithms.items()}
                for a, p in own.algorithms.items():
                    mine.setdefault(a, {}).update(p)
                theirs = set(own.parameters) | {n for p in own.algorithms.values() for n in p}
                spec = dataclasses.replace(
                    spec, parameters={**spec.parameters, **own.parameters},
                    key=own.key if same else spec.key,
                    files=frozenset((spec.files - set(own.parameters)) | own.files),
                    optional=frozenset() if same else frozenset(theirs - set(spec.parameters)),
                    models={m: {**spec.models.get(m, {}), **own.models.get(m, {})}
                            for m in {**spec.models, **own.models}},
                    algorithms=mine, feedthrough=own.feedthrough if same and own.feedthrough is not None else spec.feedthrough,
                    slot=spec.slot or own.slot)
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
