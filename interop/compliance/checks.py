"""The checks that run in a worker process: each drives instances of one FMU with one
stimulus and returns a one-line detail, or raises Fail (Skip when it does not apply)."""
from __future__ import annotations

import math
from typing import Any, Sequence

import numpy as np

from .host import DISCARD, ERROR, FATAL, WARNING, Fail, HostRule, Instance, Library, Skip, _need, status_name
from .stimuli import Stimulus

class Runner:
    """Drives instances of one FMU with one stimulus and records its outputs."""

    def __init__(self, fmu_path: str, stim: Stimulus, unzipdir: str):
        from fmpy import read_model_description
        self.md = read_model_description(fmu_path, validate=False)
        if self.md.coSimulation is None:
            raise Fail("the FMU does not support co-simulation")
        self.unzipdir = unzipdir
        self.stim = stim
        self.vars = {v.name: v for v in self.md.modelVariables}
        self.out_vars = [v for v in self.md.modelVariables if v.causality == "output"
                         and v.type in ("Real", "Integer", "Boolean", "Enumeration")]
        self.out_groups = {}
        for v in self.out_vars:
            self.out_groups.setdefault(v.type, []).append(v.valueReference)
        self.in_vrs = [self.vars[n].valueReference for n in stim.inputs]
        self.values = np.asarray(stim.values, dtype=float).reshape(len(stim.values), len(stim.inputs))
        params: dict[str, list] = {}
        for name, (type_, value) in stim.parameters.items():
            v = self.vars[name]
            params.setdefault(type_, []).append((v.valueReference, value))
        self.params = params
        self.events: dict[int, list[tuple[str, int, Any]]] = {}
        for k, name, type_, value in stim.events:
            self.events.setdefault(int(k), []).append((type_, self.vars[name].valueReference, value))
        self.h = stim.step_size
        self.t0 = stim.start_time
        self.n = stim.n_steps
        self.lib: Library | None = None

    # -- library --------------------------------------------------------------
    def load(self) -> Library:
        self.lib = Library(self.unzipdir, self.md)
        return self.lib

    def time(self, k: int) -> float:
        return self.t0 + k * self.h

    # -- one run ----------------------------------------------------------------
    def start(self, inst: Instance, parameters: bool = True) -> None:
        """setupExperiment, start values, row 0 of the inputs, initialization."""
        m = inst.mark()
        _need(inst, "fmi2SetupExperiment", inst.setup(self.t0, self.time(self.n)), m)
        if parameters:
            for type_, pairs in self.params.items():
                m = inst.mark()
                _need(inst, f"fmi2Set{type_} (start values)",
                      inst.set(type_, [p[0] for p in pairs], [p[1] for p in pairs]), m)
        self.set_inputs(inst, 0)
        m = inst.mark()
        _need(inst, "fmi2EnterInitializationMode", inst.enter(), m)
        m = inst.mark()
        _need(inst, "fmi2ExitInitializationMode", inst.exit(), m)

    def set_inputs(self, inst: Instance, k: int) -> None:
        for type_, vr, value in self.events.get(k, ()):
            m = inst.mark()
            _need(inst, f"fmi2Set{type_} (event)", inst.set(type_, [vr], [value]), m, self.time(k))
        if self.in_vrs:
            m = inst.mark()
            row = self.values[min(k, len(self.values) - 1)]
            _need(inst, "fmi2SetReal", inst.set("Real", self.in_vrs, row), m, self.time(k))

    def outputs(self, inst: Instance) -> np.ndarray:
        vals = []
        for type_, vrs in self.out_groups.items():
            m = inst.mark()
            st, v = inst.get(type_, vrs)
            _need(inst, f"fmi2Get{type_}", st, m)
            vals.extend(v)
        return np.array(vals, dtype=float)

    def step(self, inst: Instance, k: int, no_prior: bool = True) -> np.ndarray:
        self.set_inputs(inst, k)
        m = inst.mark()
        _need(inst, "fmi2DoStep", inst.do_step(self.time(k), self.h, no_prior), m, self.time(k))
        return self.outputs(inst)

    def run(self, inst: Instance, k1: int | None = None, k0: int = 0, rec: np.ndarray | None = None,
            no_prior: bool = True, initialize: bool = True) -> np.ndarray:
        """Steps k0 .. k1-1 (from initialization when k0 = 0 and initialize); the record
        has a row per communication point k0 .. k1."""
        k1 = self.n if k1 is None else k1
        out = np.empty((k1 - k0 + 1, len(self.out_vars)))
        if k0 == 0 and initialize:
            self.start(inst)
        out[0] = self.outputs(inst)
        for k in range(k0, k1):
            out[k - k0 + 1] = self.step(inst, k, no_prior)
        return out

    def names(self) -> list[str]:
        return [v.name for v in self.out_vars]


def _identical(a: np.ndarray, b: np.ndarray) -> bool:
    return a.shape == b.shape and a.tobytes() == b.tobytes()


def _first_difference(a: np.ndarray, b: np.ndarray, names: Sequence[str], row0: int, r: Runner) -> str:
    if a.shape != b.shape:
        return f"shapes differ: {a.shape} vs {b.shape}"
    diff = (a.view(np.uint64) != b.view(np.uint64))
    rows, cols = np.nonzero(diff)
    i, j = int(rows[0]), int(cols[0])
    return (f"first difference at t = {r.time(row0 + i):.6g} s in '{names[j]}': {a[i, j]!r} vs "
            f"{b[i, j]!r} ({int(diff.sum())} values differ)")


def _finite_or_fail(rec: np.ndarray, r: Runner, what: str) -> None:
    bad = ~np.isfinite(rec)
    if bad.any():
        i, j = (int(x[0]) for x in np.nonzero(bad))
        raise Fail(f"{what}: output '{r.names()[j]}' is {rec[i, j]} at t = {r.time(i):.6g} s")




def check_lifecycle(r: Runner, opts: dict) -> str:
    recs = []
    for attempt in (1, 2):
        lib = r.load()
        inst = lib.instantiate(f"lifecycle{attempt}")
        rec = r.run(inst)
        _finite_or_fail(rec, r, f"run {attempt}")
        m = inst.mark()
        _need(inst, "fmi2Terminate", inst.terminate(), m)
        inst.free()
        lib.unload()
        recs.append(rec)
    if not _identical(recs[0], recs[1]):
        raise Fail("the second lifecycle in the same process differs from the first: "
                   + _first_difference(recs[0], recs[1], r.names(), 0, r))
    return (f"2 x (instantiate, setup, initialize, {r.n} steps, terminate, free, unload) in one "
            f"process; all fmi2OK, {len(r.out_vars)} outputs finite, runs bit-identical")


def check_instances(r: Runner, opts: dict) -> str:
    if getattr(r.md.coSimulation, "canBeInstantiatedOnlyOncePerProcess", False):
        raise Skip("the model description declares canBeInstantiatedOnlyOncePerProcess")
    lib = r.load()
    solo = lib.instantiate("solo")
    ref = r.run(solo)
    solo.terminate()
    solo.free()
    half = r.n // 2
    a = lib.instantiate("A")
    rec_a = np.empty((r.n + 1, len(r.out_vars)))
    rec_a[:half + 1] = r.run(a, half)
    b = lib.instantiate("B")
    r.start(b)
    rec_b = np.empty((r.n + 1, len(r.out_vars)))
    rec_b[0] = r.outputs(b)
    ka, kb = half, 0
    while ka < r.n or kb < r.n:
        if ka < r.n:
            rec_a[ka + 1] = r.step(a, ka)
            ka += 1
        if kb < r.n:
            rec_b[kb + 1] = r.step(b, kb)
            kb += 1
    for inst in (a, b):
        inst.terminate()
        inst.free()
    for label, rec in (("A", rec_a), ("B", rec_b)):
        if not _identical(ref, rec):
            raise Fail(f"instance {label} stepped beside the other differs from a run on its own: "
                       + _first_difference(ref, rec, r.names(), 0, r))
    return (f"B instantiated at step {half} of A, then both stepped alternately "
            f"({r.n} steps each): both bit-identical to a run on its own")


def check_reset(r: Runner, opts: dict) -> str:
    lib = r.load()
    inst = lib.instantiate("reset")
    first = r.run(inst)
    m = inst.mark()
    _need(inst, "fmi2Reset", inst.reset(), m)
    half = r.n // 2
    part = r.run(inst, half)
    if not _identical(first[:half + 1], part):
        raise Fail("after fmi2Reset, the run differs from the first one: "
                   + _first_difference(first[:half + 1], part, r.names(), 0, r))
    m = inst.mark()
    _need(inst, "fmi2Reset (mid-run)", inst.reset(), m)
    again = r.run(inst)
    inst.terminate()
    inst.free()
    if not _identical(first, again):
        raise Fail("after fmi2Reset in the middle of a run, the rerun differs from the first run: "
                   + _first_difference(first, again, r.names(), 0, r))
    return f"full run, reset, {half} steps, reset mid-run, full run: reruns bit-identical"


def _caps(md) -> tuple[bool, bool]:
    cs = md.coSimulation
    return bool(getattr(cs, "canGetAndSetFMUstate", False)), bool(getattr(cs, "canSerializeFMUstate", False))


def check_state(r: Runner, opts: dict) -> str:
    can_state, can_serialize = _caps(r.md)
    if not can_state:
        raise Skip("the model description does not declare canGetAndSetFMUstate")
    lib = r.load()
    inst = lib.instantiate("state")
    k1 = max(1, r.n // 3)
    head = r.run(inst, k1, no_prior=False)
    m = inst.mark()
    st, state = inst.get_state()
    _need(inst, "fmi2GetFMUstate", st, m)
    blob = b""
    if can_serialize:
        m = inst.mark()
        st, blob = inst.serialize(state)
        _need(inst, "fmi2SerializeFMUstate", st, m)
    tail = r.run(inst, r.n, k0=k1, no_prior=False)
    if not _identical(head[-1], tail[0]):
        raise Fail("fmi2GetFMUstate changed the outputs")
    checks = []

    def replay(target: Instance, what: str) -> None:
        got = r.run(target, r.n, k0=k1, no_prior=False)
        if not _identical(got[0], tail[0]):
            raise Fail(f"{what}: the outputs right after the restore are not those of the saved "
                       f"point: " + _first_difference(tail[:1], got[:1], r.names(), k1, r))
        if not _identical(got, tail):
            raise Fail(f"{what}: the rerun from the restored state differs: "
                       + _first_difference(tail, got, r.names(), k1, r))
        checks.append(what)

    m = inst.mark()
    _need(inst, "fmi2SetFMUstate", inst.set_state(state), m)
    replay(inst, "fmi2SetFMUstate")
    m = inst.mark()
    _need(inst, "fmi2FreeFMUstate", inst.free_state(state), m)
    if can_serialize:
        m = inst.mark()
        st, copy = inst.deserialize(blob)
        _need(inst, "fmi2DeSerializeFMUstate", st, m)
        m = inst.mark()
        _need(inst, "fmi2SetFMUstate (deserialized)", inst.set_state(copy), m)
        replay(inst, "deserialized state")
        inst.free_state(copy)
        other = lib.instantiate("state-copy")
        r.start(other)
        r.run(other, 3, no_prior=False, initialize=False)   # move it away from the saved point
        m = other.mark()
        st, copy2 = other.deserialize(blob)
        _need(other, "fmi2DeSerializeFMUstate (second instance)", st, m)
        m = other.mark()
        _need(other, "fmi2SetFMUstate (second instance)", other.set_state(copy2), m)
        replay(other, "deserialized state in a second instance")
        other.free_state(copy2)
        other.terminate()
        other.free()
    inst.terminate()
    inst.free()
    size = f" ({len(blob)} bytes serialized)" if can_serialize else ""
    return (f"state saved at t = {r.time(k1):.6g} s{size}; {', '.join(checks)}: "
            f"{r.n - k1} steps bit-identical")


def _real_parameters(md) -> list:
    return [v for v in md.modelVariables if v.causality == "parameter" and v.type == "Real"
            and v.variability in ("fixed", "tunable")]


def check_invalid_parameters(r: Runner, opts: dict) -> str:
    params = _real_parameters(r.md)
    if not params:
        raise Skip("the FMU has no Real parameters")
    lib = r.load()
    ways: dict[str, int] = {}
    for v in params:
        for bad in (math.nan, math.inf):
            inst = lib.instantiate(f"invalid_{v.name}")
            label = f"{v.name} = {bad}"
            how = None
            try:
                _need(inst, "fmi2SetupExperiment", inst.setup(r.t0, r.time(r.n)), inst.mark())
                for type_, pairs in r.params.items():
                    pairs = [p for p in pairs if p[0] != v.valueReference]
                    if pairs:
                        _need(inst, f"fmi2Set{type_} (start values)",
                              inst.set(type_, [p[0] for p in pairs], [p[1] for p in pairs]), inst.mark())
                r.set_inputs(inst, 0)
                m = inst.mark()
                st = inst.set("Real", [v.valueReference], [bad])
                if st == FATAL:
                    raise Fail(f"{label}: fmi2SetReal returned fmi2Fatal: {inst.messages_since(m)}")
                if st >= ERROR:
                    if not inst.messages_since(m):
                        raise Fail(f"{label}: fmi2SetReal returned {status_name(st)} without a message")
                    how = "fmi2SetReal error"
                else:
                    m = inst.mark()
                    st = inst.enter()
                    if st <= WARNING:
                        st = inst.exit()
                    if st == FATAL:
                        raise Fail(f"{label}: initialization returned fmi2Fatal: "
                                   f"{inst.messages_since(m)}")
                    init_errors = inst.messages_since(m, ERROR)
                    if st >= DISCARD:
                        if not inst.messages_since(m):
                            raise Fail(f"{label}: initialization returned {status_name(st)} without a message")
                        how = f"initialization {status_name(st)}"
                    else:
                        m = inst.mark()
                        st = inst.do_step(r.t0, r.h)
                        step_msg = inst.messages_since(m)
                        if st == FATAL:
                            raise Fail(f"{label}: fmi2DoStep returned fmi2Fatal: {step_msg}")
                        if st <= WARNING:
                            raise Fail(f"{label}: accepted silently (initialization and fmi2DoStep "
                                       f"returned {status_name(st)})")
                        if not init_errors:
                            raise Fail(f"{label}: initialization returned fmi2OK without an error "
                                       f"message; fmi2DoStep then returned {status_name(st)}")
                        if not step_msg:
                            raise Fail(f"{label}: fmi2DoStep returned {status_name(st)} without a message")
                        how = f"fmi2Error logged at initialization, fmi2DoStep {status_name(st)}"
            finally:
                if not inst.fatal:
                    if inst.last_status <= DISCARD:
                        try:
                            inst.terminate()
                        except HostRule:
                            pass
                    inst.free()
            ways[how] = ways.get(how, 0) + 1
    summary = "; ".join(f"{n} x {how}" for how, n in sorted(ways.items()))
    return f"{len(params)} Real parameters x (NaN, +Inf) refused with a message ({summary})"


def check_nonfinite_inputs(r: Runner, opts: dict) -> str:
    ins = [v for v in r.md.modelVariables if v.causality == "input" and v.type == "Real"]
    if not ins:
        raise Skip("the FMU has no Real inputs")
    can_state, _ = _caps(r.md)
    lib = r.load()
    k = max(1, r.n // 2) if can_state else min(max(1, r.n // 2), 20)
    m_after = min(20, r.n - k)
    inst = lib.instantiate("nonfinite")
    r.run(inst, k, no_prior=False)
    clean = None
    state = None
    if can_state:
        st, state = inst.get_state()
        _need(inst, "fmi2GetFMUstate", st, inst.mark())
        clean = r.run(inst, k + m_after, k0=k, no_prior=False)
    statuses: dict[str, int] = {}
    fresh_needed = False
    for v in ins:
        for bad in (math.nan, math.inf, -math.inf):
            label = f"{v.name} = {bad} at t = {r.time(k):.6g} s"
            if can_state and not fresh_needed:
                _need(inst, "fmi2SetFMUstate", inst.set_state(state), inst.mark())
            else:
                inst.free()
                inst = lib.instantiate("nonfinite")
                r.run(inst, k, no_prior=False)
                if can_state:
                    st, state = inst.get_state()
                    _need(inst, "fmi2GetFMUstate", st, inst.mark())
            r.set_inputs(inst, k)
            m = inst.mark()
            st = inst.set("Real", [v.valueReference], [bad])
            where = "fmi2SetReal"
            if st <= WARNING:
                st = inst.do_step(r.time(k), r.h, False)
                where = "fmi2DoStep"
            msg = inst.messages_since(m)
            if st == FATAL:
                raise Fail(f"{label}: {where} returned fmi2Fatal: {msg}")
            if st <= WARNING:
                outs = r.outputs(inst)
                bad_out = [n for n, x in zip(r.names(), outs) if not math.isfinite(x)]
                extra = f"; outputs {', '.join(bad_out[:3])} are not finite" if bad_out else ""
                raise Fail(f"{label}: fmi2DoStep returned {status_name(st)}{extra}")
            if not msg:
                raise Fail(f"{label}: {where} returned {status_name(st)} without a message")
            if st == DISCARD:
                real_outs = [vv for vv in r.out_vars if vv.type == "Real"]
                sti, outs = inst.get("Real", [vv.valueReference for vv in real_outs])
                _need(inst, f"fmi2GetReal after {where} returned fmi2Discard", sti, inst.mark())
                bad_out = [vv.name for vv, x in zip(real_outs, outs) if not math.isfinite(x)]
                if bad_out:
                    raise Fail(f"{label}: after {where} returned fmi2Discard, outputs "
                               f"{', '.join(bad_out[:3])} are not finite")
            fresh_needed = st >= ERROR      # after fmi2Error only fmi2FreeInstance is allowed
            key = f"{where} {status_name(st)}"
            statuses[key] = statuses.get(key, 0) + 1
    recovered = ""
    if can_state and not fresh_needed:
        _need(inst, "fmi2SetFMUstate", inst.set_state(state), inst.mark())
        again = r.run(inst, k + m_after, k0=k, no_prior=False)
        if not _identical(clean, again):
            raise Fail("after the refused steps, restoring the state and stepping on does not repeat "
                       "the clean run: " + _first_difference(clean, again, r.names(), k, r))
        recovered = f"; restored state then repeats the clean run for {m_after} steps"
    inst.free()
    summary = ", ".join(f"{n} x {s}" for s, n in sorted(statuses.items()))
    return f"{len(ins)} Real inputs x (NaN, +Inf, -Inf) refused with a message ({summary}){recovered}"


def check_value_references(r: Runner, opts: dict) -> str:
    lib = r.load()
    vrs = {v.valueReference for v in r.md.modelVariables}
    bad = max(vrs) + 1000 if vrs else 1000
    inst = lib.instantiate("vr")
    r.start(inst)
    results = []
    for call, fn in (("fmi2GetReal", lambda: inst.get("Real", [bad])[0]),
                     ("fmi2GetInteger", lambda: inst.get("Integer", [bad])[0]),
                     ("fmi2GetBoolean", lambda: inst.get("Boolean", [bad])[0]),
                     ("fmi2GetString", lambda: inst.get("String", [bad])[0]),
                     ("fmi2SetReal", lambda: inst.set("Real", [bad], [1.0])),
                     ("fmi2SetInteger", lambda: inst.set("Integer", [bad], [1])),
                     ("fmi2SetBoolean", lambda: inst.set("Boolean", [bad], [True])),
                     ("fmi2SetString", lambda: inst.set("String", [bad], ["x"]))):
        m = inst.mark()
        st = fn()
        msg = inst.messages_since(m)
        if st == FATAL:
            raise Fail(f"{call} with the unknown value reference {bad} returned fmi2Fatal: {msg}")
        if st != ERROR or not msg:
            raise Fail(f"{call} with the unknown value reference {bad} returned {status_name(st)}"
                       f"{'' if msg else ' without a message'} (expected fmi2Error with a message)")
        results.append(call)
        inst.free()
        inst = lib.instantiate("vr")
        r.start(inst)
    inst.free()
    return f"unknown value reference {bad}: {len(results)} get/set calls returned fmi2Error with a message"
