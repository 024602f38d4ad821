"""libcosim (Open Simulation Platform, C++), through libcosimpy: a system built in code
from a :class:`SystemSpec`, or an SSP archive that libcosim loads itself. Its fixed-step
algorithm is Jacobi; time is counted in integer nanoseconds; events go in through the
override manipulator; Real and Integer signals are recorded by its time-series observer."""
from __future__ import annotations

import ctypes
from pathlib import Path
from typing import Any

import numpy as np

from .system import EngineRun, SystemSpec, jacobi_only, split_signal

ALGORITHMS = ("jacobi",)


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


def run_libcosim(spec: SystemSpec, ssp: str | Path | None = None, algorithm: str = "jacobi") -> EngineRun:
    """Run the system on libcosim: built in code from ``spec``, or loaded from ``ssp``."""
    jacobi_only("libcosim", algorithm)
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level

    log_output_level(CosimLogLevel.ERROR)
    h_ns = int(round(spec.step_size * 1e9))
    if abs(h_ns * 1e-9 - spec.step_size) > 1e-15 * max(1.0, spec.step_size):
        raise ValueError(f"libcosim needs a step size of whole nanoseconds, got {spec.step_size!r}")
    if ssp is None:
        spec.refuse_conversions("libcosim", "its C API cannot connect (libcosimpy connects one variable "
                                "to another); run the archive, which libcosim loads itself (--ssp)")
    sim = _Execution(spec, ssp, h_ns)
    if ssp is None:
        sim.set_start_values()
        sim.connect()
    sim.observe()
    sim.step_with_events()
    values, time_ns = sim.samples()
    notes, unrecorded = sim.notes, sim.unrecorded
    sim.close()
    return EngineRun(engine="libcosim", source="system" if ssp is None else str(ssp),
                     names=list(spec.record), time=spec.start_time + time_ns * 1e-9, values=values,
                     notes=notes, unrecorded=unrecorded)


class _Execution:
    """One libcosim execution of a system: its slaves by instance name, their variables'
    references and types, the observer and the override manipulator."""

    def __init__(self, spec: SystemSpec, ssp: str | Path | None, h_ns: int):
        from libcosimpy.CosimExecution import CosimExecution
        from libcosimpy.CosimSlave import CosimLocalSlave

        self.spec = spec
        self.notes = ["libcosim fixed-step algorithm (Jacobi)"]
        self.keep: list[Any] = []            # the slaves live as long as the execution
        if ssp is None:
            self.ex = CosimExecution.from_step_size(h_ns)
            self.index = {}
            for name, path in spec.instances.items():
                slave = CosimLocalSlave(fmu_path=str(path), instance_name=name)
                self.keep.append(slave)
                self.index[name] = self.ex.add_local_slave(slave)
                if self.index[name] < 0:
                    raise RuntimeError(f"libcosim could not add {name} ({path})")
        else:
            self.ex = CosimExecution.from_ssp_file(str(ssp))      # its step size: the archive's
            self.index = {name: self.ex.slave_index_from_instance_name(name) for name in spec.instances}
            missing = [n for n, i in self.index.items() if i is None]
            if missing:
                raise RuntimeError(f"libcosim did not load components {missing} from {ssp}")
            self.notes.append("system, start values and connections loaded by libcosim from the SSP archive")
        self.variables = {name: {v.name.decode(): (v.reference, v.type) for v in self.ex.slave_variables(i)}
                          for name, i in self.index.items()}
        self.kinds: dict[str, Any] = {}      # signal -> CosimVariableType of its time series
        self.unrecorded: list[str] = []

    def vr(self, name: str, var: str) -> int:
        try:
            return self.variables[name][var][0]
        except KeyError:
            raise KeyError(f"libcosim: {name} has no variable {var!r}") from None

    def set_start_values(self) -> None:
        ex = self.ex
        setters = {"Real": ex.real_initial_value, "Integer": ex.integer_initial_value,
                   "Boolean": ex.boolean_initial_value, "String": ex.string_initial_value}
        for name, params in self.spec.parameters.items():
            for var, type_, value in params:
                if not setters[type_](self.index[name], self.vr(name, var), value):
                    raise RuntimeError(f"libcosim refused the start value {name}.{var} = {value!r}")

    def connect(self) -> None:
        ex, index, vr = self.ex, self.index, self.vr
        connect = {"Real": ex.connect_real_variables, "Integer": _libcosim_connect_integers(ex),
                   "Boolean": ex.connect_boolean_variables, "String": ex.connect_string_variables}
        for i, (src, out, dst, inp) in enumerate(self.spec.connections):
            if connect[self.spec.connection_type(i)](index[src], vr(src, out), index[dst], vr(dst, inp)) != 0:
                raise RuntimeError(f"libcosim refused the connection {src}.{out} -> {dst}.{inp}")

    def observe(self) -> None:
        """The time-series observer (Real and Integer series only) and the override
        manipulator that applies the events."""
        from libcosimpy.CosimEnums import CosimVariableType
        from libcosimpy.CosimManipulator import CosimManipulator
        from libcosimpy.CosimObserver import CosimObserver

        spec = self.spec
        self.obs = CosimObserver.create_time_series(buffer_size=spec.n_steps + 1)   # the default keeps 10000
        self.ex.add_observer(self.obs)
        self.man = CosimManipulator.create_override()
        self.ex.add_manipulator(self.man)
        for sig in spec.record:
            name, var = split_signal(sig)
            t = CosimVariableType(self.variables[name][var][1])
            if t in (CosimVariableType.REAL, CosimVariableType.INTEGER):
                self.kinds[sig] = t
                self.obs.start_time_series(self.index[name], self.vr(name, var), t)
        self.unrecorded = [sig for sig in spec.record if sig not in self.kinds]
        if self.unrecorded:
            self.notes.append(f"not recorded (libcosim's time-series observer has Real and Integer series "
                              f"only): {', '.join(self.unrecorded)}")

    def step_with_events(self) -> None:
        """Step to the end, stopping at each event's communication point to apply it."""
        spec, ex, man = self.spec, self.ex, self.man
        set_fns = {"Real": man.slave_real_values, "Integer": man.slave_integer_values,
                   "Boolean": man.slave_boolean_values, "String": man.slave_string_values}
        by_step = spec.events_by_step()
        if spec.events:
            self.notes.append(f"{len(spec.events)} event value(s) applied between steps by the override "
                              f"manipulator")
        k = 0
        for k_ev in sorted(by_step) + [spec.n_steps]:
            if k_ev > k:
                if not ex.step(k_ev - k):
                    raise RuntimeError(f"libcosim failed stepping from t = "
                                       f"{spec.start_time + k * spec.step_size:g} s: {ex.status()}")
                k = k_ev
            for name, var, type_, value in by_step.get(k_ev, ()):
                if k_ev == 0:
                    raise ValueError("libcosim: an event at the start time cannot be applied "
                                     "before initialization; give it as a start value")
                if not set_fns[type_](self.index[name], [self.vr(name, var)], [value]):
                    raise RuntimeError(f"libcosim refused the event {name}.{var} = {value!r}")

    def samples(self) -> tuple[np.ndarray, np.ndarray]:
        """The recorded values, (n_steps + 1, signals) with NaN where unrecorded, and the
        times in nanoseconds."""
        from libcosimpy.CosimEnums import CosimVariableType

        spec = self.spec
        n = spec.n_steps + 1
        fns = {CosimVariableType.REAL: (_libcosim_samples(ctypes.c_double), ctypes.c_double, np.float64),
               CosimVariableType.INTEGER: (_libcosim_samples(ctypes.c_int), ctypes.c_int, np.intc)}
        values = np.full((n, len(spec.record)), np.nan)
        time_ns = None
        for j, sig in enumerate(spec.record):
            if sig not in self.kinds:
                continue
            name, var = split_signal(sig)
            fn, c_type, dtype = fns[self.kinds[sig]]
            buf = (c_type * n)()
            steps = (ctypes.c_int64 * n)()
            times = (ctypes.c_int64 * n)()
            got = fn(self.obs.ptr(), self.index[name], self.vr(name, var), 0, n, buf, steps, times)
            if got != n or steps[0] != 0 or steps[n - 1] != n - 1:
                raise RuntimeError(f"libcosim recorded {got} samples of {sig}, expected {n}")
            values[:, j] = np.frombuffer(buf, dtype=dtype, count=n)
            time_ns = np.frombuffer(times, dtype=np.int64, count=n).copy()
        if time_ns is None:
            time_ns = np.round(np.arange(n) * spec.step_size * 1e9).astype(np.int64)
        return values, time_ns

    def close(self) -> None:
        """Release the execution, then the observer, the manipulator and the slaves."""
        del self.ex, self.obs, self.man, self.keep
