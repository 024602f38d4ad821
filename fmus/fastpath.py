"""What quadfmu's FMI loader (``fmus/loader/fmi2_loader.c``) learns from a slave, so that
it serves fmi2Get/Set{Real,Integer,Boolean} in C and calls Python only where FMI needs it.

A slave of any kind (a :class:`~quadfmu.fmus.slave.QuadfmuSlave` subclass) keeps its values
in one flat list indexed by value reference, and its get and set methods only read and
write that list once initialization mode is over. The loader keeps a C copy of the list
(doubles for Real, ints for Integer and Boolean), answers gets and sets from it, and
calls Python for everything else:

* :func:`announce`: the slave's ``__init__`` leaves a weak reference to itself in the
  ``sys`` attribute :data:`REGISTRY`, a dict keyed by the thread (``_thread.get_ident()``,
  the ``pthread_self()`` of the host thread). The loader empties its thread's entry before
  it calls pythonfmu's fmi2Instantiate or fmi2Reset and takes it afterwards: the slave
  pythonfmu has just built. A slave that never announces itself (a plain ``Fmi2Slave``)
  gets every call through pythonfmu, as before.
* ``slave._fmi2_fast_path()`` returns ``(values, types, fixed, out0, on_set, ready, quiet,
  skipped)``: the value list; one type code per value reference (:data:`TYPE_CODES`,
  bytes); 1 per value reference that is a fixed parameter (bytes); the first value
  reference of the outputs, which are declared last and are all that ``do_step`` writes; a
  method the loader calls, before it next calls Python, when it has served sets in C (what
  a set marks); a method that says whether gets and sets may now be served from the values
  (after initialization mode); and, for a slave whose outputs stay constant between known
  times (a timed sequence), ``quiet(h)``: after a successful doStep, the range ``(since,
  until)`` such that a doStep of size ``h`` ending at ``since <= t + h < until``, with no
  value set in between, changes nothing but the slave's time (else None), and
  ``skipped(t)``, which sets that time. It returns None for a slave class that overrides a get or set
  method: then that method runs for every call.
* The loader serves a get or set in C when ``ready()`` said so and every value reference
  is one of that type (and not a fixed parameter, for a set); anything else (a bad value
  reference, a fixed parameter, String values, initialization mode, where outputs follow
  the inputs) goes to the slave's own method through pythonfmu, with the same refusals and
  messages. Before any call into Python it writes the values set in C into the list (and
  calls ``on_set``); after ``do_step`` it reads the outputs back, after any other call
  the whole list, and asks ``ready()`` again.
* It calls ``do_step`` itself (pythonfmu's call would build three strings each step to
  look at an empty log queue), passes the messages of the slave's log queue to the host's
  logger as pythonfmu does, only when there are some, and keeps what pythonfmu keeps for
  fmi2GetRealStatus / fmi2GetBooleanStatus (the last successful time, whether the slave
  wants to terminate). A doStep that ``quiet`` says changes nothing it answers in C (the
  slave's time is set with ``skipped`` before Python is next called); any other call into
  Python ends that until the next doStep in Python.
"""
from __future__ import annotations

import sys
from _thread import get_ident
from _weakref import ref

#: the attribute of ``sys`` through which the loader finds the slave it instantiated
REGISTRY = "_quadfmu_fmi2_slaves"
#: the type code of each FMI type in the ``types`` bytes
TYPE_CODES = {"Real": b"R", "Integer": b"I", "Boolean": b"B", "String": b"S"}
#: the methods a slave class must not override for the loader to serve gets and sets in C
SERVED_IN_C = ("get_real", "get_integer", "get_boolean", "set_real", "set_integer", "set_boolean",
               "_get", "_set")

__all__ = ["REGISTRY", "TYPE_CODES", "SERVED_IN_C", "announce", "serves_in_c"]


def announce(slave) -> None:
    """Leave a weak reference to ``slave`` for a loader instantiating on this thread."""
    registry = getattr(sys, REGISTRY, None)
    if registry is None:
        registry = {}
        setattr(sys, REGISTRY, registry)
    registry[get_ident()] = ref(slave)


def serves_in_c(cls: type, base: type) -> bool:
    """Whether the loader may serve the gets and sets of ``cls`` in C: it overrides none of
    ``base``'s get and set methods."""
    return all(getattr(cls, name) is getattr(base, name) for name in SERVED_IN_C)
