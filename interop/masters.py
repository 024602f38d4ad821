"""Running a scenario's system on three independent co-simulation engines.

* libcosim (Open Simulation Platform, C++), through libcosimpy;
* Ecos (C++), through ecospy (its ``libtbb.so.12`` comes from the ``tbb`` wheel, :mod:`.native`);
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
    connection_types: list[str] = field(default_factory=list)    # per connection; default Real
    record_types: dict[str, str] = field(default_factory=dict)   # per recorded signal; default Real

    def connection_type(self, i: int) -> str:
        return self.connection_types[i] if i < len(self.connection_types) else "Real"

    def record_type(self, signal: str) -> str:
        return self.record_types.get(signal, "Real")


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
    return SystemSpec(
        name=sc.name, instances={name: str(refs[name][0]) for name in system.fmus},
        parameters={name: [(v.name, v.type, value) for v, value in system.parameters[name]]
                    for name in system.fmus},
        connections=[(l.src_fmu, l.src.name, l.dst_fmu, l.dst.name) for l in system.links],
        events=events, step_size=sc.step_size, start_time=sc.start_time, n_steps=n,
        record=list(record) if record is not None else list(system.recorded),
        order=component_order(system, plan), algorithm=plan.algorithm,
        connection_types=[l.src.type for l in system.links],
        record_types={f"{f}.{v.name}": v.type for f in system.fmus for v in system.record_vars[f]})


def system_from_ssp(path, record: Sequence[str], n_steps: int | None = None,
                    events: bool = True) -> SystemSpec:
    """Time grid and events of an SSP archive written by export_ssp (the engines load the
    rest). ``events=False`` leaves out the events of quadfmu's annotation, which no
    engine reads by itself (the plain archive as the engine's user runs it); ``n_steps``
    may then exceed the archive's steps (a run past its stop time)."""
    from .ssp import _parse_value, read_experiment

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
                      connection_types=types,
                      record_types={sig: exp.components[f].connectors.get(v, ("", "Real"))[1]
                                    for sig in record for f, v in [_split(sig)] if f in exp.components})


def _split(sig: str) -> tuple[str, str]:
    fmu, _, var = sig.partition(".")
    return fmu, var


# --------------------------------------------------------------------------- libcosim


def _libcosim_samples(c_type=ctypes.c_double):
    """cosim_observer_slave_get_real_samples (or, for ``c_int``, ..._integer_samples), typed
    (libcosimpy's wrapper trims step 0)."""
    from libcosimpy._internal import libcosimc
    from libcosimpy.CosimObserver import CosimObserver

    lib = libcosimc()
    fn = lib.cosim_observer_slave_get_real_samples if c_type is ctypes.c_double else \
        lib.cosim_observer_slave_get_integer_samples
    fn.restype = ctypes.c_int64
    fn.argtypes = [ctypes.POINTER(CosimObserver), ctypes.c_int, ctypes.c_uint32, ctypes.c_int64,
                   ctypes.c_size_t, ctypes.POINTER(c_type), ctypes.POINTER(ctypes.c_int64),
                   ctypes.POINTER(ctypes.c_int64)]
    return fn


def _libcosim_connect_integers(ex):
    """CosimExecution.connect_integer_variables of libcosimpy 0.0.6 calls a wrapper under a
    name it never defined (AttributeError); the wrapper it did define, of the same C
    function (cosim_execution_connect_integer_variables), is called here."""
    wrapped = getattr(ex, "_CosimExecution__connect_int_variables")
    ptr = getattr(ex, "_CosimExecution__ptr")
    return lambda a, va, b, vb: wrapped(ptr, a, va, b, vb)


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
        ex = CosimExecution.from_ssp_file(str(ssp))      # its step size: the archive's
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
        connect = {"Real": ex.connect_real_variables, "Integer": _libcosim_connect_integers(ex),
                   "Boolean": ex.connect_boolean_variables, "String": ex.connect_string_variables}
        for i, (src, out, dst, inp) in enumerate(spec.connections):
            if connect[spec.connection_type(i)](index[src], vr(src, out), index[dst], vr(dst, inp)) != 0:
                raise RuntimeError(f"libcosim refused the connection {src}.{out} -> {dst}.{inp}")
    obs = CosimObserver.create_time_series(buffer_size=spec.n_steps + 1)   # the default keeps 10000
    ex.add_observer(obs)
    man = CosimManipulator.create_override()
    ex.add_manipulator(man)
    rec = [(_split(s), s) for s in spec.record]
    kinds = {}              # signal -> CosimVariableType; libcosim's time series are Real or Integer
    for (name, var), sig in rec:
        t = CosimVariableType(variables[name][var][1])
        if t in (CosimVariableType.REAL, CosimVariableType.INTEGER):
            kinds[sig] = t
            obs.start_time_series(index[name], vr(name, var), t)
    unrecorded = [sig for _, sig in rec if sig not in kinds]
    if unrecorded:
        notes.append(f"not recorded (libcosim's time-series observer has Real and Integer series "
                     f"only): {', '.join(unrecorded)}")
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
    fns = {CosimVariableType.REAL: (_libcosim_samples(ctypes.c_double), ctypes.c_double, np.float64),
           CosimVariableType.INTEGER: (_libcosim_samples(ctypes.c_int), ctypes.c_int, np.intc)}
    values = np.full((n, len(rec)), np.nan)
    time_ns = None
    for j, ((name, var), sig) in enumerate(rec):
        if sig not in kinds:
            continue
        fn, c_type, dtype = fns[kinds[sig]]
        buf = (c_type * n)()
        steps = (ctypes.c_int64 * n)()
        times = (ctypes.c_int64 * n)()
        got = fn(obs.ptr(), index[name], vr(name, var), 0, n, buf, steps, times)
        if got != n or steps[0] != 0 or steps[n - 1] != n - 1:
            raise RuntimeError(f"libcosim recorded {got} samples of {sig}, expected {n}")
        values[:, j] = np.frombuffer(buf, dtype=dtype, count=n)
        time_ns = np.frombuffer(times, dtype=np.int64, count=n).copy()
    if time_ns is None:
        time_ns = np.round(np.arange(n) * spec.step_size * 1e9).astype(np.int64)
    del ex, obs, man, keep
    return EngineRun(engine="libcosim", source="system" if ssp is None else str(ssp),
                     names=list(spec.record), time=spec.start_time + time_ns * 1e-9, values=values,
                     notes=notes, unrecorded=unrecorded)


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
    from .native import preload_tbb
    preload_tbb()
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
                   "Boolean": structure.make_bool_connection, "String": structure.make_string_connection}
        for i, (src, out, dst, inp) in enumerate(spec.connections):
            connect[spec.connection_type(i)](f"{src}::{out}", f"{dst}::{inp}")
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
        getters = {"Real": sim.get_real, "Integer": sim.get_integer, "Boolean": sim.get_bool}
        typed = [(getters[spec.record_type(sig)], i) for sig, i in zip(spec.record, ids)]
        n = spec.n_steps
        values = np.empty((n + 1, len(ids)))
        times = np.empty(n + 1)
        values[0] = [get(i) for get, i in typed]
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
            values[k + 1] = [get(i) for get, i in typed]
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
        by_step: dict[int, list] = {}
        for k, inst, var, type_, value in spec.events:
            by_step.setdefault(k, []).append((vr[f"{inst}.{var}"], type_, value))
        for k in range(n):
            for ref, type_, value in by_step.get(k, ()):
                setters[type_]([ref], [value])
            fmu.doStep(currentCommunicationPoint=t0 + k * h, communicationStepSize=h)   # raises on failure
            read(k + 1)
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
    "ecos": "pip install 'quadfmu[test]' (or: pip install ecospy tbb)",
    "container": "pip install 'quadfmu[check]' (or: pip install fmu-manipulation-toolbox)",
}


def engine_available(engine: str) -> tuple[bool, str]:
    """Whether the engine's Python package and native libraries load here, and why not."""
    try:
        if engine == "libcosim":
            import libcosimpy.CosimExecution  # noqa: F401
            from libcosimpy._internal import libcosimc
            libcosimc()
        elif engine == "ecos":
            from .native import preload_tbb
            preload_tbb()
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
    compared: bool = True     # False: the engine could not record the signal


def compare(names: Sequence[str], a: np.ndarray, b: np.ndarray, time: np.ndarray,
            first_row: int = 0, skip: Sequence[str] = ()) -> list[Agreement]:
    """Per signal: the largest absolute difference of two records on the same grid, from
    row ``first_row`` on; the signals in ``skip`` (not recorded by the engine) are not
    compared (difference 0, ``compared=False``)."""
    if a.shape != b.shape:
        raise ValueError(f"records differ in shape: {a.shape} vs {b.shape}")
    a, b, time = a[first_row:], b[first_row:], time[first_row:]
    d = np.abs(a - b)
    d[np.isnan(a) & np.isnan(b)] = 0.0
    d[np.isnan(d)] = np.inf
    out = []
    for j, name in enumerate(names):
        if name in skip:
            out.append(Agreement(signal=name, max_abs=0.0, scale=1.0, at_time=float(time[0]), compared=False))
            continue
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
    criteria: list | None = None      # the scenario's criteria on the engine's record (SSP runs)
    notes: list[str] = field(default_factory=list)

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


def engine_criteria(scenario, system, run: EngineRun, variant: str | None = None) -> list:
    """The scenario's criteria evaluated on an engine's record, with our metrics code.

    ``run`` holds the values read after initialization and after each of (at least)
    N + 1 steps, N the scenario's steps: what the engine's user records. They are
    time-aligned as our orchestrator aligns its own record
    (:func:`quadfmu.orchestrator.master.align_rows`): a signal an FMU computes in
    doStep(t_k, h) from the inputs at t_k (an output with direct feedthrough) belongs to
    t_k, one computed over the step (a state) to t_k + h; so the step past the stop time
    gives the feedthrough outputs at t_N, as our orchestrator's final step does."""
    from quadfmu.orchestrator.master import align_rows, sampled_at_step_start
    from quadfmu.orchestrator.metrics import evaluate_criteria, evaluate_metrics

    n = scenario.n_steps
    if run.values.shape[0] < n + 2:
        raise ValueError(f"{run.engine}: {run.values.shape[0]} rows recorded, {n + 2} needed")
    values = align_rows(run.values[:n + 2], sampled_at_step_start(system))
    metrics = evaluate_metrics(scenario, run.time[:n + 1], run.names, values)
    return evaluate_criteria(scenario.criteria, metrics, variant)


def _reference(sc, resolver, algorithm: str, variant: str | None):
    from quadfmu.orchestrator import run_scenario

    out = run_scenario(sc, resolver=resolver, algorithm=algorithm, plots=False,
                       variants=[variant] if variant else None)
    ref = out.runs[variant] if variant else out
    if ref.status != "completed":
        raise RuntimeError(f"our {algorithm} run {ref.status}: {ref.message}")
    return ref


def agreement_report(scenario, resolver, engines=None, ssp: bool = False,
                     algorithms: Sequence[str] = ("jacobi", "gauss-seidel"),
                     variant: str | None = None, step_size: float | None = None) -> dict:
    """Run the scenario (a path or a Scenario; one variant: ``variant``, by default the
    first one) with our orchestrator under each algorithm and on each available engine
    that has it, from the system built in code (the scenario's events applied between
    steps); with ``ssp`` also from the archive ``quadfmu export-ssp`` writes by default,
    loaded by the engine itself with nothing applied from here, and the scenario's
    criteria evaluated on what the engine recorded (:func:`engine_criteria`). Compares
    the raw records (RunResult.exchanged, what was read after initialization and after
    each step). ``step_size`` runs the scenario at another step (the stop time kept on
    its grid). An algorithm under which our own run fails or diverges is not compared.
    Returns {"references": {algorithm: RunResult}, "columns": [Column, ...], "skipped":
    {engine: reason}, "failed": {algorithm: message}, "variant": variant}."""
    import dataclasses
    import tempfile

    from quadfmu.orchestrator import Scenario, load_scenario, prepare_system

    sc = scenario if isinstance(scenario, Scenario) else load_scenario(scenario)
    if step_size is not None:
        n = int(round((sc.stop_time - sc.start_time) / step_size))
        sc = dataclasses.replace(sc, step_size=float(step_size), stop_time=sc.start_time + n * float(step_size))
    failed: dict[str, str] = {}
    if variant is None and sc.variants:
        variant = next(iter(sc.variants))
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
            try:
                ref = _reference(sc, resolver, algorithm, variant)
            except RuntimeError as e:
                failed[algorithm] = str(e)
                continue
            refs[algorithm] = ref
            spec = system_from_scenario(sc, resolver, variant, record=ref.names, algorithm=algorithm)
            archive = None
            if ssp:
                from .ssp import export_ssp
                archive = Path(tmp) / f"{algorithm}.ssp"
                export_ssp(sc, archive, resolver=resolver, variant=variant, algorithm=algorithm)
                _, system, _ = prepare_system(sc, resolver, variant=variant, algorithm=algorithm)
            n = ref.steps
            for engine in runnable:
                sources = [("system", spec, None)]
                if ssp:
                    # the plain archive: no events from here, one step past the stop time
                    sources.append(("SSP", system_from_ssp(archive, ref.names, n_steps=n + 1, events=False),
                                    archive))
                for source, sp, a in sources:
                    run = ENGINES[engine](sp, ssp=a, algorithm=algorithm)
                    rows = run.values[:n + 1]
                    note = _first_row_differs(engine, ref.names, ref.exchanged[0], rows[0]) \
                        if engine == "container" and algorithm == "gauss-seidel" else ""
                    first = 1 if note else 0
                    col = Column(engine, algorithm, source,
                                 compare(ref.names, ref.exchanged, rows, ref.time, first, run.unrecorded),
                                 first, note, notes=list(run.notes[1:]) if run.unrecorded else [])
                    if source == "SSP":
                        col.criteria = engine_criteria(sc, system, run, variant)
                        if sc.events:
                            col.notes.append(f"the scenario's {len(sc.events)} [[events]] are not in the "
                                             f"archive's standard content and were not applied")
                    columns.append(col)
    return {"references": refs, "columns": columns, "skipped": skipped, "failed": failed,
            "variant": variant, "scenario": sc}


def configure(p, default_scenario: str | None = None) -> None:
    """The ``masters`` options; without ``default_scenario`` the scenario must be given."""
    if default_scenario is None:
        p.add_argument("scenario", help="scenario file or name")
    else:
        p.add_argument("scenario", nargs="?", default=default_scenario,
                       help=f"scenario file or name (default: {default_scenario})")
    p.add_argument("--ssp", action="store_true",
                   help="also run each engine from the archive export-ssp writes, loaded by the "
                        "engine with nothing applied, and evaluate the scenario's criteria there")
    p.add_argument("--engines", default=",".join(ENGINES),
                   help="comma-separated engines (default: %(default)s)")
    p.add_argument("--algorithms", default="jacobi,gauss-seidel",
                   help="comma-separated algorithms to compare (default: %(default)s)")
    p.add_argument("--variant", default=None,
                   help="the variant to run, for a scenario that has variants (default: its first)")
    p.add_argument("--step-size", type=float, default=None,
                   help="run the scenario at this step instead of its own (e.g. 0.005 for Jacobi "
                        "coupling, which is unstable at the paper's 100 Hz)")
    p.add_argument("--markdown", action="store_true", help="print Markdown tables")


def _fmt_value(x: float) -> str:
    return f"{x:.4g}" if math.isfinite(x) else str(x)


def command(args, fmus, scenarios=None) -> int:
    """``masters``: ``fmus()`` gives the model name -> .fmu path of the application."""
    from quadfmu.orchestrator import load_scenario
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
    sc = load_scenario(path)
    if args.variant is not None and args.variant not in sc.variants:
        raise UsageError(f"{path}: unknown variant {args.variant!r}"
                         + (f" (one of {', '.join(sc.variants)})" if sc.variants else " (it has none)"))
    if args.step_size is not None and not (math.isfinite(args.step_size) and args.step_size > 0):
        raise UsageError(f"--step-size: must be a positive number, got {args.step_size}")
    rep = agreement_report(sc, fmus(), engines=engines, ssp=args.ssp, algorithms=algorithms,
                           variant=args.variant, step_size=args.step_size)
    cols = rep["columns"]
    for engine, why in rep["skipped"].items():
        print(f"# {engine}: not available ({why})")
    for algorithm, why in rep["failed"].items():
        print(f"# our {algorithm} run of {path.name}: {why}; no engine compared under {algorithm}")
    if not cols:
        print("# no engine could run this scenario")
        return 1
    ref = next(iter(rep["references"].values()))
    variant = f", variant {rep['variant']}" if rep["variant"] else ""
    print(f"# {path.name}{variant}: {ref.steps} steps of {ref.step_size} s, {len(ref.names)} signals; "
          "largest |engine - our run of the same algorithm| per signal")
    labels = [c.label for c in cols]
    if args.markdown:
        print("| signal | max(1, max\\|x\\|) | " + " | ".join(labels) + " |")
        print("|---|---:|" + "---:|" * len(labels))
    for j, sig in enumerate(ref.names):
        scale = cols[0].agreement[j].scale
        vals = [f"{c.agreement[j].max_abs:.1e}" if c.agreement[j].compared else "n/a" for c in cols]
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
        for note in c.notes:
            print(f"#   {note}")
    failed = False
    judged = [c for c in cols if c.criteria is not None]
    if judged:
        print(f"# the scenario's criteria: our run of each algorithm, and each engine's record of the "
              f"plain archive (value, and FAIL where it does not pass)")
        heads = [f"ours {a}" for a in rep["references"]] + [c.label for c in judged]
        ours = {a: {c.name: c for c in r.criteria} for a, r in rep["references"].items()}
        names = [c.name for c in next(iter(rep["references"].values())).criteria]

        def cell(cr) -> str:
            return _fmt_value(cr.value) + ("" if cr.passed else " FAIL")

        if args.markdown:
            print("\n| criterion | limit | " + " | ".join(heads) + " |")
            print("|---|---:|" + "---:|" * len(heads))
        for i, name in enumerate(names):
            cells = [cell(ours[a][name]) for a in rep["references"]] + [cell(c.criteria[i]) for c in judged]
            spec = next(iter(rep["references"].values())).criteria[i]
            if args.markdown:
                print(f"| {name.replace('|', chr(92) + '|')} | {spec.op} {spec.limit:g} | "
                      + " | ".join(cells) + " |")
            else:
                print(f"{name}  ({spec.op} {spec.limit:g}): " +
                      "  ".join(f"{h}={v}" for h, v in zip(heads, cells)))
        for c in judged:
            bad = [cr.name for cr in c.criteria if not cr.passed]
            failed = failed or bool(bad)
            print(f"# {c.label}: {len(c.criteria) - len(bad)} of {len(c.criteria)} criteria pass"
                  + (f"; failing: {'; '.join(bad)}" if bad else ""))
    return 0 if worst <= 1e-9 and not failed and not rep["failed"] else 1
