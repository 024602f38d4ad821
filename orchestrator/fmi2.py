"""The one FMI 2.0 binding of quadfmu: the status codes and the ctypes signatures of
the fmi2 functions, used by the master's FMU units and by the compliance checks.

``functions(dll)`` types the FMI 2.0 functions a shared library exports, as new ctypes
function objects (independent of any other binding of the same library, fmpy's
included), from the one table :data:`SIGNATURES` (the FMI 2.0 C headers,
fmi2FunctionTypes.h).
"""
from __future__ import annotations

import ctypes
from enum import IntEnum
from typing import Callable

__all__ = ["Status", "status_name", "SIGNATURES", "functions", "one_line"]


class Status(IntEnum):
    """fmi2Status."""
    OK = 0
    WARNING = 1
    DISCARD = 2
    ERROR = 3
    FATAL = 4
    PENDING = 5


_NAMES = {Status.OK: "fmi2OK", Status.WARNING: "fmi2Warning", Status.DISCARD: "fmi2Discard",
          Status.ERROR: "fmi2Error", Status.FATAL: "fmi2Fatal", Status.PENDING: "fmi2Pending"}


def status_name(status: int) -> str:
    """'fmi2OK', 'fmi2Discard', ... (the number itself when it is not a status)."""
    try:
        return _NAMES[Status(status)]
    except ValueError:
        return str(status)


_P, _uint, _double, _int, _void_p, _size_t, _char_p = (
    ctypes.POINTER, ctypes.c_uint, ctypes.c_double, ctypes.c_int, ctypes.c_void_p, ctypes.c_size_t,
    ctypes.c_char_p)

#: name -> (argument types, result type) of every FMI 2.0 co-simulation function
SIGNATURES: dict[str, tuple[list, object]] = {
    "fmi2GetTypesPlatform": ([], _char_p),
    "fmi2GetVersion": ([], _char_p),
    "fmi2Instantiate": ([_char_p, _int, _char_p, _char_p, _void_p, _int, _int], _void_p),
    "fmi2FreeInstance": ([_void_p], None),
    "fmi2SetDebugLogging": ([_void_p, _int, _size_t, _P(_char_p)], _int),
    "fmi2SetupExperiment": ([_void_p, _int, _double, _double, _int, _double], _int),
    "fmi2EnterInitializationMode": ([_void_p], _int),
    "fmi2ExitInitializationMode": ([_void_p], _int),
    "fmi2Terminate": ([_void_p], _int),
    "fmi2Reset": ([_void_p], _int),
    "fmi2GetReal": ([_void_p, _P(_uint), _size_t, _P(_double)], _int),
    "fmi2GetInteger": ([_void_p, _P(_uint), _size_t, _P(_int)], _int),
    "fmi2GetBoolean": ([_void_p, _P(_uint), _size_t, _P(_int)], _int),
    "fmi2GetString": ([_void_p, _P(_uint), _size_t, _P(_char_p)], _int),
    "fmi2SetReal": ([_void_p, _P(_uint), _size_t, _P(_double)], _int),
    "fmi2SetInteger": ([_void_p, _P(_uint), _size_t, _P(_int)], _int),
    "fmi2SetBoolean": ([_void_p, _P(_uint), _size_t, _P(_int)], _int),
    "fmi2SetString": ([_void_p, _P(_uint), _size_t, _P(_char_p)], _int),
    "fmi2GetFMUstate": ([_void_p, _P(_void_p)], _int),
    "fmi2SetFMUstate": ([_void_p, _void_p], _int),
    "fmi2FreeFMUstate": ([_void_p, _P(_void_p)], _int),
    "fmi2SerializedFMUstateSize": ([_void_p, _void_p, _P(_size_t)], _int),
    "fmi2SerializeFMUstate": ([_void_p, _void_p, _P(ctypes.c_char), _size_t], _int),
    "fmi2DeSerializeFMUstate": ([_void_p, _P(ctypes.c_char), _size_t, _P(_void_p)], _int),
    "fmi2DoStep": ([_void_p, _double, _double, _int], _int),
    "fmi2CancelStep": ([_void_p], _int),
}


def functions(dll: ctypes.CDLL, names=None) -> dict[str, Callable]:
    """The typed FMI 2.0 functions that ``dll`` exports (all of :data:`SIGNATURES`, or
    those named); a function the library lacks is left out."""
    out = {}
    for name in names or SIGNATURES:
        args, res = SIGNATURES[name]
        try:
            fn = dll[name]                  # a new function object on each lookup
        except AttributeError:
            continue
        fn.argtypes = args
        fn.restype = res
        out[name] = fn
    return out


def one_line(text, limit: int | None = None) -> str:
    """A message as one line (its non-empty lines joined with ': '), cut at ``limit``."""
    parts = [p.strip() for p in str(text).splitlines() if p.strip()]
    s = ": ".join(parts)
    if limit is not None and len(s) > limit:
        s = s[:limit - 3] + "..."
    return s
