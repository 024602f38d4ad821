"""What a run produces: the record, the metrics and criteria, the log, the status.

:class:`RunResult` is one run (one variant of a scenario); :class:`VariantsResult` is a
comparison (one RunResult per variant and the comparisons between them). Both have
``runs`` (variant -> RunResult), ``status``, ``message``, ``passed`` and ``bad_input``, so
a caller needs no type test to treat them alike.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from enum import Enum
from typing import Any

import numpy as np

from .fmi2 import status_name

__all__ = ["RunStatus", "LogEntry", "MetricValue", "CriterionResult", "ComparisonResult",
           "RunResult", "VariantsResult", "json_number"]


class RunStatus(str, Enum):
    """How a run ended: every step made; an FMU call failed; the abort guard stopped it."""
    COMPLETED = "completed"
    FAILED = "failed"
    DIVERGED = "diverged"

    def __str__(self) -> str:
        return self.value

    __format__ = str.__format__


@dataclass(frozen=True)
class LogEntry:
    status: int
    category: str
    message: str

    def as_dict(self) -> dict[str, Any]:
        return {"status": status_name(self.status),
                "category": self.category, "message": self.message}



def json_number(x: float) -> float | None:
    """A float for JSON: None for +inf, -inf and NaN."""
    if x is None:
        return None
    x = float(x)
    return x if math.isfinite(x) else None


def _describe(x: float) -> str:
    if math.isnan(x):
        return "nan"
    return "+inf" if x > 0 else "-inf"


@dataclass
class MetricValue:
    name: str
    kind: str
    components: list[float]          # one per component (one for scalar metrics)
    vector: bool                     # reported as a list
    labels: list[str] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)
    na: str = ""          # why the metric does not apply to the system (then its value is NaN)

    @property
    def value(self) -> float | list[float]:
        return list(self.components) if self.vector else self.components[0]

    def json_value(self) -> float | None | list[float | None]:
        if self.vector:
            return [json_number(c) for c in self.components]
        return json_number(self.components[0])

    def json_notes(self) -> list[str]:
        out = list(self.notes)
        if self.na:
            return out + [self.na]
        for i, c in enumerate(self.components):
            if not math.isfinite(c):
                out.append(f"{self._prefix(i)}value is {_describe(c)}, written as null")
        return out

    def json_flags(self) -> str | list[str | None] | None:
        """None when every component is finite (or the metric is n/a); else "+inf"/"-inf"/"nan"
        (per component)."""
        if self.na or all(math.isfinite(c) for c in self.components):
            return None
        flags = [None if math.isfinite(c) else _describe(c) for c in self.components]
        return flags if self.vector else flags[0]

    def _prefix(self, i: int) -> str:
        if not self.vector:
            return ""
        label = self.labels[i] if i < len(self.labels) else str(i)
        return f"component {i} ({label}): "


@dataclass
class CriterionResult:
    name: str
    metric: str
    op: str
    limit: float
    value: float
    passed: bool
    note: str = ""
    na: str = ""          # why the criterion does not apply (its metric is n/a); it then passes

    def as_dict(self) -> dict[str, Any]:
        d = {"name": self.name, "metric": self.metric, "value": json_number(self.value),
             "op": self.op, "limit": json_number(self.limit) if math.isfinite(self.limit) else str(self.limit),
             "passed": self.passed}
        if self.na:
            d["na"] = self.na
        if self.note:
            d["note"] = self.note
        return d


@dataclass
class ClaimResult:
    """A published result set against the simulation: ``agrees`` (never a verdict of the run),
    ``ratio`` = simulation / paper per component."""
    name: str
    metric: str
    paper: float | list[float]
    value: float | list[float]
    ratio: float | list[float]
    agrees: bool
    op: str | None = None
    rtol: float = 0.25
    source: str = ""
    role: str = "prediction"
    note: str = ""
    na: str = ""          # why the claim does not apply (its metric is n/a)

    @property
    def verdict(self) -> str:
        return "n/a" if self.na else "agrees" if self.agrees else "differs"

    def as_dict(self) -> dict[str, Any]:
        def js(v):
            return [json_number(x) for x in v] if isinstance(v, list) else json_number(v)
        d: dict[str, Any] = {"name": self.name, "metric": self.metric, "paper": js(self.paper),
                             "simulation": js(self.value), "ratio": js(self.ratio),
                             "verdict": self.verdict, "role": self.role}
        if self.op is not None:
            d["op"] = self.op
        else:
            d["rtol"] = self.rtol
        if self.source:
            d["source"] = self.source
        if self.na:
            d["na"] = self.na
        if self.note:
            d["note"] = self.note
        return d


@dataclass
class ComparisonResult:
    name: str
    metric: str
    variant: str
    op: str
    value: float | list[float]
    against: dict[str, float | list[float]]
    passed: bool
    note: str = ""

    def as_dict(self) -> dict[str, Any]:
        def js(v):
            return [json_number(x) for x in v] if isinstance(v, list) else json_number(v)
        d = {"name": self.name, "metric": self.metric, "variant": self.variant, "op": self.op,
             "value": js(self.value), "against": {k: js(v) for k, v in self.against.items()},
             "passed": self.passed}
        if self.note:
            d["note"] = self.note
        return d


@dataclass
class RunResult:
    """The outcome of one simulation run (one variant): the record and its verdict."""
    scenario: str
    variant: str | None
    algorithm: str
    in_process: bool
    step_size: float
    start_time: float
    stop_time: float
    names: list[str]
    time: np.ndarray
    values: np.ndarray               # shape (len(time), len(names))
    status: RunStatus = RunStatus.COMPLETED
    message: str = ""
    failure: dict[str, Any] | None = None   # phase, fmu, call, status, t
    steps: int = 0                   # completed steps
    wall_s: float = 0.0              # stepping loop only
    total_s: float = 0.0             # loading, initialization, stepping, freeing, metrics
    order: list[str] = field(default_factory=list)
    logs: dict[str, list[LogEntry]] = field(default_factory=dict)
    metrics: dict[str, MetricValue] = field(default_factory=dict)
    criteria: list[CriterionResult] = field(default_factory=list)
    claims: list[ClaimResult] = field(default_factory=list)   # never part of ``passed``
    passed: bool = False
    notes: list[str] = field(default_factory=list)             # scenario [[agree]] notes
    # metrics that do not apply to the system flown (metric -> why; ResolvedSystem.not_applicable)
    not_applicable: dict[str, str] = field(default_factory=dict)
    # the buffer as read after initialization (row 0) and after each step (row k + 1):
    # what the connections carried; ``values`` is its time-aligned form (align_rows)
    exchanged: np.ndarray | None = None
    sampled_at_start: np.ndarray | None = None    # per signal, see sampled_at_step_start

    @property
    def signals(self) -> dict[str, np.ndarray]:
        return {n: self.values[:, i] for i, n in enumerate(self.names)}

    def signal(self, name: str) -> np.ndarray:
        try:
            return self.values[:, self.names.index(name)]
        except ValueError:
            raise KeyError(f"signal {name!r} was not recorded (recorded: {', '.join(self.names)})") from None

    @property
    def sim_s(self) -> float:
        """Simulation time reached (the last recorded communication point)."""
        return float(self.time[-1]) if len(self.time) else self.start_time

    @property
    def bad_input(self) -> bool:
        """The run failed before stepping: an FMU refused to instantiate or initialize."""
        return bool(self.failure) and self.failure.get("phase") in ("instantiation", "initialization")

    @property
    def runs(self) -> dict[str | None, "RunResult"]:
        """The runs of this outcome: this one (see :class:`VariantsResult`)."""
        return {self.variant: self}


@dataclass
class VariantsResult:
    """The outcome of a comparison: one RunResult per variant plus comparisons."""
    scenario: str
    variants: dict[str, RunResult]
    comparisons: list[ComparisonResult]
    passed: bool

    @property
    def runs(self) -> dict[str | None, RunResult]:
        """The runs of this outcome, by variant (the same interface as RunResult's)."""
        return dict(self.variants)

    @property
    def status(self) -> RunStatus:
        for r in self.variants.values():
            if r.status != RunStatus.COMPLETED:
                return r.status
        return RunStatus.COMPLETED

    @property
    def message(self) -> str:
        return "; ".join(f"{n}: {r.message}" for n, r in self.variants.items() if r.message)

    @property
    def bad_input(self) -> bool:
        return any(r.bad_input for r in self.variants.values())
