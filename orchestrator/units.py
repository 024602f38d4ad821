"""Simulation units: one FMU instance as the master drives it.

Two kinds implement the one :class:`Unit` interface:

* :class:`FmuUnit` runs an FMI 2.0 co-simulation FMU: fmpy loads the library and
  instantiates it, and the per-step calls go straight to its C functions, typed by
  :mod:`quadfmu.orchestrator.fmi2`, with value-reference and value arrays prepared once;
  the output values land directly in the master's signal buffer.
* :class:`InProcessUnit` drives a pythonfmu ``Fmi2Slave`` subclass directly in Python
  (``set_real``, ``do_step``, ``get_real``, ...; value references are the registration
  order), with no FMI binary, ctypes or fmpy in between.

Each kind supplies three primitives for its bound signals (set the inputs, doStep, read
the outputs); :class:`_UnitBase.bind` composes them into the callables the master uses.
Failures of the non-stepping calls raise :class:`UnitError`; the stepping callables
return the FMI status (0 OK, 1 Warning, 2 Discard, 3 Error, 4 Fatal) and leave the
details in ``unit.failure``.
"""
from __future__ import annotations

import atexit
import ctypes
import hashlib
import inspect
import io
import os
import shutil
import sys
import tempfile
import zipfile
from pathlib import Path
from typing import Any, Callable, Protocol, Sequence
from xml.etree.ElementTree import tostring

import numpy as np

from .fmi2 import Status, functions, one_line, status_name
from .resolve import ModelInfo, Variable
from .results import LogEntry

__all__ = ["Unit", "UnitError", "UnitLog", "FmuUnit", "InProcessUnit", "model_info_from_fmu",
           "model_info_from_class", "extract_fmu"]

OK, WARNING, DISCARD, ERROR, FATAL = (Status.OK, Status.WARNING, Status.DISCARD, Status.ERROR,
                                      Status.FATAL)
MAX_LOG_ENTRIES = 5000


class UnitError(Exception):
    """An FMU call failed: status other than OK/Warning, or a failure to load."""

    def __init__(self, unit: str, call: str, status: int, message: str, t: float | None = None,
                 logged: bool = False):
        self.unit = unit
        self.call = call
        self.status = status
        self.message = message
        self.t = t
        self.logged = logged      # the call returned OK/Warning but logged this status
        super().__init__(str(self))

    def __str__(self) -> str:
        at = f" at t={self.t:.6g}s" if self.t is not None else ""
        verb = "logged" if self.logged else "returned"
        return f"{self.unit}: {self.call}{at} {verb} {status_name(self.status)}: {self.message}"


class UnitLog:
    """Collected log messages of one unit."""

    def __init__(self) -> None:
        self.entries: list[LogEntry] = []
        self.dropped = 0

    def add(self, status: int, category: str, message: str) -> None:
        if len(self.entries) >= MAX_LOG_ENTRIES:
            # keep the first messages and the newest ones
            cut = MAX_LOG_ENTRIES // 2
            del self.entries[100:100 + cut]
            self.dropped += cut
        self.entries.append(LogEntry(int(status), category or "", one_line(message)))

    def mark(self) -> int:
        return len(self.entries)

    def worst_since(self, since: int) -> int:
        return max((e.status for e in self.entries[since:]), default=OK)

    def explain(self, since: int, status: int) -> str:
        """The message that best explains a failed call.

        The first message logged during the call that is at least as severe as the
        returned status (Discard, or Error for Error/Fatal); else the last message of
        the call; else the last message overall.
        """
        recent = self.entries[since:]
        want = min(status, ERROR)
        for e in recent:
            if e.status >= want:
                return e.message
        if recent:
            return recent[-1].message
        return "(the FMU logged no message)"


class Unit(Protocol):
    """What the master needs of one FMU instance."""
    name: str
    info: ModelInfo
    log: UnitLog
    library: str                  # instances that share it are freed (or not) together
    fatal: bool                   # returned fmi2Fatal: no further calls at all
    errored: bool                 # returned fmi2Error: only freeInstance allowed
    failure: "UnitError | None"   # why the last stepping call failed
    has_inputs: bool
    set_inputs: Callable[[], int]
    read_outputs: Callable[[], int]
    step: Callable[[float, float], int]
    set_and_step: Callable[[float, float], int]

    def instantiate(self) -> None: ...
    def reset(self) -> None: ...
    def setup_experiment(self, start: float, stop: float) -> None: ...
    def set_values(self, pairs: Sequence[tuple[Variable, Any]], t: float | None = None) -> None: ...
    def enter_initialization_mode(self) -> None: ...
    def exit_initialization_mode(self) -> None: ...
    def bind(self, buf: np.ndarray, in_vars: Sequence[Variable], in_src: Sequence[int],
             out_vars: Sequence[Variable], out_start: int) -> None: ...
    def terminate(self) -> None: ...
    def free(self) -> None: ...


# --------------------------------------------------------------------------- model info

_info_cache: dict[tuple, ModelInfo] = {}
_extract_root: Path | None = None
_extract_cache: dict[tuple, Path] = {}


def _file_key(path: Path) -> tuple:
    st = path.stat()
    return (str(path.resolve()), st.st_size, st.st_mtime_ns)


def model_info_from_fmu(path: Path) -> ModelInfo:
    """Read an .fmu's modelDescription.xml (cached per file version)."""
    from fmpy import read_model_description

    key = _file_key(path)
    info = _info_cache.get(key)
    if info is None:
        md = read_model_description(str(path), validate=False)
        if md.fmiVersion != "2.0":
            raise ValueError(f"FMI version {md.fmiVersion} is not supported (FMI 2.0 only)")
        if md.coSimulation is None:
            raise ValueError("the FMU does not support co-simulation")
        info = ModelInfo.from_fmpy(md)
        _info_cache[key] = info
    return info


def class_resources(cls: type) -> str:
    """The resources folder handed to an in-process slave: its module's folder."""
    try:
        return str(Path(inspect.getfile(cls)).resolve().parent)
    except (TypeError, OSError):
        return os.getcwd()


def model_info_from_class(cls: type) -> ModelInfo:
    """The model description of a pythonfmu Fmi2Slave subclass, from its to_xml()."""
    from fmpy import read_model_description

    key = ("class", id(cls), cls.__module__, cls.__qualname__)
    info = _info_cache.get(key)
    if info is None:
        slave = cls(instance_name="modelDescription", resources=class_resources(cls))
        xml = tostring(slave.to_xml(), encoding="UTF-8")
        mem = io.BytesIO()
        with zipfile.ZipFile(mem, "w") as zf:
            zf.writestr("modelDescription.xml", xml)
        mem.seek(0)
        info = ModelInfo.from_fmpy(read_model_description(mem, validate=False))
        _info_cache[key] = info
    return info


def extract_fmu(path: Path) -> Path:
    """Extract an .fmu once per process (per file content) into a temporary folder."""
    global _extract_root
    key = _file_key(path)
    d = _extract_cache.get(key)
    if d is not None and d.is_dir():
        return d
    if _extract_root is None:
        _extract_root = Path(tempfile.mkdtemp(prefix="quadfmu-fmus-"))
        atexit.register(shutil.rmtree, str(_extract_root), True)
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for chunk in iter(lambda: f.read(1 << 20), b""):
            h.update(chunk)
    d = _extract_root / h.hexdigest()[:20]
    if not d.is_dir():
        tmp = Path(tempfile.mkdtemp(dir=_extract_root))
        with zipfile.ZipFile(path) as zf:
            zf.extractall(tmp)
        tmp.rename(d)
    _extract_cache[key] = d
    return d


# --------------------------------------------------------------------------- shared


def fmi_callbacks(on_message: Callable[[int, str, str], Any]) -> tuple:
    """FMI 2.0 callback functions whose logger hands each message to ``on_message(status,
    category, message)`` as text: ``(callbacks, logger)``, both to be kept while the instance
    lives. pythonfmu passes its messages as the format string without arguments, so the text
    is used as is (no printf formatting)."""
    from fmpy import calloc, free
    from fmpy.fmi2 import (fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE,
                           fmi2CallbackFunctions, fmi2CallbackLoggerTYPE)

    def logger(env, instance, status, category, message):  # noqa: ARG001
        try:
            on_message(status, (category or b"").decode("utf-8", "replace"),
                       (message or b"").decode("utf-8", "replace"))
        except Exception:  # never let an exception cross into C
            pass

    cb = fmi2CallbackFunctions()
    cb.logger = fmi2CallbackLoggerTYPE(logger)
    cb.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
    cb.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
    return cb, logger


def _kind(type_: str) -> str:
    """The FMI 2.0 call family of a variable type (an Enumeration is set as an Integer)."""
    return "Integer" if type_ == "Enumeration" else type_


def _columns(cols: Sequence[int]):
    """An index of the buffer for these columns: a slice when they are one ascending run
    (a view: cheaper than a gather), else an index array."""
    cols = [int(c) for c in cols]
    if cols == list(range(cols[0], cols[0] + len(cols))):
        return slice(cols[0], cols[0] + len(cols))
    return np.array(cols, dtype=np.intp)


def _chain(parts: list):
    """One primitive that calls ``parts`` in turn and stops at the first failure (None
    when there is nothing to call)."""
    if not parts:
        return None
    if len(parts) == 1:
        return parts[0]

    def chained(t: float | None) -> int:
        for f in parts:
            st = f(t)
            if st > 1:
                return st
        return 0
    return chained


class _UnitBase:
    """State and the composition of the stepping callables shared by both kinds."""

    kind = ""

    def __init__(self, name: str, info: ModelInfo, library: str):
        self.name = name
        self.info = info
        self.log = UnitLog()
        self.fatal = False
        self.errored = False
        self.instantiated = False
        self.initialized = False
        self.failure: UnitError | None = None
        self.library = library
        self.has_inputs = False
        self._mark = 0                # log mark at the start of the current stepping call

    def _note_status(self, status: int) -> None:
        if status >= FATAL:
            self.fatal = True
        elif status == ERROR:
            self.errored = True

    def _fail(self, call: str, status: int, t: float | None) -> int:
        """Record a failed stepping call (its status and the message that explains it)."""
        self._note_status(status)
        self.failure = UnitError(self.name, call, status, self.log.explain(self._mark, status), t)
        return status

    @staticmethod
    def _split(in_vars: Sequence[Variable], in_src: Sequence[int], out_vars: Sequence[Variable],
               out_start: int):
        """The bound signals by type: (Real inputs, their sources), the number of Real
        outputs (the first ``out_vars``: the resolver puts Real variables first), and per
        discrete type ("Integer", "Boolean") its inputs as (variables, buffer columns)
        and its outputs as (variables, buffer columns)."""
        real_in = [(v, c) for v, c in zip(in_vars, in_src) if v.type == "Real"]
        n_real_out = sum(1 for v in out_vars if v.type == "Real")
        if any(v.type != "Real" for v in out_vars[:n_real_out]):
            raise ValueError("bind: the Real outputs must come first")
        discrete = {}
        for kind in ("Integer", "Boolean"):
            ins = [(v, c) for v, c in zip(in_vars, in_src) if _kind(v.type) == kind]
            outs = [(v, out_start + i) for i, v in enumerate(out_vars) if _kind(v.type) == kind]
            if ins or outs:
                discrete[kind] = ([v for v, _ in ins], [c for _, c in ins], [v for v, _ in outs],
                                  [c for _, c in outs])
        return ([v for v, _ in real_in], [c for _, c in real_in]), n_real_out, discrete

    @staticmethod
    def _layout(buf: np.ndarray, in_vars: Sequence[Variable], in_src: Sequence[int]):
        """The inputs sorted by their buffer column, and whether those columns are one
        ascending run (then the values go straight from the buffer)."""
        order = sorted(range(len(in_vars)), key=lambda i: in_src[i])
        in_vars = [in_vars[i] for i in order]
        src = np.array([in_src[i] for i in order], dtype=np.intp)
        contiguous = len(in_vars) > 0 and bool(np.all(np.diff(src) == 1))
        return in_vars, src, contiguous

    def _compose(self, set_in: Callable[[float | None], int] | None,
                 do_step: Callable[[float, float], int], get_out: Callable[[float | None], int] | None) -> None:
        """The master's callables from the primitives (``None``: nothing to set or read)."""
        entries = self.log.entries
        unit = self

        def nothing(t=None) -> int:
            return 0

        set_in = set_in or nothing
        get_out = get_out or nothing

        def set_inputs() -> int:
            unit._mark = len(entries)
            return set_in(None)

        def read_outputs() -> int:
            return get_out(None)

        def step(t: float, h: float) -> int:
            unit._mark = len(entries)
            st = do_step(t, h)
            return st if st > 1 else get_out(t + h)

        def set_and_step(t: float, h: float) -> int:
            unit._mark = len(entries)
            st = set_in(t)
            if st > 1:
                return st
            st = do_step(t, h)
            return st if st > 1 else get_out(t + h)

        self.set_inputs = set_inputs
        self.read_outputs = read_outputs
        self.step = step
        self.set_and_step = set_and_step


# --------------------------------------------------------------------------- FMI unit


class FmuUnit(_UnitBase):
    """An FMI 2.0 co-simulation FMU instance, loaded and instantiated through fmpy."""

    kind = "fmi"

    def __init__(self, name: str, path: Path, info: ModelInfo):
        super().__init__(name, info, "")
        self.path = Path(path)
        self._fmu = None

    # -- setup ----------------------------------------------------------------

    def instantiate(self) -> None:
        from fmpy.fmi2 import FMU2Slave

        try:
            unzipdir = extract_fmu(self.path)
        except (OSError, zipfile.BadZipFile) as e:
            raise UnitError(self.name, "extracting the FMU", ERROR, f"{self.path}: {e}") from None
        self.library = str(unzipdir)
        log = self.log
        self._callbacks = fmi_callbacks(log.add)
        cb = self._callbacks[0]
        try:
            fmu = FMU2Slave(guid=self.info.guid, unzipDirectory=str(unzipdir),
                            modelIdentifier=self.info.model_identifier, instanceName=self.name)
        except Exception as e:
            raise UnitError(self.name, "loading the FMU's library", ERROR, one_line(str(e))) from None
        self._fmu = fmu
        resources = str(Path(unzipdir, "resources"))
        before = sys.path.count(resources)
        mark = log.mark()
        try:
            fmu.instantiate(callbacks=cb, loggingOn=True)
        except Exception:
            self.fatal = True
            raise UnitError(self.name, "fmi2Instantiate", FATAL, log.explain(mark, FATAL)) from None
        finally:
            # pythonfmu puts its resources folder in front of sys.path at every
            # instantiation; keep one entry per folder.
            while sys.path.count(resources) > max(before, 1):
                sys.path.remove(resources)
        self.instantiated = True
        self._comp = fmu.component
        worst = log.worst_since(mark)
        if worst >= ERROR:
            raise UnitError(self.name, "fmi2Instantiate", worst, log.explain(mark, worst), logged=True)
        self._fn = functions(fmu.dll, ["fmi2SetReal", "fmi2GetReal", "fmi2SetInteger", "fmi2SetBoolean",
                                       "fmi2SetString", "fmi2GetInteger", "fmi2GetBoolean",
                                       "fmi2DoStep", "fmi2SetupExperiment",
                                       "fmi2EnterInitializationMode", "fmi2ExitInitializationMode",
                                       "fmi2Terminate", "fmi2Reset"])

    def _untyped(self, name: str):
        """The 100 Hz path's form of an fmi2 function: a ctypes function object of its own
        without argument types, which the bound callables call with ctypes objects only (the
        instance as c_void_p, counts as c_size_t, the value arrays, doStep's times as
        c_double objects whose values are set before the call): ctypes converts nothing,
        which halves the cost of a call."""
        fn = self._fmu.dll[name]            # a new function object on each lookup
        fn.restype = ctypes.c_int
        return fn

    def _check(self, call: str, status: int, mark: int, t: float | None = None) -> None:
        """Raise for a failed call: a returned status above fmi2Warning, or a message
        logged with fmi2Error/fmi2Fatal status during the call (the only way a pythonfmu
        slave can refuse, e.g., a parameter in exit_initialization_mode)."""
        if status > WARNING:
            self._note_status(status)
            raise UnitError(self.name, call, status, self.log.explain(mark, status), t)
        worst = self.log.worst_since(mark)
        if worst >= ERROR:
            raise UnitError(self.name, call, worst, self.log.explain(mark, worst), t, logged=True)

    def reset(self) -> None:
        """fmi2Reset: back to the state after instantiation, for another run."""
        mark = self.log.mark()
        self._check("fmi2Reset", self._fn["fmi2Reset"](self._comp), mark)
        self.initialized = False
        self.failure = None

    def setup_experiment(self, start: float, stop: float) -> None:
        mark = self.log.mark()
        self._check("fmi2SetupExperiment", self._fn["fmi2SetupExperiment"](self._comp, 0, 0.0, start, 1, stop),
                    mark)

    def enter_initialization_mode(self) -> None:
        mark = self.log.mark()
        self._check("fmi2EnterInitializationMode", self._fn["fmi2EnterInitializationMode"](self._comp), mark)

    def exit_initialization_mode(self) -> None:
        mark = self.log.mark()
        self._check("fmi2ExitInitializationMode", self._fn["fmi2ExitInitializationMode"](self._comp), mark)
        self.initialized = True

    def set_values(self, pairs: Sequence[tuple[Variable, Any]], t: float | None = None) -> None:
        """Set typed values (start values, events), one call per variable type."""
        groups: dict[str, list[tuple[Variable, Any]]] = {}
        for var, value in pairs:
            groups.setdefault(var.type, []).append((var, value))
        for type_, items in groups.items():
            n = len(items)
            vrs = (ctypes.c_uint * n)(*[v.vr for v, _ in items])
            if type_ == "Real":
                f, vals = self._fn["fmi2SetReal"], (ctypes.c_double * n)(*[float(x) for _, x in items])
            elif type_ in ("Integer", "Enumeration"):
                f, vals = self._fn["fmi2SetInteger"], (ctypes.c_int * n)(*[int(x) for _, x in items])
            elif type_ == "Boolean":
                f, vals = self._fn["fmi2SetBoolean"], (ctypes.c_int * n)(*[1 if x else 0 for _, x in items])
            elif type_ == "String":
                f, vals = self._fn["fmi2SetString"], (ctypes.c_char_p * n)(*[str(x).encode() for _, x in items])
            else:
                raise UnitError(self.name, "set", ERROR, f"cannot set {type_} variables")
            mark = self.log.mark()
            names = ", ".join(v.name for v, _ in items)
            call = "fmi2Set" + ("Integer" if type_ == "Enumeration" else type_)
            self._check(f"{call}({names})", f(self._comp, vrs, n, vals), mark, t)

    # -- stepping ---------------------------------------------------------------

    def bind(self, buf: np.ndarray, in_vars: Sequence[Variable], in_src: Sequence[int],
             out_vars: Sequence[Variable], out_start: int) -> None:
        """Prepare the per-step calls.

        ``in_vars[i]`` is set from ``buf[in_src[i]]``; ``out_vars`` are read into
        ``buf[out_start:out_start + len(out_vars)]`` (the ctypes value array shares that
        memory). When the sources of all inputs form one ascending run of the buffer,
        the input values are passed straight from the buffer as well.
        """
        comp = ctypes.c_void_p(self._comp)
        setr, getr, dostep = self._untyped("fmi2SetReal"), self._untyped("fmi2GetReal"), self._untyped("fmi2DoStep")
        (in_vars, in_src), n_out, discrete = self._split(in_vars, in_src, out_vars, out_start)
        out_vars = out_vars[:n_out]
        in_vars, src, contiguous = self._layout(buf, in_vars, in_src)
        n_in = len(in_vars)
        c_n_in, c_n_out = ctypes.c_size_t(n_in), ctypes.c_size_t(n_out)
        c_t, c_h, no_prior = ctypes.c_double(), ctypes.c_double(), ctypes.c_int(1)    # doStep's arguments
        in_vr = (ctypes.c_uint * max(n_in, 1))(*[v.vr for v in in_vars])
        out_vr = (ctypes.c_uint * max(n_out, 1))(*[v.vr for v in out_vars])
        in_np = None
        if contiguous:
            in_c = (ctypes.c_double * n_in).from_buffer(buf[src[0]:src[0] + n_in])
        elif n_in:
            in_np = np.empty(n_in)                # inputs scattered in the buffer: gathered first
            in_c = (ctypes.c_double * n_in).from_buffer(in_np)
        fail = self._fail

        set_in = get_out = None
        if n_in:
            def set_in(t: float | None) -> int:
                if in_np is not None:
                    in_np[:] = buf[src]           # (np.take with out= costs three times as much)
                st = setr(comp, in_vr, c_n_in, in_c)
                return fail("fmi2SetReal", st, t) if st > 1 else 0
        if n_out:
            out_c = (ctypes.c_double * n_out).from_buffer(buf[out_start:out_start + n_out])

            def get_out(t: float | None) -> int:
                st = getr(comp, out_vr, c_n_out, out_c)
                return fail("fmi2GetReal", st, t) if st > 1 else 0

        def do_step(t: float, h: float) -> int:
            c_t.value, c_h.value = t, h
            st = dostep(comp, c_t, c_h, no_prior)
            return fail("doStep", st, t) if st > 1 else 0

        self._keep = (in_vr, out_vr, src, in_np, buf, comp, c_n_in, c_n_out, c_t, c_h, no_prior)
        d_sets, d_gets, one_in, one_out = self._with_discrete(buf, discrete) if discrete else ([], [], [], [])
        sets, gets = [f for f in [set_in] if f] + d_sets, [f for f in [get_out] if f] + d_gets
        item, one = memoryview(buf), ctypes.c_size_t(1)
        self.has_inputs = bool(sets)
        self._compose(_chain(sets), do_step, _chain(gets))
        # the Gauss-Seidel step in one function: the 100 Hz path's most frequent call (the
        # same calls as the composition above: Real inputs, Integer and Boolean inputs,
        # doStep, Real outputs, Integer and Boolean outputs; a single signal of a type is
        # handled here, the others by their primitives)
        unit, entries = self, self.log.entries
        singles = {spec[-1] for spec in one_in + one_out}
        d_sets, d_gets = [f for f in d_sets if f not in singles], [f for f in d_gets if f not in singles]
        one_in, one_out = [spec[:-1] for spec in one_in], [spec[:-1] for spec in one_out]

        def set_and_step(t: float, h: float) -> int:
            unit._mark = len(entries)
            if n_in:
                if in_np is not None:
                    in_np[:] = buf[src]
                st = setr(comp, in_vr, c_n_in, in_c)
                if st > 1:
                    return fail("fmi2SetReal", st, t)
            for fn, vr, c_vals, c, last, call in one_in:
                new = item[c]
                if new != last[0]:                # an input keeps its value until set again
                    c_vals[0] = int(new)
                    st = fn(comp, vr, one, c_vals)
                    if st > 1:
                        return fail(call, st, t)
                    last[0] = new
            for f in d_sets:
                st = f(t)
                if st > 1:
                    return st
            c_t.value, c_h.value = t, h
            st = dostep(comp, c_t, c_h, no_prior)
            if st > 1:
                return fail("doStep", st, t)
            if n_out:
                st = getr(comp, out_vr, c_n_out, out_c)
                if st > 1:
                    return fail("fmi2GetReal", st, t + h)
            for fn, vr, c_vals, c, call in one_out:
                st = fn(comp, vr, one, c_vals)
                if st > 1:
                    return fail(call, st, t + h)
                item[c] = float(c_vals[0])
            for f in d_gets:
                st = f(t + h)
                if st > 1:
                    return st
            return 0
        self.set_and_step = set_and_step

    def _with_discrete(self, buf: np.ndarray, discrete: dict):
        """The set and get primitives (two lists) of the Integer and Boolean signals: each
        type's inputs go from the buffer (float64, exact for 32-bit integers) through an
        int array to fmi2SetInteger / fmi2SetBoolean, its outputs from fmi2GetInteger /
        fmi2GetBoolean back into the buffer. A single signal of a type (a flight's mode, an
        enable) is read and written as one item of the buffer, not through an index; for
        those the two lists that follow give what the fused step needs (function, value
        reference, value array, column, last value set (inputs), call name, primitive)."""
        comp, fail = ctypes.c_void_p(self._comp), self._fail
        sets: list = []
        gets: list = []
        one_in: list = []
        one_out: list = []
        keep = [comp]
        item = memoryview(buf)             # one float64 of the buffer, as a Python float
        one = ctypes.c_size_t(1)
        for kind, (in_vars, in_cols, out_vars, out_cols) in discrete.items():
            if in_vars:
                fn, call = self._untyped(f"fmi2Set{kind}"), f"fmi2Set{kind}"
                n = len(in_vars)
                vr = (ctypes.c_uint * n)(*[v.vr for v in in_vars])
                take = _columns(in_cols)
                vals = np.zeros(n, dtype=np.intc)
                c_vals = (ctypes.c_int * n).from_buffer(vals)
                last: list = [None]        # what was set last: an input keeps it until set again
                keep.append((vr, vals, last))

                def set_kind(t, fn=fn, call=call, n=ctypes.c_size_t(n), vr=vr, take=take, vals=vals, c_vals=c_vals,
                             last=last):
                    new = buf[take].tolist()
                    if new == last[0]:
                        return 0
                    vals[:] = new
                    st = fn(comp, vr, n, c_vals)
                    if st > 1:
                        return fail(call, st, t)
                    last[0] = new
                    return 0

                def set_one(t, fn=fn, call=call, vr=vr, c_vals=c_vals, last=last, c=int(in_cols[0])):
                    new = item[c]
                    if new == last[0]:
                        return 0
                    c_vals[0] = int(new)
                    st = fn(comp, vr, one, c_vals)
                    if st > 1:
                        return fail(call, st, t)
                    last[0] = new
                    return 0
                sets.append(set_one if n == 1 else set_kind)
                if n == 1:
                    one_in.append((fn, vr, c_vals, int(in_cols[0]), last, call, set_one))
            if out_vars:
                fn, call = self._untyped(f"fmi2Get{kind}"), f"fmi2Get{kind}"
                n = len(out_vars)
                vr = (ctypes.c_uint * n)(*[v.vr for v in out_vars])
                put = _columns(out_cols)
                vals = np.zeros(n, dtype=np.intc)
                c_vals = (ctypes.c_int * n).from_buffer(vals)
                keep.append((vr, vals))

                def get_kind(t, fn=fn, call=call, n=ctypes.c_size_t(n), vr=vr, put=put, vals=vals, c_vals=c_vals):
                    st = fn(comp, vr, n, c_vals)
                    if st > 1:
                        return fail(call, st, t)
                    buf[put] = vals
                    return 0

                def get_one(t, fn=fn, call=call, vr=vr, c_vals=c_vals, c=int(out_cols[0])):
                    st = fn(comp, vr, one, c_vals)
                    if st > 1:
                        return fail(call, st, t)
                    item[c] = float(c_vals[0])
                    return 0
                gets.append(get_one if n == 1 else get_kind)
                if n == 1:
                    one_out.append((fn, vr, c_vals, int(out_cols[0]), call, get_one))
        self._keep_discrete = keep
        return sets, gets, one_in, one_out

    # -- teardown ---------------------------------------------------------------

    def terminate(self) -> None:
        if self.initialized and not (self.fatal or self.errored):
            try:
                self._fn["fmi2Terminate"](self._comp)
            except Exception:
                pass

    def free(self) -> None:
        """Free the instance and unload the library (skipped after fmi2Fatal)."""
        if self._fmu is None or self.fatal:
            return
        try:
            if self.instantiated:
                self._fmu.freeInstance()
            else:
                self._fmu.freeLibrary()
        except Exception:
            pass
        self._fmu = None


# --------------------------------------------------------------------------- in-process unit


class InProcessUnit(_UnitBase):
    """A pythonfmu Fmi2Slave subclass driven directly in Python."""

    kind = "in-process"

    def __init__(self, name: str, cls: type, info: ModelInfo):
        super().__init__(name, info, f"class:{cls.__module__}.{cls.__qualname__}")
        self.cls = cls
        self.slave = None

    def _drain(self) -> None:
        q = self.slave.log_queue if self.slave is not None else None
        if q:
            for m in q:
                status = int(getattr(m, "status", 0))
                self.log.add(status, getattr(m, "category", "") or "", str(getattr(m, "msg", m)))
            del q[:]

    def _exception(self, call: str, e: BaseException, t: float | None = None) -> UnitError:
        """A Python exception in the slave is what the FMI wrapper reports as fmi2Fatal."""
        mark = self.log.mark()
        try:
            self._drain()
        except Exception:
            pass
        self.log.add(FATAL, "", f"{type(e).__name__}: {e}")
        self.fatal = True
        return UnitError(self.name, call, FATAL, self.log.explain(mark, FATAL), t)

    def instantiate(self) -> None:
        try:
            self.slave = self.cls(instance_name=self.name, resources=class_resources(self.cls),
                                  visible=False)
        except Exception as e:
            self.fatal = True
            self.log.add(FATAL, "", f"{type(e).__name__}: {e}")
            raise UnitError(self.name, "fmi2Instantiate", FATAL, f"{type(e).__name__}: {e}") from None
        self.instantiated = True
        self._drain()
        self._logged_error("fmi2Instantiate", 0)

    def reset(self) -> None:
        """What pythonfmu's fmi2Reset does: a new slave object of the class."""
        mark = self.log.mark()
        try:
            self.slave = self.cls(instance_name=self.name, resources=class_resources(self.cls),
                                  visible=False)
        except Exception as e:
            raise self._exception("fmi2Reset", e) from None
        self._drain()
        self._logged_error("fmi2Reset", mark)
        self.initialized = False
        self.failure = None

    def _logged_error(self, call: str, mark: int, t: float | None = None) -> None:
        worst = self.log.worst_since(mark)
        if worst >= ERROR:
            raise UnitError(self.name, call, worst, self.log.explain(mark, worst), t, logged=True)

    def _call(self, call: str, fn: Callable, *args: Any) -> Any:
        mark = self.log.mark()
        try:
            out = fn(*args)
        except Exception as e:
            raise self._exception(call, e) from None
        self._drain()
        self._logged_error(call, mark)
        return out

    def setup_experiment(self, start: float, stop: float) -> None:
        self._call("fmi2SetupExperiment", self.slave.setup_experiment, start, stop, None)

    def enter_initialization_mode(self) -> None:
        self._call("fmi2EnterInitializationMode", self.slave.enter_initialization_mode)

    def exit_initialization_mode(self) -> None:
        self._call("fmi2ExitInitializationMode", self.slave.exit_initialization_mode)
        self.initialized = True

    def set_values(self, pairs: Sequence[tuple[Variable, Any]], t: float | None = None) -> None:
        s = self.slave
        setters = {"Real": (s.set_real, float), "Integer": (s.set_integer, int),
                   "Enumeration": (s.set_integer, int), "Boolean": (s.set_boolean, bool),
                   "String": (s.set_string, str)}
        groups: dict[str, list[tuple[Variable, Any]]] = {}
        for var, value in pairs:
            groups.setdefault(var.type, []).append((var, value))
        for type_, items in groups.items():
            fn, conv = setters[type_]
            names = ", ".join(v.name for v, _ in items)
            call = "fmi2Set" + ("Integer" if type_ == "Enumeration" else type_)
            mark = self.log.mark()
            try:
                fn([v.vr for v, _ in items], [conv(x) for _, x in items])
            except Exception as e:
                raise self._exception(f"{call}({names})", e, t) from None
            self._drain()
            self._logged_error(f"{call}({names})", mark, t)

    def bind(self, buf: np.ndarray, in_vars: Sequence[Variable], in_src: Sequence[int],
             out_vars: Sequence[Variable], out_start: int) -> None:
        slave = self.slave
        set_real, get_real, do_step_ = slave.set_real, slave.get_real, slave.do_step
        q = slave.log_queue
        (in_vars, in_src), n_out, discrete = self._split(in_vars, in_src, out_vars, out_start)
        out_vars = out_vars[:n_out]
        in_vars, src, contiguous = self._layout(buf, in_vars, in_src)
        n_in = len(in_vars)
        in_vr = [v.vr for v in in_vars]
        out_vr = [v.vr for v in out_vars]
        o0, o1 = out_start, out_start + n_out
        s0, s1 = (int(src[0]), int(src[0]) + n_in) if contiguous else (0, 0)
        gather = (lambda: buf[s0:s1].tolist()) if contiguous else (lambda: buf[src].tolist())
        unit = self

        def fail_exc(call: str, e: BaseException, t: float | None) -> int:
            unit.failure = unit._exception(call, e, t)
            return FATAL

        set_in = get_out = None
        if n_in:
            def set_in(t: float | None) -> int:
                try:
                    set_real(in_vr, gather())
                except Exception as e:
                    return fail_exc("fmi2SetReal", e, t)
                if q:
                    unit._drain()
                return 0
        if n_out:
            def get_out(t: float | None) -> int:
                try:
                    buf[o0:o1] = get_real(out_vr)
                except Exception as e:
                    return fail_exc("fmi2GetReal", e, t)
                if q:
                    unit._drain()
                return 0

        def do_step(t: float, h: float) -> int:
            try:
                ok = do_step_(t, h)
            except Exception as e:
                return fail_exc("doStep", e, t)
            if not ok:
                unit._drain()
                unit.failure = UnitError(unit.name, "doStep", DISCARD, unit.log.explain(unit._mark, DISCARD), t)
                return DISCARD
            if q:
                unit._drain()
            return 0

        sets, gets = [set_in] if set_in else [], [get_out] if get_out else []
        item = memoryview(buf)             # one float64 of the buffer, as a Python float
        for kind, (d_in, d_in_cols, d_out, d_out_cols) in discrete.items():
            setter = slave.set_integer if kind == "Integer" else slave.set_boolean
            getter = slave.get_integer if kind == "Integer" else slave.get_boolean
            conv = int if kind == "Integer" else bool
            if d_in:
                vrs, take, last = [v.vr for v in d_in], _columns(d_in_cols), [None]

                def set_kind(t, setter=setter, conv=conv, vrs=vrs, take=take, last=last, call=f"fmi2Set{kind}"):
                    new = buf[take].tolist()
                    if new == last[0]:          # an input keeps its value until set again
                        return 0
                    try:
                        setter(vrs, list(map(conv, new)))
                    except Exception as e:
                        return fail_exc(call, e, t)
                    last[0] = new
                    if q:
                        unit._drain()
                    return 0

                def set_one(t, setter=setter, conv=conv, vrs=vrs, last=last, call=f"fmi2Set{kind}",
                            c=int(d_in_cols[0])):
                    new = item[c]
                    if new == last[0]:          # an input keeps its value until set again
                        return 0
                    try:
                        setter(vrs, [conv(new)])
                    except Exception as e:
                        return fail_exc(call, e, t)
                    last[0] = new
                    if q:
                        unit._drain()
                    return 0
                sets.append(set_one if len(vrs) == 1 else set_kind)
            if d_out:
                vrs, put = [v.vr for v in d_out], _columns(d_out_cols)

                def get_kind(t, getter=getter, vrs=vrs, put=put, call=f"fmi2Get{kind}"):
                    try:
                        buf[put] = getter(vrs)
                    except Exception as e:
                        return fail_exc(call, e, t)
                    if q:
                        unit._drain()
                    return 0

                def get_one(t, getter=getter, vrs=vrs, call=f"fmi2Get{kind}", c=int(d_out_cols[0])):
                    try:
                        item[c] = float(getter(vrs)[0])
                    except Exception as e:
                        return fail_exc(call, e, t)
                    if q:
                        unit._drain()
                    return 0
                gets.append(get_one if len(vrs) == 1 else get_kind)
        set_in, get_out = _chain(sets), _chain(gets)
        self.has_inputs = set_in is not None
        self._compose(set_in, do_step, get_out)

    def terminate(self) -> None:
        if self.initialized and not (self.fatal or self.errored) and self.slave is not None:
            try:
                self.slave.terminate()
                self._drain()
            except Exception:
                pass

    def free(self) -> None:
        self.slave = None
