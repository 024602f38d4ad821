"""Stimuli of the compliance runs: start values, events and the Real inputs at every
step, either generic (a multisine around each input's start value) or replayed from a
Jacobi run of a scenario with our orchestrator (a connected Integer or Boolean input is
replayed as its start value and an event at every change)."""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from .config import DEFAULT_STEP_SIZE, DEFAULT_STEPS



@dataclass
class Stimulus:
    """What one FMU is fed in the checks' runs (JSON-serializable).

    ``inputs`` names Real inputs; ``values[k]`` holds their values set before the
    step from t_k (row 0 also during initialization). ``events`` are (k, name,
    type, value) set before the step from t_k. ``parameters`` are start values
    (name -> (type, value)) set before initialization.
    """
    source: str
    step_size: float
    n_steps: int
    start_time: float = 0.0
    parameters: dict[str, tuple[str, Any]] = field(default_factory=dict)
    inputs: list[str] = field(default_factory=list)
    values: list[list[float]] = field(default_factory=list)
    events: list[tuple[int, str, str, Any]] = field(default_factory=list)

    def to_json(self) -> dict:
        return {"source": self.source, "step_size": self.step_size, "n_steps": self.n_steps,
                "start_time": self.start_time,
                "parameters": {k: list(v) for k, v in self.parameters.items()},
                "inputs": list(self.inputs), "values": self.values,
                "events": [list(e) for e in self.events]}

    @classmethod
    def from_json(cls, d: dict) -> "Stimulus":
        return cls(source=d["source"], step_size=float(d["step_size"]), n_steps=int(d["n_steps"]),
                   start_time=float(d.get("start_time", 0.0)),
                   parameters={k: (v[0], v[1]) for k, v in d.get("parameters", {}).items()},
                   inputs=list(d.get("inputs", [])), values=d.get("values", []),
                   events=[tuple(e) for e in d.get("events", [])])

    def applies_to(self, md) -> bool:
        """The FMU has every input and event variable named here, with the same type."""
        by_name = {v.name: v for v in md.modelVariables}
        for name in self.inputs:
            v = by_name.get(name)
            if v is None or v.type != "Real" or v.causality != "input":
                return False
        for _, name, type_, _ in self.events:
            v = by_name.get(name)
            if v is None or v.type != type_ or v.causality not in ("input", "parameter"):
                return False
        return True

    def without_parameters(self, note: str) -> "Stimulus":
        return Stimulus(source=f"{self.source}; {note}", step_size=self.step_size,
                        n_steps=self.n_steps, start_time=self.start_time, parameters={},
                        inputs=self.inputs, values=self.values, events=self.events)


def generic_stimulus(md, n_steps: int = DEFAULT_STEPS, step_size: float = DEFAULT_STEP_SIZE) -> Stimulus:
    """Start values, and each Real input excited around its start value.

    Input i gets start + a * (sin(2 pi f_i t) + 0.5 sin(2 pi 2.7 f_i t + i)) with
    a = 0.1 * max(1, |start|) and f_i = 0.2 + 0.13 i Hz.
    """
    ins = [v for v in md.modelVariables if v.causality == "input" and v.type == "Real"]
    t = np.arange(n_steps + 1) * step_size
    cols = []
    for i, v in enumerate(ins):
        s = float(v.start) if v.start is not None else 0.0
        a = 0.1 * max(1.0, abs(s))
        f = 0.2 + 0.13 * i
        cols.append(s + a * (np.sin(2 * np.pi * f * t) + 0.5 * np.sin(2 * np.pi * 2.7 * f * t + i)))
    values = np.array(cols).T.tolist() if cols else [[] for _ in t]
    return Stimulus(source=f"generic: start values, multisine on {len(ins)} Real inputs",
                    step_size=step_size, n_steps=n_steps, inputs=[v.name for v in ins],
                    values=values)


def scenario_stimuli(scenario_path, resolver, n_steps: int | None = DEFAULT_STEPS,
                     variant: str | None = None) -> tuple[dict[str, Stimulus], dict[str, str]]:
    """Replay stimuli of each instance of a scenario, from a Jacobi run of its system.

    Returns (instance key -> stimulus, instance key -> model name or .fmu path).
    """
    import dataclasses

    from quadfmu.orchestrator import read_scenario, prepare_system, run_system

    sc = read_scenario(scenario_path)
    n = sc.n_steps if n_steps is None else min(int(n_steps), sc.n_steps)
    short = dataclasses.replace(sc, stop_time=sc.start_time + n * sc.step_size)
    refs, system, plan = prepare_system(short, resolver, variant=variant, algorithm="jacobi")
    result = run_system(refs, plan)
    if result.status != "completed" or result.steps < n:
        raise RuntimeError(f"{sc.file}: the run for the stimuli did not complete: {result.message}")
    col = {name: i for i, name in enumerate(result.names)}
    out: dict[str, Stimulus] = {}
    models: dict[str, str] = {}
    for name, spec in system.fmus.items():
        links = [l for l in system.links if l.dst_fmu == name and l.dst.type == "Real"]
        inputs = [l.dst.name for l in links]
        cols = [col[f"{l.src_fmu}.{l.src.name}"] for l in links]
        values = result.exchanged[:n + 1, cols].tolist() if cols else [[] for _ in range(n + 1)]
        params = {v.name: (v.type, value) for v, value in system.parameters[name]}
        events = [(k, v.name, v.type, value) for k, fmu, pairs in plan.events if fmu == name
                  for v, value in pairs]
        # a connected Integer or Boolean input: its value at t0 as a start value, then an
        # event at every point where it changes (what the connection set before that step)
        for l in system.links:
            if l.dst_fmu != name or l.dst.type == "Real":
                continue
            conv = bool if l.dst.type == "Boolean" else int
            seq = [conv(x) for x in result.exchanged[:n + 1, col[f"{l.src_fmu}.{l.src.name}"]].tolist()]
            params[l.dst.name] = (l.dst.type, seq[0])
            events += [(k, l.dst.name, l.dst.type, seq[k]) for k in range(1, n + 1) if seq[k] != seq[k - 1]]
        events.sort(key=lambda e: e[0])
        where = f" variant {variant}," if variant else ""
        out[name] = Stimulus(source=f"scenario {sc.name},{where} instance '{name}', {n} steps",
                             step_size=sc.step_size, n_steps=n, start_time=sc.start_time,
                             parameters=params, inputs=inputs, values=values, events=events)
        models[name] = spec.fmu
    return out, models


def stimuli_for_scenario(fmus: Mapping[str, Path], scenario, variant: str | None, n_steps: int,
                         models) -> dict[str, Stimulus]:
    """The stimulus of each FMU (label -> .fmu path) replayed from a scenario, whose model
    names ``models()`` resolves: an FMU gets the stimulus of the scenario's instance of the
    same model, else the inputs (not the parameters) of an instance with the same inputs."""
    from fmpy import read_model_description

    from quadfmu.orchestrator.command import LazyModels

    stims, names = scenario_stimuli(scenario, LazyModels(models), n_steps, variant)
    out: dict[str, Stimulus] = {}
    for label, path in fmus.items():
        md = read_model_description(str(path), validate=False)
        same = [k for k, m in names.items() if m == md.modelName or m == label
                or (m.lower().endswith(".fmu") and Path(m).resolve() == Path(path).resolve())]
        if same:
            out[label] = stims[same[0]]
            continue
        for key, s in stims.items():
            if s.inputs and s.applies_to(md):
                out[label] = s.without_parameters(f"inputs of '{key}' applied to {md.modelName}")
                break
    return out
