"""Writes the plan file of quadfmu's C host (fmi_host.c) for a scenario's system.

The plan lists, in the host's terms (FMU numbers and value references), what the
quadfmu orchestrator would do with the scenario: FMUs and their extracted folders,
start values, recorded signals (the buffer columns) and connections as input <- column,
each with its type (Real, Integer or Boolean), the columns that hold a value of the
communication point under Gauss-Seidel (``hold``), the stepping and initialization orders,
the time grid and the algorithm. The host has no events: a scenario it flies gives its
timed sequence by an FMU (the sequencer), so a scenario with ``[[events]]`` is refused.
"""
from __future__ import annotations

import zipfile
from pathlib import Path
from urllib.parse import quote

_TYPE = {"Real": "R", "Integer": "I", "Enumeration": "I", "Boolean": "B", "String": "S"}
#: the types the host connects and records
_SIGNAL = ("Real", "Integer", "Enumeration", "Boolean")


def _enc(text: str) -> str:
    return quote(str(text), safe="/._-:{}")


def _value(type_: str, value) -> str:
    if type_ == "Real":
        return repr(float(value))
    if type_ == "Boolean":
        return "1" if value else "0"
    if type_ in ("Integer", "Enumeration"):
        return str(int(value))
    return _enc(value)


def _unzip(path: Path, unzip_root: Path, dirs: dict) -> Path:
    path = Path(path).resolve()
    if path not in dirs:
        d = Path(unzip_root) / f"{len(dirs)}-{path.stem}"
        with zipfile.ZipFile(path) as zf:
            zf.extractall(d)
        dirs[path] = d.resolve()
    return dirs[path]


def write_single_plan(fmu: Path, plan_file: Path, unzip_root: Path, n_steps: int,
                      step_size: float = 0.01) -> list[str]:
    """The plan of one FMU on its own: start values, every Real, Integer and Boolean
    output recorded, no connections. Returns the recorded names."""
    from fmpy import read_model_description

    md = read_model_description(str(fmu), validate=False)
    d = _unzip(fmu, unzip_root, {})
    ident = md.coSimulation.modelIdentifier
    lines = ["quadfmu-c-host-plan 2", f"step_size {step_size!r}", "start_time 0.0",
             f"stop_time {n_steps * step_size!r}", f"n_steps {n_steps}", "algorithm gauss-seidel",
             f"fmu 0 {_enc(ident)} {_enc(ident)} {_enc(md.guid)} {_enc(d)}"]
    names = []
    for v in md.modelVariables:
        if v.causality == "output" and v.type in _SIGNAL:
            lines.append(f"record 0 {_TYPE[v.type]} {v.valueReference} {_enc(v.name)}")
            names.append(v.name)
    lines += ["order 0", "init_order 0"]
    Path(plan_file).write_text("\n".join(lines) + "\n")
    return names


def write_plan(scenario, resolver, algorithm: str, plan_file: Path, unzip_root: Path,
               n_steps: int | None = None, followers: dict | None = None,
               follow: str = "position") -> list[str]:
    """Write the plan; returns the recorded signal names (the CSV columns after time).

    ``followers`` (label -> .fmu path) adds FMUs that get the parameters and connected
    inputs of the instance ``follow`` by variable name, stepped right after it, with every
    Real output recorded; they feed nothing back."""
    import dataclasses

    from quadfmu.orchestrator import read_scenario, prepare_system

    sc = read_scenario(scenario)
    if n_steps is not None:
        sc = dataclasses.replace(sc, stop_time=sc.start_time + n_steps * sc.step_size)
    refs, system, plan = prepare_system(sc, resolver, algorithm=algorithm)
    if plan.events:
        raise ValueError(f"{scenario}: the C host has no events; give the timed sequence by an FMU "
                         "(QuadSequencer)")
    names = list(system.fmus)
    index = {n: i for i, n in enumerate(names)}
    unzip_root = Path(unzip_root)
    dirs: dict[Path, Path] = {}
    lines = ["quadfmu-c-host-plan 2",
             f"step_size {sc.step_size!r}", f"start_time {sc.start_time!r}",
             f"stop_time {sc.start_time + plan.n_steps * sc.step_size!r}", f"n_steps {plan.n_steps}",
             f"algorithm {algorithm}"]
    for name in names:
        path, info = Path(refs[name][0]).resolve(), refs[name][1]
        d = _unzip(path, unzip_root, dirs)
        lines.append(f"fmu {index[name]} {_enc(name)} {_enc(info.model_identifier)} {_enc(info.guid)} "
                     f"{_enc(d)}")
    for name in names:
        for var, value in system.parameters[name]:
            lines.append(f"param {index[name]} {_TYPE[var.type]} {var.vr} {_value(var.type, value)}")
    col = {}
    for name in names:
        for var in system.record_vars[name]:
            col[f"{name}.{var.name}"] = len(col)
            lines.append(f"record {index[name]} {_TYPE[var.type]} {var.vr} {_enc(f'{name}.{var.name}')}")
    assert list(col) == list(system.recorded)      # the master's buffer columns
    # Gauss-Seidel: the columns that hold, during a step, an output without feedthrough of a
    # unit stepped before its destination at its communication-point value
    if plan.held is not None:
        for c, src in zip(plan.held.tolist(), plan.held_from.tolist()):
            lines.append(f"hold {c} {src}")
    for name in names:
        for var, c in plan.inputs[name]:
            lines.append(f"link {index[name]} {_TYPE[var.type]} {var.vr} {c}")
    recorded = list(system.recorded)
    extra = []
    if followers:
        from fmpy import read_model_description

        params = {v.name: (v, value) for v, value in system.parameters[follow]}
        for label, path in followers.items():
            md = read_model_description(str(path), validate=False)
            i = len(names) + len(extra)
            extra.append(i)
            variables = {v.name: v for v in md.modelVariables}
            lines.append(f"fmu {i} {_enc(label)} {_enc(md.coSimulation.modelIdentifier)} {_enc(md.guid)} "
                         f"{_enc(_unzip(path, unzip_root, dirs))}")
            for name, (var, value) in params.items():
                if name in variables:
                    lines.append(f"param {i} {_TYPE[var.type]} {variables[name].valueReference} "
                                 f"{_value(var.type, value)}")
            for v in md.modelVariables:
                if v.causality == "output" and v.type == "Real":
                    col[f"{label}.{v.name}"] = len(col)
                    lines.append(f"record {i} R {v.valueReference} {_enc(f'{label}.{v.name}')}")
                    recorded.append(f"{label}.{v.name}")
            for link in system.links:
                if link.dst_fmu == follow and link.dst.name in variables:
                    lines.append(f"link {i} {_TYPE[link.dst.type]} {variables[link.dst.name].valueReference} "
                                 f"{col[f'{link.src_fmu}.{link.src.name}']}")
    def with_followers(order):
        # the followers step right after the instance they follow, so they see its inputs
        out = []
        for n in order:
            out.append(str(index[n]))
            if n == follow:
                out += [str(i) for i in extra]
        return " ".join(out)

    lines.append("order " + with_followers(plan.order))
    lines.append("init_order " + with_followers(plan.init_order))
    Path(plan_file).write_text("\n".join(lines) + "\n")
    return recorded
