"""The FMU Container of fmu-manipulation-toolbox: a C runtime that assembles FMUs into one
FMU, built here with the toolbox's Python API from a :class:`SystemSpec` (or from the FMUs of
an SSP archive) and run through fmpy, in its Jacobi mode or in its sequential mode, which
steps the embedded FMUs one after another in the listed order (Gauss-Seidel)."""
from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from .capture import CapturedOutput
from .system import EngineRun, SystemSpec, split_signal

ALGORITHMS = ("jacobi", "gauss-seidel")


def _container_value(type_: str, value: Any) -> str:
    if type_ == "Boolean":
        return "true" if value else "false"
    if type_ == "Real":
        return repr(float(value))      # the shortest text that reads back to the same double
    return str(value)


def run_container(spec: SystemSpec, ssp: str | Path | None = None,
                  algorithm: str = "jacobi") -> EngineRun:
    """Assemble the system into an FMU Container (fmu-manipulation-toolbox) and run it
    with fmpy (what the toolbox and the container print is captured, and quoted when
    they fail); see :func:`_run_container`."""
    out = CapturedOutput()
    try:
        with out:
            return _run_container(spec, ssp, algorithm)
    except Exception as e:
        tail = " | ".join(line for line in out.text.splitlines()[-5:] if line.strip())
        raise RuntimeError(f"the FMU Container failed: {e}" + (f" (it printed: {tail})" if tail else "")) from e


def _run_container(spec: SystemSpec, ssp: str | Path | None = None,
                   algorithm: str = "jacobi") -> EngineRun:
    """Assemble the system into an FMU Container (fmu-manipulation-toolbox) and run it
    with fmpy: Jacobi mode, or sequential mode (Gauss-Seidel in ``spec.order``). With
    ``ssp`` the FMUs come from the archive (``spec`` read from it by system_from_ssp)."""
    import shutil
    import tempfile

    if algorithm not in ALGORITHMS:
        raise ValueError(f"the container has no {algorithm!r} mode")
    spec.refuse_conversions("the FMU Container", "its links cannot express (a link joins two variables, "
                            "and its SSP reader skips ssc:LinearTransformation)")
    sequential = algorithm == "gauss-seidel"
    notes = [f"FMU Container of fmu-manipulation-toolbox, {'sequential' if sequential else 'Jacobi'} "
             f"mode, components in the order {', '.join(spec.order)}"]
    tmp = Path(tempfile.mkdtemp(prefix="quadfmu-container-"))
    try:
        path = _assemble(spec, ssp, sequential, tmp)
        values = _fly(spec, path, tmp / "unzipped")
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    n, h, t0 = spec.n_steps, spec.step_size, spec.start_time
    return EngineRun(engine="container", source="system" if ssp is None else str(ssp),
                     names=list(spec.record), time=t0 + np.arange(n + 1) * h, values=values, notes=notes)


def _event_variables(spec: SystemSpec) -> list[tuple[str, str, str]]:
    """(instance, variable, type) of every variable an event sets: the container's inputs."""
    return sorted({(inst, var, type_) for _, inst, var, type_, _ in spec.events})


def _assemble(spec: SystemSpec, ssp: str | Path | None, sequential: bool, tmp: Path) -> Path:
    """The container FMU built in ``tmp`` from copies of the FMUs (from the archive with
    ``ssp``): the components in ``spec.order``, their links and start values, the event
    variables as its inputs and the recorded signals as its outputs."""
    import shutil
    import zipfile

    from fmu_manipulation_toolbox.assembly import AssemblyNode

    files: dict[str, str] = {}
    for inst in spec.order:
        src = spec.instances[inst]
        name = Path(src).name
        if name in files.values():
            name = f"{Path(src).stem}_{inst}.fmu"
        if ssp is not None:
            with zipfile.ZipFile(ssp) as zf:
                (tmp / name).write_bytes(zf.read(src))
        else:
            shutil.copy(src, tmp / name)
        files[inst] = name
    node = AssemblyNode("quadfmu_container.fmu", step_size=spec.step_size, sequential=sequential,
                        auto_link=False, auto_input=False, auto_output=False)
    for inst in spec.order:
        node.add_fmu(files[inst])
    for src, out, dst, inp in spec.connections:
        node.add_link(files[src], out, files[dst], inp)
    for inst, params in spec.parameters.items():
        for var, type_, value in params:
            node.add_start_value(files[inst], var, _container_value(type_, value))
    for inst, var, _ in _event_variables(spec):
        node.add_input(f"{inst}.{var}", files[inst], var)
    for sig in spec.record:
        inst, var = split_signal(sig)
        node.add_output(files[inst], var, sig)
    node.make_fmu(tmp)
    return tmp / "quadfmu_container.fmu"


def _fly(spec: SystemSpec, path: Path, unzip: Path) -> np.ndarray:
    """Run the container FMU at ``path`` through fmpy over the spec's grid, the events set
    on its inputs before the step that starts at their time; the rows read after
    initialization and after each step."""
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave

    md = read_model_description(str(path))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=extract(str(path), str(unzip)),
                    modelIdentifier=md.coSimulation.modelIdentifier, instanceName="container")
    setters = {"Real": fmu.setReal, "Integer": fmu.setInteger, "Boolean": fmu.setBoolean,
               "String": fmu.setString}
    fmu.instantiate()
    # the container's inputs start from the scenario's start values of those variables
    start = {(inst, var): value for inst, ps in spec.parameters.items() for var, _, value in ps}
    for inst, var, type_ in _event_variables(spec):
        if (inst, var) in start:
            setters[type_]([vr[f"{inst}.{var}"]], [start[(inst, var)]])
    n, h, t0 = spec.n_steps, spec.step_size, spec.start_time
    fmu.setupExperiment(startTime=t0, stopTime=t0 + n * h)
    fmu.enterInitializationMode()
    fmu.exitInitializationMode()
    by_type: dict[str, tuple[list[int], list[int]]] = {}      # type -> (columns, value references)
    for j, sig in enumerate(spec.record):
        cols, refs = by_type.setdefault(spec.record_type(sig), ([], []))
        cols.append(j)
        refs.append(vr[sig])
    getters = {"Real": fmu.getReal, "Integer": fmu.getInteger, "Boolean": fmu.getBoolean}
    values = np.empty((n + 1, len(spec.record)))

    def read(row):
        for type_, (cols, refs) in by_type.items():
            values[row, cols] = getters[type_](refs)

    read(0)
    by_step = spec.events_by_step()
    for k in range(n):
        for inst, var, type_, value in by_step.get(k, ()):
            setters[type_]([vr[f"{inst}.{var}"]], [value])
        fmu.doStep(currentCommunicationPoint=t0 + k * h, communicationStepSize=h)   # raises on failure
        read(k + 1)
    fmu.terminate()
    fmu.freeInstance()
    return values
