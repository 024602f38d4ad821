"""What the engines run and what they give back: a :class:`SystemSpec` (instances, start
values, connections, events and the time grid, by name), made from a scenario or read from
an SSP archive, and an :class:`EngineRun` (the recorded rows)."""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Sequence

import numpy as np


@dataclass
class SystemSpec:
    """A co-simulation system in the engines' terms (names, not value references)."""
    name: str
    instances: dict[str, str]                                    # instance -> .fmu path
    parameters: dict[str, list[tuple[str, str, Any]]]            # instance -> (variable, type, value)
    connections: list[tuple[str, str, str, str]]                 # (src, output, dst, input)
    events: list[tuple[int, str, str, str, Any]]                 # (step k, instance, variable, type, value)
    step_size: float
    start_time: float
    n_steps: int
    record: list[str]                                            # "instance.variable", Real
    notes: list[str] = field(default_factory=list)
    order: list[str] = field(default_factory=list)               # components in listing order
    algorithm: str = "jacobi"                                    # the scenario's algorithm
    connection_types: list[str] = field(default_factory=list)    # per connection; default Real
    record_types: dict[str, str] = field(default_factory=dict)   # per recorded signal; default Real
    # per connection (factor, offset): the input takes factor * output + offset; default (1, 0)
    transformations: list[tuple[float, float]] = field(default_factory=list)

    def connection_type(self, i: int) -> str:
        return self.connection_types[i] if i < len(self.connection_types) else "Real"

    def transformation(self, i: int) -> tuple[float, float]:
        return self.transformations[i] if i < len(self.transformations) else (1.0, 0.0)

    def converted(self) -> list[int]:
        """The connections with a factor or an offset."""
        return [i for i in range(len(self.connections)) if self.transformation(i) != (1.0, 0.0)]

    def refuse_conversions(self, engine: str, why: str) -> None:
        """A ValueError naming the first connection with a factor or an offset, for an engine
        that cannot apply them (``why``)."""
        conv = self.converted()
        if conv:
            src, out, dst, inp = self.connections[conv[0]]
            f, o = self.transformation(conv[0])
            raise ValueError(f"{engine}: {len(conv)} connection(s) with a factor and an offset ({src}.{out} -> "
                             f"{dst}.{inp}: factor {f:g}, offset {o:g}), which {why}")

    def record_type(self, signal: str) -> str:
        return self.record_types.get(signal, "Real")

    def events_by_step(self) -> dict[int, list[tuple[str, str, str, Any]]]:
        """The events as step k -> [(instance, variable, type, value), ...], in their order."""
        by_step: dict[int, list[tuple[str, str, str, Any]]] = {}
        for k, name, var, type_, value in self.events:
            by_step.setdefault(k, []).append((name, var, type_, value))
        return by_step


@dataclass
class EngineRun:
    engine: str
    source: str                      # "system" or the .ssp path
    names: list[str]
    time: np.ndarray
    values: np.ndarray               # (n_steps + 1, len(names))
    notes: list[str] = field(default_factory=list)
    unrecorded: list[str] = field(default_factory=list)   # signals the engine cannot record (NaN)

    def signal(self, name: str) -> np.ndarray:
        return self.values[:, self.names.index(name)]


def split_signal(sig: str) -> tuple[str, str]:
    """``"instance.variable"`` as (instance, variable)."""
    fmu, _, var = sig.partition(".")
    return fmu, var


def jacobi_only(engine: str, algorithm: str) -> None:
    if algorithm != "jacobi":
        raise ValueError(f"{engine} has only a Jacobi algorithm, not {algorithm!r}")


def _event_step(t: float, t0: float, h: float, n: int) -> int:
    """The communication point where an event at t takes effect (as our orchestrator)."""
    k = int(math.ceil((t - t0) / h - 1e-3))
    return min(max(k, 0), n)


def system_from_scenario(scenario, resolver, variant: str | None = None,
                         n_steps: int | None = None, record: Sequence[str] | None = None,
                         algorithm: str = "jacobi") -> SystemSpec:
    """The system of a scenario (a path or a ScenarioSpec), resolved with our scenario rules;
    ``algorithm`` decides the listing order of the components."""
    from quadfmu.orchestrator import ScenarioSpec, read_scenario, prepare_system

    from ..ssp import component_order

    sc = scenario if isinstance(scenario, ScenarioSpec) else read_scenario(scenario)
    refs, system, plan = prepare_system(sc, resolver, variant=variant, algorithm=algorithm)
    n = plan.n_steps if n_steps is None else min(int(n_steps), plan.n_steps)
    events = [(k, fmu, v.name, v.type, value) for k, fmu, pairs in plan.events if k < n
              for v, value in pairs]
    return SystemSpec(
        name=sc.name, instances={name: str(refs[name][0]) for name in system.fmus},
        parameters={name: [(v.name, v.type, value) for v, value in system.parameters[name]]
                    for name in system.fmus},
        connections=[(l.src_fmu, l.src.name, l.dst_fmu, l.dst.name) for l in system.links],
        events=events, step_size=sc.step_size, start_time=sc.start_time, n_steps=n,
        record=list(record) if record is not None else list(system.recorded),
        order=component_order(system, plan), algorithm=plan.algorithm,
        connection_types=[l.src.type for l in system.links],
        record_types={f"{f}.{v.name}": v.type for f in system.fmus for v in system.record_vars[f]},
        transformations=[(l.factor, l.offset) for l in system.links])


def system_from_ssp(path, record: Sequence[str], n_steps: int | None = None,
                    events: bool = True) -> SystemSpec:
    """Time grid and events of an SSP archive written by export_ssp (the engines load the
    rest). ``events=False`` leaves out the events of quadfmu's annotation, which no
    engine reads by itself (the plain archive as the engine's user runs it); ``n_steps``
    may then exceed the archive's steps (a run past its stop time)."""
    from ..ssp import _parse_value, read_experiment

    exp = read_experiment(path)
    if exp.step_size is None:
        raise ValueError(f"{path}: no step size (neither the osp:FixedStepAlgorithm nor the "
                         f"quadfmu annotation)")
    n = exp.n_steps if n_steps is None else int(n_steps) if not events else min(int(n_steps), exp.n_steps)
    timed = []
    for t, sets in exp.events if events else ():
        k = _event_step(t, exp.start_time, exp.step_size, exp.n_steps)
        if k < n:
            timed += [(k, el, con, type_, value) for el, con, type_, value in sets]
    types = [exp.components[a].connectors.get(ac, ("", "Real"))[1] for a, ac, _, _ in exp.connections]
    params = {c.name: [(p, t, _parse_value(t, v)) for p, (t, v) in c.parameters.items()]
              for c in exp.components.values()}
    return SystemSpec(name=exp.name, instances={c.name: c.source for c in exp.components.values()},
                      parameters=params, connections=list(exp.connections), events=timed,
                      step_size=exp.step_size, start_time=exp.start_time, n_steps=n, record=list(record),
                      order=list(exp.components), algorithm=exp.algorithm or "jacobi",
                      connection_types=types, transformations=list(exp.transformations),
                      record_types={sig: exp.components[f].connectors.get(v, ("", "Real"))[1]
                                    for sig in record for f, v in [split_signal(sig)] if f in exp.components})
