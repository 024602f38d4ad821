"""The host side of the checks: an FMU's library loaded with ctypes and typed by the
one FMI binding (quadfmu.orchestrator.fmi2), and instances whose every call returns its
status and records the FMU's messages. The host keeps the rules a host must keep:
nothing is called after fmi2FreeInstance or fmi2Fatal."""
from __future__ import annotations

import ctypes
import os
from pathlib import Path
from typing import Any, Sequence

from quadfmu.orchestrator.fmi2 import Status, functions, one_line, status_name

OK, WARNING, DISCARD, ERROR, FATAL = (Status.OK, Status.WARNING, Status.DISCARD, Status.ERROR,
                                      Status.FATAL)



class Fail(Exception):
    """A check failed; the message says why."""


class Skip(Exception):
    """The check does not apply to this FMU."""


class HostRule(Exception):
    """The host would break an FMI calling rule (after fmi2FreeInstance or fmi2Fatal)."""


class Library:
    """An FMU's shared library loaded with ctypes, with the FMI 2.0 functions typed."""

    def __init__(self, unzipdir: str, md):
        from fmpy import platform, sharedLibraryExtension
        from fmpy.fmi2 import (fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE,
                               fmi2CallbackFunctions, fmi2CallbackLoggerTYPE,
                               fmi2StepFinishedTYPE)
        from fmpy import calloc, free

        self.md = md
        self.unzipdir = unzipdir
        ident = md.coSimulation.modelIdentifier
        path = os.path.join(unzipdir, "binaries", platform, ident + sharedLibraryExtension)
        self.dll = ctypes.CDLL(path)
        self.handle = self.dll._handle
        self.resources = Path(unzipdir, "resources").as_uri()
        self.logs: dict[int, list[tuple[int, str, str]]] = {}
        self.fatal = False

        def logger(env, instance, status, category, message):
            try:
                key = int(env or 0)
                self.logs.setdefault(key, []).append(
                    (int(status), (category or b"").decode("utf-8", "replace"),
                     (message or b"").decode("utf-8", "replace")))
            except Exception:   # never let an exception cross into C
                pass

        self._logger = fmi2CallbackLoggerTYPE(logger)
        self._types = (fmi2CallbackFunctions, fmi2CallbackAllocateMemoryTYPE,
                       fmi2CallbackFreeMemoryTYPE, fmi2StepFinishedTYPE, calloc, free)
        self.f = functions(self.dll)          # the one FMI 2.0 binding
        self._next_env = 1

    def callbacks(self, env: int):
        cbs, alloc_t, free_t, step_t, calloc, free = self._types
        cb = cbs()
        cb.logger = self._logger
        cb.allocateMemory = alloc_t(calloc)
        cb.freeMemory = free_t(free)
        cb.stepFinished = step_t()
        cb.componentEnvironment = env
        return cb

    def instantiate(self, name: str = "instance", logging_on: bool = True) -> "Instance":
        env = self._next_env
        self._next_env += 1
        return Instance(self, name, env, logging_on)

    def unload(self) -> None:
        from fmpy import freeLibrary
        freeLibrary(self.handle)
        self.f = {}


class Instance:
    """One FMU instance; every FMI call returns its status and records its messages."""

    def __init__(self, lib: Library, name: str, env: int, logging_on: bool = True):
        if lib.fatal:
            raise HostRule("an instance of this FMU returned fmi2Fatal: no further calls")
        self.lib = lib
        self.name = name
        self.env = env
        self.log = lib.logs.setdefault(env, [])
        self.fatal = False
        self.freed = False
        self.last_status = OK
        self._cb = lib.callbacks(env)
        md = lib.md
        comp = lib.f["fmi2Instantiate"](name.encode(), 1, md.guid.encode(), lib.resources.encode(),
                                        ctypes.cast(ctypes.pointer(self._cb), ctypes.c_void_p),
                                        0, 1 if logging_on else 0)
        if not comp:
            self.freed = True
            raise Fail(f"fmi2Instantiate returned NULL: {self.messages_since(0) or 'no message'}")
        self.comp = comp

    # -- bookkeeping -------------------------------------------------------------
    def mark(self) -> int:
        return len(self.log)

    def messages_since(self, mark: int, min_status: int = 0) -> str:
        return "; ".join(one_line(m, 300) for s, _, m in self.log[mark:] if s >= min_status)

    def _call(self, name: str, *args) -> int:
        if self.freed:
            raise HostRule(f"{name} after fmi2FreeInstance")
        if self.fatal or self.lib.fatal:
            raise HostRule(f"{name} after fmi2Fatal")
        fn = self.lib.f.get(name)
        if fn is None:
            raise Fail(f"the FMU does not export {name}")
        status = fn(self.comp, *args)
        self.last_status = status
        if status == FATAL:
            self.fatal = True
            self.lib.fatal = True
        return status

    # -- FMI calls --------------------------------------------------------------
    def setup(self, start: float, stop: float | None = None) -> int:
        return self._call("fmi2SetupExperiment", 0, 0.0, float(start),
                          0 if stop is None else 1, 0.0 if stop is None else float(stop))

    def enter(self) -> int:
        return self._call("fmi2EnterInitializationMode")

    def exit(self) -> int:
        return self._call("fmi2ExitInitializationMode")

    def terminate(self) -> int:
        return self._call("fmi2Terminate")

    def reset(self) -> int:
        return self._call("fmi2Reset")

    def debug_logging(self, on: bool) -> int:
        return self._call("fmi2SetDebugLogging", 1 if on else 0, 0, None)

    def do_step(self, t: float, h: float, no_prior: bool = True) -> int:
        return self._call("fmi2DoStep", float(t), float(h), 1 if no_prior else 0)

    def set(self, type_: str, vrs: Sequence[int], values: Sequence[Any]) -> int:
        n = len(vrs)
        vr = (ctypes.c_uint * n)(*vrs)
        if type_ == "Real":
            return self._call("fmi2SetReal", vr, n, (ctypes.c_double * n)(*[float(x) for x in values]))
        if type_ in ("Integer", "Enumeration"):
            return self._call("fmi2SetInteger", vr, n, (ctypes.c_int * n)(*[int(x) for x in values]))
        if type_ == "Boolean":
            return self._call("fmi2SetBoolean", vr, n, (ctypes.c_int * n)(*[1 if x else 0 for x in values]))
        if type_ == "String":
            return self._call("fmi2SetString", vr, n,
                              (ctypes.c_char_p * n)(*[str(x).encode("utf-8") for x in values]))
        raise Fail(f"cannot set variables of type {type_}")

    def get(self, type_: str, vrs: Sequence[int]) -> tuple[int, list]:
        n = len(vrs)
        vr = (ctypes.c_uint * n)(*vrs)
        if type_ == "Real":
            buf = (ctypes.c_double * n)()
            st = self._call("fmi2GetReal", vr, n, buf)
            return st, list(buf)
        if type_ in ("Integer", "Enumeration", "Boolean"):
            buf = (ctypes.c_int * n)()
            st = self._call("fmi2GetBoolean" if type_ == "Boolean" else "fmi2GetInteger", vr, n, buf)
            return st, list(buf)
        if type_ == "String":
            buf = (ctypes.c_char_p * n)()
            st = self._call("fmi2GetString", vr, n, buf)
            return st, [b.decode("utf-8", "replace") if b is not None else None for b in buf] \
                if st <= WARNING else []
        raise Fail(f"cannot get variables of type {type_}")

    def get_state(self) -> tuple[int, ctypes.c_void_p]:
        state = ctypes.c_void_p()
        st = self._call("fmi2GetFMUstate", ctypes.byref(state))
        return st, state

    def set_state(self, state: ctypes.c_void_p) -> int:
        return self._call("fmi2SetFMUstate", state)

    def free_state(self, state: ctypes.c_void_p) -> int:
        return self._call("fmi2FreeFMUstate", ctypes.byref(state))

    def serialize(self, state: ctypes.c_void_p) -> tuple[int, bytes]:
        size = ctypes.c_size_t()
        st = self._call("fmi2SerializedFMUstateSize", state, ctypes.byref(size))
        if st > WARNING:
            return st, b""
        buf = (ctypes.c_char * size.value)()
        st = self._call("fmi2SerializeFMUstate", state, buf, size.value)
        return st, bytes(buf)

    def deserialize(self, data: bytes) -> tuple[int, ctypes.c_void_p]:
        state = ctypes.c_void_p()
        buf = (ctypes.c_char * len(data)).from_buffer_copy(data)
        st = self._call("fmi2DeSerializeFMUstate", buf, len(data), ctypes.byref(state))
        return st, state

    def free(self) -> None:
        """fmi2FreeInstance, unless the FMU returned fmi2Fatal (then nothing may be called)."""
        if self.freed or self.fatal or self.lib.fatal:
            return
        self.freed = True
        self.lib.f["fmi2FreeInstance"](self.comp)




def _need(inst: Instance, call: str, status: int, mark: int, t: float | None = None) -> None:
    if status > WARNING:
        at = f" at t = {t:.6g} s" if t is not None else ""
        raise Fail(f"{call}{at} returned {status_name(status)}: "
                   f"{inst.messages_since(mark) or 'no message'}")
