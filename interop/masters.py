"""Running a scenario's system on three independent co-simulation engines.

* libcosim (Open Simulation Platform, C++), through libcosimpy;
* Ecos (C++), through ecospy (needs Debian's ``libtbb12``);
* the FMU Container of fmu-manipulation-toolbox (a C runtime that assembles FMUs into
  one FMU, run here through fmpy), in its Jacobi mode and in its sequential mode, which
  steps the embedded FMUs one after another in the listed order (Gauss-Seidel).

Each engine runs either a system built in code from the scenario (instances,
start values, connections) or an SSP archive written by
:func:`quadfmu.interop.ssp.export_ssp`, which the engine loads itself.

What the engines do, and what they cannot express:

* libcosim and Ecos step every instance over [t, t + h) with the inputs of the
  previous communication point, then transfer the outputs: the Jacobi algorithm of our
  orchestrator. Neither has a Gauss-Seidel (sequential) algorithm; the container has
  both. The container is built with the toolbox's Python API from the system (or from
  the contents of our SSP archive: the toolbox's own SSP reader skips parameter
  bindings, so the start values are passed to it from the archive), with the event
  variables as container inputs and the recorded outputs as container outputs; the
  components are listed in the order :func:`quadfmu.interop.ssp.component_order`
  gives. It initializes the embedded FMUs in that order and ignores
  ``dependencies=""`` (it warns of a "loop of links"): in sequential mode, where the
  order must be the stepping order, a unit listed before the sources of its inputs is
  initialized without their values, so the first row can differ there (it is reported
  and not compared); in Jacobi mode units without feedthrough are listed first.
* Neither has timed events in its system description, nor does SSP 1.0. The
  scenario's events are applied from Python between steps instead: at the
  communication point of the event, before the step that starts there (libcosim:
  the override manipulator, which keeps forcing the value afterwards, as nothing
  else writes these variables; Ecos: setting the value on the simulation).
* Integer and Boolean connections (the sequencer's ``mode`` and ``enable``) are made
  with each engine's typed call (libcosim ``connect_integer_variables`` /
  ``connect_boolean_variables``, Ecos ``make_int_connection`` / ``make_bool_connection``;
  the container and the SSP archives type them from the model descriptions). The
  engines record the Real signals only (libcosim has no Boolean time series): the
  discrete signals are compared through the Real signals they drive.
* Time as the FMUs see it in doStep(t, h): our orchestrator passes t0 + k h and h.
  libcosim counts time in integer nanoseconds (a step size must be a whole number of
  them) and passes t = k h converted to seconds and h as the difference of two such
  converted time points: for the lemniscate (h = 0.01 s) t differs from k * 0.01 in
  the last bit at 735 of 5467 steps and h from 0.01 by up to 5e-15 s at nearly every
  step. Ecos passes h exactly but adds it to its time at every step, so t drifts
  from t0 + k h by rounding (2.3e-12 s after 5467 steps). These are the sources of
  the differences between the engines and our orchestrator.

Values are read after initialization (row 0) and after each step; the rows are
the communication points t0 + k h, k = 0 .. N, as in our orchestrator.
"""
from __future__ import annotations

import ctypes
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Sequence

import numpy as np

__all__ = ["SystemSpec", "EngineRun", "system_from_scenario", "system_from_ssp", "run_libcosim",
           "run_ecos", "run_container", "compare", "ENGINES", "ENGINE_ALGORITHMS", "engine_available"]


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
    # "instance.variable" -> Integer | Boolean for the variables that are not Real (the
    # connections are made with that type; the engines record Real signals only: the
    # Integer and Boolean ones are compared through the Real signals they drive)
    types: dict[str, str] = field(default_factory=dict)

    def type_of(self, instance: str, variable: str) -> str:
        t = self.types.get(f"{instance}.{variable}", "Real")
        return "Integer" if t == "Enumeration" else t


def _real_only(record: Sequence[str], types: dict[str, str]) -> list[str]:
    return [s for s in record if types.get(s, "Real") == "Real"]


@dataclass
class EngineRun:
    engine: str
    source: str                      # "system" or the .ssp path
    names: list[str]
    time: np.ndarray
    values: np.ndarray               # (n_steps + 1, len(names))
    notes: list[str] = field(default_factory=list)

    def signal(self, name: str) -> np.ndarray:
        return self.values[:, self.names.index(name)]


def _event_step(t: float, t0: float, h: float, n: int) -> int:
    """The communication point where an event at t takes effect (as our orchestrator)."""
    k = int(math.ceil((t - t0) / h - 1e-3))
    return min(max(k, 0), n)


def system_from_scenario(scenario, resolver, variant: str | None = None,
                         n_steps: int | None = None, record: Sequence[str] | None = None,
                         algorithm: str = "jacobi") -> SystemSpec:
    """The system of a scenario (a path or a Scenario), resolved with our scenario rules;
    ``algorithm`` decides the listing order of the components."""
    from quadfmu.orchestrator import Scenario, load_scenario, prepare_system

    from .ssp import component_order

    sc = scenario if isinstance(scenario, Scenario) else load_scenario(scenario)
    refs, system, plan = prepare_system(sc, resolver, variant=variant, algorithm=algorithm)
    n = plan.n_steps if n_steps is None else min(int(n_steps), plan.n_steps)
    events = [(k, fmu, v.name, v.type, value) for k, fmu, pairs in plan.events if k < n
              for v, value in pairs]
    types = {f"{name}.{v.name}": v.type for name in system.fmus
             for v in system.infos[name].variables.values() if v.type != "Real"}
    return SystemSpec(types=types,
        name=sc.name, instances={name: str(refs[name][0]) for name in system.fmus},
        parameters={name: [(v.name, v.type, value) for v, value in system.parameters[name]]
                    for name in system.fmus},
        connections=[(l.src_fmu, l.src.name, l.dst_fmu, l.dst.name) for l in system.links],
        events=events, step_size=sc.step_size, start_time=sc.start_time, n_steps=n,
        record=_real_only(record if record is not None else system.recorded, types),
        order=component_order(system, plan), algorithm=plan.algorithm)


def system_from_ssp(path, record: Sequence[str], n_steps: int | None = None) -> SystemSpec:
    """Time grid and events of an SSP archive written by export_ssp (the engines load the rest)."""
    from .ssp import _parse_value, read_experiment

    exp = read_experiment(path)
    if exp.step_size is None:
        raise ValueError(f"{path}: no step size (neither the osp:FixedStepAlgorithm nor the "
                         f"quadfmu annotation)")
    n = exp.n_steps if n_steps is None else min(int(n_steps), exp.n_steps)
    events = []
    for t, sets in exp.events:
        k = _event_step(t, exp.start_time, exp.step_size, exp.n_steps)
        if k < n:
            events += [(k, el, con, type_, value) for el, con, type_, value in sets]
    params = {c.name: [(p, t, _parse_value(t, v)) for p, (t, v) in c.parameters.items()]
              for c in exp.components.values()}
    types = {f"{c.name}.{con}": t for c in exp.components.values() for con, (_, t) in c.connectors.items()
             if t != "Real"}
    return SystemSpec(name=exp.name, instances={c.name: c.source for c in exp.components.values()},
                      parameters=params, connections=list(exp.connections), events=events, types=types,
                      step_size=exp.step_size, start_time=exp.start_time, n_steps=n,
                      record=_real_only(record, types),
                      order=list(exp.components), algorithm=exp.algorithm or "jacobi")


def _split(sig: str) -> tuple[str, str]:
    fmu, _, var = sig.partition(".")
    return fmu, var


# --------------------------------------------------------------------------- libcosim


def _libcosim_samples():
    """cosim_observer_slave_get_real_samples, typed (libcosimpy's wrapper trims step 0)."""
    from libcosimpy._internal import libcosimc
    from libcosimpy.CosimObserver import CosimObserver

    fn = libcosimc().cosim_observer_slave_get_real_samples
    fn.restype = ctypes.c_int64
    fn.argtypes = [ctypes.POINTER(CosimObserver), ctypes.c_int, ctypes.c_uint32, ctypes.c_int64,
                   ctypes.c_size_t, ctypes.POINTER(ctypes.c_double), ctypes.POINTER(ctypes.c_int64),
                   ctypes.POINTER(ctypes.c_int64)]
    return fn


def _libcosim_connect_integer(ex):
    """connect_integer_variables: libcosimpy 0.0.6's method calls a wrapper it never defines
    (AttributeError '_CosimExecution__connect_integer_variables'); its wrapper of
    cosim_execution_connect_integer_variables is stored under another name."""
    fn = getattr(ex, "_CosimExecution__connect_int_variables", None)
    if fn is None or hasattr(ex, "_CosimExecution__connect_integer_variables"):
        return ex.connect_integer_variables
    ptr = ex._CosimExecution__ptr
    return lambda out_index, out_ref, in_index, in_ref: fn(ptr, out_index, out_ref, in_index, in_ref)


def _jacobi_only(engine: str, algorithm: str) -> None:
    if algorithm != "jacobi":
        raise ValueError(f"{engine} has only a Jacobi algorithm, not {algorithm!r}")


def run_libcosim(spec: SystemSpec, ssp: str | Path | None = None, algorithm: str = "jacobi") -> EngineRun:
    """Run the system on libcosim: built in code from ``spec``, or loaded from ``ssp``."""
    _jacobi_only("libcosim", algorithm)
    from libcosimpy.CosimEnums import CosimVariableType
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimManipulator import CosimManipulator
    from libcosimpy.CosimObserver import CosimObserver
    from libcosimpy.CosimSlave import CosimLocalSlave

    log_output_level(CosimLogLevel.ERROR)
    h_ns = int(round(spec.step_size * 1e9))
    if abs(h_ns * 1e-9 - spec.step_size) > 1e-15 * max(1.0, spec.step_size):
        raise ValueError(f"libcosim needs a step size of whole nanoseconds, got {spec.step_size!r}")
    notes = ["libcosim fixed-step algorithm (Jacobi)"]
    keep = []
    if ssp is None:
        ex = CosimExecution.from_step_size(h_ns)
        index = {}
        for name, path in spec.instances.items():
            slave = CosimLocalSlave(fmu_path=str(path), instance_name=name)
            keep.append(slave)
            index[name] = ex.add_local_slave(slave)
            if index[name] < 0:
                raise RuntimeError(f"libcosim could not add {name} ({path})")
    else:
        ex = CosimExecution.from_ssp_file(str(ssp), step_size=h_ns)
        index = {name: ex.slave_index_from_instance_name(name) for name in spec.instances}
        missing = [n for n, i in index.items() if i is None]
        if missing:
            raise RuntimeError(f"libcosim did not load components {missing} from {ssp}")
        notes.append("system, start values and connections loaded by libcosim from the SSP archive")
    variables = {}
    for name, i in index.items():
        variables[name] = {v.name.decode(): (v.reference, v.type) for v in ex.slave_variables(i)}

    def vr(name: str, var: str) -> int:
        try:
            return variables[name][var][0]
        except KeyError:
            raise KeyError(f"libcosim: {name} has no variable {var!r}") from None

    if ssp is None:
        setters = {"Real": ex.real_initial_value, "Integer": ex.integer_initial_value,
                   "Boolean": ex.boolean_initial_value, "String": ex.string_initial_value}
        for name, params in spec.parameters.items():
            for var, type_, value in params:
                if not setters[type_](index[name], vr(name, var), value):
                    raise RuntimeError(f"libcosim refused the start value {name}.{var} = {value!r}")
        connect = {"Real": ex.connect_real_variables, "Integer": _libcosim_connect_integer(ex),
                   "Boolean": ex.connect_boolean_variables}
        for src, out, dst, inp in spec.connections:
            if connect[spec.type_of(src, out)](index[src], vr(src, out), index[dst], vr(dst, inp)) != 0:
                raise RuntimeError(f"libcosim refused the connection {src}.{out} -> {dst}.{inp}")
    obs = CosimObserver.create_time_series(buffer_size=spec.n_steps + 1)   # the default keeps 10000
    ex.add_observer(obs)
    man = CosimManipulator.create_override()
    ex.add_manipulator(man)
    rec = [(_split(s), s) for s in spec.record]
    for (name, var), _ in rec:
        obs.start_time_series(index[name], vr(name, var), CosimVariableType.REAL)
    set_fns = {"Real": man.slave_real_values, "Integer": man.slave_integer_values,
               "Boolean": man.slave_boolean_values, "String": man.slave_string_values}
    by_step: dict[int, list] = {}
    for k, name, var, type_, value in spec.events:
        by_step.setdefault(k, []).append((name, var, type_, value))
    if spec.events:
        notes.append(f"{len(spec.events)} event value(s) applied between steps by the override "
                     f"manipulator")
    k = 0
    for k_ev in sorted(by_step) + [spec.n_steps]:
        if k_ev > k:
            if not ex.step(k_ev - k):
                raise RuntimeError(f"libcosim failed stepping from t = {spec.start_time + k * spec.step_size:g} s: "
                                   f"{ex.status()}")
            k = k_ev
        for name, var, type_, value in by_step.get(k_ev, ()):
            if k_ev == 0:
                raise ValueError("libcosim: an event at the start time cannot be applied "
                                 "before initialization; give it as a start value")
            if not set_fns[type_](index[name], [vr(name, var)], [value]):
                raise RuntimeError(f"libcosim refused the event {name}.{var} = {value!r}")
    n = spec.n_steps + 1
    fn = _libcosim_samples()
    values = np.empty((n, len(rec)))
    for j, ((name, var), sig) in enumerate(rec):
        buf = (ctypes.c_double * n)()
        steps = (ctypes.c_int64 * n)()
        times = (ctypes.c_int64 * n)()
        got = fn(obs.ptr(), index[name], vr(name, var), 0, n, buf, steps, times)
        if got != n or steps[0] != 0 or steps[n - 1] != n - 1:
            raise RuntimeError(f"libcosim recorded {got} samples of {sig}, expected {n}")
        values[:, j] = np.frombuffer(buf, dtype=np.float64, count=n)
    time_ns = np.frombuffer(times, dtype=np.int64, count=n)
    del ex, obs, man, keep
    return EngineRun(engine="libcosim", source="system" if ssp is None else str(ssp),
                     names=list(spec.record), time=spec.start_time + time_ns * 1e-9, values=values,
                     notes=notes)


# --------------------------------------------------------------------------- Ecos


def run_ecos(spec: SystemSpec, ssp: str | Path | None = None, algorithm: str = "jacobi") -> EngineRun:
    """Run the system on Ecos: built in code from ``spec``, or loaded from ``ssp``.

    Ecos extracts an archive into the temporary folder and leaves it there; the run
    uses a private temporary folder (TMPDIR) that is removed afterwards.
    """
    _jacobi_only("ecos", algorithm)
    import os
    import shutil
    import tempfile

    private = tempfile.mkdtemp(prefix="quadfmu-ecos-")
    old = os.environ.get("TMPDIR")
    os.environ["TMPDIR"] = private
    try:
        return _run_ecos(spec, ssp)
    finally:
        if old is None:
            os.environ.pop("TMPDIR", None)
        else:
            os.environ["TMPDIR"] = old
        shutil.rmtree(private, ignore_errors=True)


def _run_ecos(spec: SystemSpec, ssp: str | Path | None) -> EngineRun:
    from ecospy.EcosSimulation import EcosSimulation
    from ecospy.EcosSimulationStructure import EcosSimulationStructure
    from ecospy.lib import EcosLib

    from .ssp import PARAMETER_SET

    EcosLib.set_log_level("err")
    notes = ["Ecos fixed-step algorithm (Jacobi)"]
    structure = None
    if ssp is None:
        structure = EcosSimulationStructure()
        for name, path in spec.instances.items():
            structure.add_model(name, str(path))
        connect = {"Real": structure.make_real_connection, "Integer": structure.make_int_connection,
                   "Boolean": structure.make_bool_connection}
        for src, out, dst, inp in spec.connections:
            connect[spec.type_of(src, out)](f"{src}::{out}", f"{dst}::{inp}")
        params = {f"{name}::{var}": value for name, ps in spec.parameters.items() for var, _, value in ps}
        if params:
            structure.add_parameter_set(PARAMETER_SET, params)
        sim = EcosSimulation(structure=structure, step_size=spec.step_size)
    else:
        sim = EcosSimulation(ssp_path=str(ssp), step_size=spec.step_size)
        notes.append("system, start values and connections loaded by Ecos from the SSP archive")
    try:
        has_params = any(spec.parameters.values())
        if not sim.init(spec.start_time, PARAMETER_SET if has_params else None):
            raise RuntimeError(f"Ecos failed to initialize: {EcosLib.get_last_error()}")
        ids = [f"{name}::{var}" for name, var in map(_split, spec.record)]
        get = sim.get_real
        n = spec.n_steps
        values = np.empty((n + 1, len(ids)))
        times = np.empty(n + 1)
        values[0] = [get(i) for i in ids]
        times[0] = sim.get_time()
        setters = {"Real": sim.set_real, "Integer": sim.set_integer, "Boolean": sim.set_bool,
                   "String": sim.set_string}
        by_step: dict[int, list] = {}
        for k, name, var, type_, value in spec.events:
            by_step.setdefault(k, []).append((f"{name}::{var}", type_, value))
        if spec.events:
            notes.append(f"{len(spec.events)} event value(s) set on the simulation between steps")
        for k in range(n):
            for ident, type_, value in by_step.get(k, ()):
                if k == 0:
                    raise ValueError("Ecos: an event at the start time cannot be applied before "
                                     "initialization; give it as a start value")
                setters[type_](ident, value)
            sim.step(1)
            values[k + 1] = [get(i) for i in ids]
            times[k + 1] = sim.get_time()
        sim.terminate()
    finally:
        sim.free()
        if structure is not None:
            structure.free()
    drift = float(np.max(np.abs(times - (spec.start_time + np.arange(n + 1) * spec.step_size))))
    if drift > 0:
        notes.append(f"Ecos time drifts from t0 + k h by up to {drift:.2g} s (accumulated additions)")
    return EngineRun(engine="ecos", source="system" if ssp is None else str(ssp), names=list(spec.record),
                     time=times, values=values, notes=notes)


# --------------------------------------------------------------------------- FMU Container


def _container_value(type_: str, value: Any) -> str:
    if type_ == "Boolean":
        return "true" if value else "false"
    if type_ == "Real":
        return repr(float(value))      # the shortest text that reads back to the same double
    return str(value)


class _CapturedOutput:
    """Redirect this process's file descriptors 1 and 2 (which the toolbox's builder and
    the container's C runtime print to) into a file; ``text`` holds what was printed."""

    def __enter__(self):
        import os
        import sys
        import tempfile

        sys.stdout.flush()
        sys.stderr.flush()
        self._file = tempfile.TemporaryFile(mode="w+b")
        self._saved = [os.dup(1), os.dup(2)]
        os.dup2(self._file.fileno(), 1)
        os.dup2(self._file.fileno(), 2)
        return self

    def __exit__(self, *exc):
        import os
        import sys

        sys.stdout.flush()
        sys.stderr.flush()
        for fd, saved in zip((1, 2), self._saved):
            os.dup2(saved, fd)
            os.close(saved)
        self._file.seek(0)
        self.text = self._file.read().decode("utf-8", "replace")
        self._file.close()
        return False


def run_container(spec: SystemSpec, ssp: str | Path | None = None,
                  algorithm: str = "jacobi") -> EngineRun:
    """Assemble the system into an FMU Container (fmu-manipulation-toolbox) and run it
    with fmpy (what the toolbox and the container print is captured, and quoted when
    they fail); see :func:`_run_container`."""
    out = _CapturedOutput()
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
    import zipfile

    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave
    from fmu_manipulation_toolbox.assembly import AssemblyNode

    if algorithm not in ENGINE_ALGORITHMS["container"]:
        raise ValueError(f"the container has no {algorithm!r} mode")
    sequential = algorithm == "gauss-seidel"
    notes = [f"FMU Container of fmu-manipulation-toolbox, {'sequential' if sequential else 'Jacobi'} "
             f"mode, components in the order {', '.join(spec.order)}"]
    tmp = Path(tempfile.mkdtemp(prefix="quadfmu-container-"))
    try:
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
        event_vars = sorted({(inst, var, type_) for _, inst, var, type_, _ in spec.events})
        for inst, var, _ in event_vars:
            node.add_input(f"{inst}.{var}", files[inst], var)
        for sig in spec.record:
            inst, var = _split(sig)
            node.add_output(files[inst], var, sig)
        node.make_fmu(tmp)
        path = tmp / "quadfmu_container.fmu"
        md = read_model_description(str(path))
        vr = {v.name: v.valueReference for v in md.modelVariables}
        fmu = FMU2Slave(guid=md.guid, unzipDirectory=extract(str(path), str(tmp / "unzipped")),
                        modelIdentifier=md.coSimulation.modelIdentifier, instanceName="container")
        setters = {"Real": fmu.setReal, "Integer": fmu.setInteger, "Boolean": fmu.setBoolean,
                   "String": fmu.setString}
        fmu.instantiate()
        # the container's inputs start from the scenario's start values of those variables
        start = {(inst, var): value for inst, ps in spec.parameters.items() for var, _, value in ps}
        for inst, var, type_ in event_vars:
            if (inst, var) in start:
                setters[type_]([vr[f"{inst}.{var}"]], [start[(inst, var)]])
        n, h, t0 = spec.n_steps, spec.step_size, spec.start_time
        fmu.setupExperiment(startTime=t0, stopTime=t0 + n * h)
        fmu.enterInitializationMode()
        fmu.exitInitializationMode()
        rec = [vr[s] for s in spec.record]
        values = np.empty((n + 1, len(rec)))
        values[0] = fmu.getReal(rec)
        by_step: dict[int, list] = {}
        for k, inst, var, type_, value in spec.events:
            by_step.setdefault(k, []).append((vr[f"{inst}.{var}"], type_, value))
        for k in range(n):
            for ref, type_, value in by_step.get(k, ()):
                setters[type_]([ref], [value])
            fmu.doStep(currentCommunicationPoint=t0 + k * h, communicationStepSize=h)   # raises on failure
            values[k + 1] = fmu.getReal(rec)
        fmu.terminate()
        fmu.freeInstance()
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    return EngineRun(engine="container", source="system" if ssp is None else str(ssp),
                     names=list(spec.record), time=t0 + np.arange(n + 1) * h, values=values, notes=notes)


ENGINES = {"libcosim": run_libcosim, "ecos": run_ecos, "container": run_container}
#: the co-simulation algorithms of each engine
ENGINE_ALGORITHMS = {"libcosim": ("jacobi",), "ecos": ("jacobi",), "container": ("jacobi", "gauss-seidel")}


#: how to install an engine that is missing (they come with quadfmu's test extras)
ENGINE_INSTALL = {
    "libcosim": "pip install 'quadfmu[test]' (or: pip install libcosimpy)",
    "ecos": "pip install 'quadfmu[test]' (or: pip install ecospy) and apt-get install libtbb12",
}


def engine_available(engine: str) -> tuple[bool, str]:
    """Whether the engine's Python package and native libraries load here, and why not."""
    try:
        if engine == "libcosim":
            import libcosimpy.CosimExecution  # noqa: F401
            from libcosimpy._internal import libcosimc
            libcosimc()
        elif engine == "ecos":
            import ecospy.EcosSimulation  # noqa: F401
        elif engine == "container":
            import fmu_manipulation_toolbox.assembly  # noqa: F401
        else:
            return False, f"unknown engine {engine!r}"
    except (ImportError, OSError) as e:
        hint = f"; install it with: {ENGINE_INSTALL[engine]}" if engine in ENGINE_INSTALL else ""
        return False, f"{type(e).__name__}: {e}{hint}"
    return True, ""


# --------------------------------------------------------------------------- comparison


@dataclass
class Agreement:
    signal: str
    max_abs: float            # largest |a - b| over the compared rows
    scale: float              # max(1, largest |a|)
    at_time: float


def compare(names: Sequence[str], a: np.ndarray, b: np.ndarray, time: np.ndarray,
            first_row: int = 0) -> list[Agreement]:
    """Per signal: the largest absolute difference of two records on the same grid, from
    row ``first_row`` on."""
    if a.shape != b.shape:
        raise ValueError(f"records differ in shape: {a.shape} vs {b.shape}")
    a, b, time = a[first_row:], b[first_row:], time[first_row:]
    d = np.abs(a - b)
    d[np.isnan(a) & np.isnan(b)] = 0.0
    d[np.isnan(d)] = np.inf
    out = []
    for j, name in enumerate(names):
        i = int(np.argmax(d[:, j]))
        out.append(Agreement(signal=name, max_abs=float(d[i, j]),
                             scale=max(1.0, float(np.nanmax(np.abs(a[:, j])))), at_time=float(time[i])))
    return out


@dataclass
class Column:
    """One engine run against our run of the same algorithm."""
    engine: str
    algorithm: str
    source: str                       # "system" or "SSP"
    agreement: list[Agreement]        # from ``first_row`` on
    first_row: int                    # 1 when the first row is not compared (see ``first_row_note``)
    first_row_note: str = ""

    @property
    def label(self) -> str:
        ssp = " (SSP)" if self.source == "SSP" else ""
        return f"{self.engine} {self.algorithm}{ssp}"


def _first_row_differs(engine: str, names: Sequence[str], ours: np.ndarray, theirs: np.ndarray) -> str:
    d = np.abs(ours - theirs)
    bad = [(names[j], float(d[j])) for j in np.flatnonzero(~(d == 0) & ~(np.isnan(ours) & np.isnan(theirs)))]
    if not bad:
        return ""
    worst = max(bad, key=lambda x: x[1])
    return (f"row 0 not compared: {len(bad)} signal(s) differ after initialization (largest "
            f"{worst[0]}, by {worst[1]:.3g}): the {engine} initializes its FMUs in the listed "
            f"(stepping) order and ignores dependencies=\"\", so a unit listed before the sources "
            f"of its inputs is initialized without their values")


def agreement_report(scenario_path, resolver, engines=None, ssp: bool = False,
                     algorithms: Sequence[str] = ("jacobi", "gauss-seidel")) -> dict:
    """Run the scenario with our orchestrator under each algorithm and on each available
    engine that has it (from the system built in code, and with ``ssp`` also from an SSP
    archive of it); compares the raw records (RunResult.exchanged, what was read after
    initialization and after each step). Returns {"references": {algorithm: RunResult},
    "columns": [Column, ...], "skipped": {engine: reason}}."""
    import tempfile

    from quadfmu.orchestrator import run_scenario

    refs: dict[str, Any] = {}
    columns: list[Column] = []
    skipped: dict[str, str] = {}
    wanted = list(engines or ENGINES)
    for engine in wanted:
        ok, why = engine_available(engine)
        if not ok:
            skipped[engine] = why
    with tempfile.TemporaryDirectory(prefix="quadfmu_ssp_") as tmp:
        for algorithm in algorithms:
            runnable = [e for e in wanted if e not in skipped and algorithm in ENGINE_ALGORITHMS[e]]
            if not runnable:
                continue
            ref = run_scenario(scenario_path, resolver=resolver, algorithm=algorithm, plots=False)
            if ref.status != "completed":
                raise RuntimeError(f"our {algorithm} run {ref.status}: {ref.message}")
            refs[algorithm] = ref
            spec = system_from_scenario(scenario_path, resolver, record=ref.names, algorithm=algorithm)
            archives = {}
            if ssp:
                from .ssp import export_ssp
                # libcosim and Ecos refuse connections to the system's own connectors
                for with_connectors in (True, False):
                    a = Path(tmp) / f"{algorithm}-{int(with_connectors)}.ssp"
                    export_ssp(scenario_path, a, resolver=resolver, system_connectors=with_connectors,
                               algorithm=algorithm)
                    archives[with_connectors] = a
            for engine in runnable:
                sources = [("system", spec, None)]
                if ssp:
                    a = archives[engine == "container"]
                    sources.append(("SSP", system_from_ssp(a, ref.names), a))
                for source, sp, archive in sources:
                    run = ENGINES[engine](sp, ssp=archive, algorithm=algorithm)
                    ours = ref.exchanged[:, [ref.names.index(s) for s in run.names]]   # the Real signals
                    note = _first_row_differs(engine, run.names, ours[0], run.values[0]) \
                        if engine == "container" and algorithm == "gauss-seidel" else ""
                    first = 1 if note else 0
                    columns.append(Column(engine, algorithm, source,
                                          compare(run.names, ours, run.values, ref.time, first),
                                          first, note))
    return {"references": refs, "columns": columns, "skipped": skipped}


def configure(p, default_scenario: str | None = None) -> None:
    """The ``masters`` options; without ``default_scenario`` the scenario must be given."""
    if default_scenario is None:
        p.add_argument("scenario", help="scenario file or name")
    else:
        p.add_argument("scenario", nargs="?", default=default_scenario,
                       help=f"scenario file or name (default: {default_scenario})")
    p.add_argument("--ssp", action="store_true", help="also run each engine from an SSP archive")
    p.add_argument("--engines", default=",".join(ENGINES),
                   help="comma-separated engines (default: %(default)s)")
    p.add_argument("--algorithms", default="jacobi,gauss-seidel",
                   help="comma-separated algorithms to compare (default: %(default)s)")
    p.add_argument("--markdown", action="store_true", help="print a Markdown table")


def command(args, fmus, scenarios=None) -> int:
    """``masters``: ``fmus()`` gives the model name -> .fmu path of the application."""
    from quadfmu.orchestrator.command import UsageError, resolve_scenario_path

    engines = [e.strip() for e in args.engines.split(",") if e.strip()]
    algorithms = [a.strip() for a in args.algorithms.split(",") if a.strip()]
    for e in engines:
        if e not in ENGINES:
            raise UsageError(f"--engines: unknown engine {e!r} (one of {', '.join(ENGINES)})")
    for a in algorithms:
        if a not in ("jacobi", "gauss-seidel"):
            raise UsageError(f"--algorithms: unknown algorithm {a!r} (jacobi or gauss-seidel)")
    path = resolve_scenario_path(args.scenario, scenarios)
    rep = agreement_report(path, fmus(), engines=engines, ssp=args.ssp, algorithms=algorithms)
    cols = rep["columns"]
    for engine, why in rep["skipped"].items():
        print(f"# {engine}: not available ({why})")
    if not cols:
        print("# no engine could run this scenario")
        return 1
    ref = next(iter(rep["references"].values()))
    print(f"# {path.name}: {ref.steps} steps of {ref.step_size} s, {len(cols[0].agreement)} Real signals; "
          "largest |engine - our run of the same algorithm| per signal")
    labels = [c.label for c in cols]
    if args.markdown:
        print("| signal | max(1, max\\|x\\|) | " + " | ".join(labels) + " |")
        print("|---|---:|" + "---:|" * len(labels))
    for j, sig in enumerate(a.signal for a in cols[0].agreement):
        scale = cols[0].agreement[j].scale
        vals = [f"{c.agreement[j].max_abs:.1e}" for c in cols]
        if args.markdown:
            print(f"| `{sig}` | {scale:.3g} | " + " | ".join(vals) + " |")
        else:
            print(f"{sig:<28} {scale:9.3g}  " + "  ".join(f"{n}={v}" for n, v in zip(labels, vals)))
    worst = 0.0
    for c in cols:
        a = max(c.agreement, key=lambda x: x.max_abs / x.scale)
        rel = a.max_abs / a.scale
        worst = max(worst, rel)
        print(f"# {c.label}: largest relative difference {rel:.2e} ({a.signal} at t = {a.at_time:.2f} s, "
              f"|diff| = {a.max_abs:.2e})")
        if c.first_row_note:
            print(f"#   {c.first_row_note}")
    return 0 if worst <= 1e-9 else 1

