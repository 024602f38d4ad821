"""The fuzz check: hypothesis generates sequences of FMI calls in random order, each run
on a fresh instance; it fails when the process crashes or hangs, or an FMU answers
fmi2Fatal."""
from __future__ import annotations

import ctypes
import math

from .checks import Runner
from .config import DEFAULT_FUZZ_EXAMPLES
from .host import FATAL, WARNING, Fail, Library, Skip

# -- fuzz ------------------------------------------------------------------------------


def _fuzz_strategies(md):
    from hypothesis import strategies as st

    by_type: dict[str, list[int]] = {}
    for v in md.modelVariables:
        t = "Integer" if v.type == "Enumeration" else v.type
        by_type.setdefault(t, []).append(v.valueReference)
    reals = st.one_of(st.sampled_from([0.0, -0.0, 1.0, -1.0, 0.5, 1e-12, -1e-9, math.nan, math.inf,
                                       -math.inf, 5e-324]),
                      st.floats(min_value=-1e3, max_value=1e3, allow_nan=False))
    ints = st.one_of(st.sampled_from([0, 1, -1, 2, 5]), st.integers(min_value=-100, max_value=100))
    texts = st.text(alphabet=st.characters(blacklist_categories=("Cs",), blacklist_characters="\x00"),
                    max_size=12)
    values = {"Real": reals, "Integer": ints, "Boolean": st.booleans(), "String": texts}
    times = st.one_of(st.sampled_from([0.0, 0.01, 1.0]), st.floats(min_value=-10.0, max_value=100.0),
                      st.sampled_from([math.nan, math.inf, -math.inf]))
    steps = st.one_of(st.sampled_from([1e-4, 1e-3, 1e-2, 0.1, 1.0]),
                      st.sampled_from([0.0, -0.01, 5e-324, math.nan, math.inf, -math.inf]))
    calls = [st.just(("setup",)), st.tuples(st.just("setup_at"), times),
             st.just(("enter",)), st.just(("exit",)), st.just(("terminate",)),
             st.just(("reset",)), st.tuples(st.just("debug"), st.booleans()),
             st.tuples(st.just("step"), times, steps), st.just(("step_next",)),
             st.just(("get_state",)), st.tuples(st.just("set_state"), st.integers(0, 3)),
             st.tuples(st.just("free_state"), st.integers(0, 3)),
             st.tuples(st.just("serialize"), st.integers(0, 3)),
             st.tuples(st.just("deserialize"), st.integers(0, 3))]
    for t, vrs in by_type.items():
        if t not in values:
            continue
        sub = st.lists(st.sampled_from(vrs), min_size=1, max_size=min(6, len(vrs)))
        calls.append(st.tuples(st.just("set"), st.just(t),
                               sub.flatmap(lambda l, t=t: st.tuples(st.just(l), st.lists(
                                   values[t], min_size=len(l), max_size=len(l))))))
        calls.append(st.tuples(st.just("get"), st.just(t), sub))
    prefixes = st.sampled_from([(), (("setup",),), (("setup",), ("enter",)),
                                (("setup",), ("enter",), ("exit",))])
    body = st.lists(st.one_of(*calls), min_size=3, max_size=40)
    return st.tuples(prefixes, body).map(lambda pb: list(pb[0]) + pb[1])


def _call_text(call) -> str:
    kind = call[0]
    if kind == "set":
        _, t, (vrs, vals) = call
        return f"set{t}({list(vrs)}, {list(vals)})"
    if kind == "get":
        return f"get{call[1]}({list(call[2])})"
    return f"{kind}({', '.join(repr(a) for a in call[1:])})"


def _fuzz_execute(lib: Library, seq, progress) -> str | None:
    """Run one call sequence on a fresh instance. Returns a description of a Fatal, else None."""
    inst = lib.instantiate("fuzz")
    states: list[ctypes.c_void_p] = []
    blobs: list[bytes] = []
    t_next = 0.0
    try:
        for i, call in enumerate(seq):
            progress(f"call {i}: {call!r}")
            kind = call[0]
            if kind == "setup":
                inst.setup(0.0)
            elif kind == "setup_at":
                inst.setup(call[1])
            elif kind == "enter":
                inst.enter()
            elif kind == "exit":
                inst.exit()
            elif kind == "terminate":
                inst.terminate()
            elif kind == "reset":
                inst.reset()
            elif kind == "debug":
                inst.debug_logging(call[1])
            elif kind == "step":
                if inst.do_step(call[1], call[2], False) <= WARNING:
                    t_next = call[1] + call[2]
            elif kind == "step_next":
                if inst.do_step(t_next, 0.01, False) <= WARNING:
                    t_next += 0.01
            elif kind == "get_state":
                st, s = inst.get_state()
                if st <= WARNING and s:
                    states.append(s)
            elif kind in ("set_state", "free_state", "serialize"):
                if not states:
                    continue
                j = call[1] % len(states)
                if kind == "set_state":
                    inst.set_state(states[j])
                elif kind == "free_state":
                    inst.free_state(states.pop(j))
                else:
                    st, b = inst.serialize(states[j])
                    if st <= WARNING:
                        blobs.append(b)
            elif kind == "deserialize":
                if not blobs:
                    continue
                st, s = inst.deserialize(blobs[call[1] % len(blobs)])
                if st <= WARNING and s:
                    states.append(s)
            elif kind == "set":
                _, t, (vrs, vals) = call
                inst.set(t, vrs, vals)
            elif kind == "get":
                inst.get(call[1], call[2])
            if inst.fatal:
                shown = ", ".join(_call_text(c) for c in seq[:i + 1])
                return (f"call {i + 1} of the sequence [{shown}] returned fmi2Fatal: "
                        f"{inst.messages_since(0, FATAL) or 'no message'}")
        for s in states:
            inst.free_state(s)
        return None
    finally:
        inst.free()


def _fuzz_seeds(md) -> list[list[tuple]]:
    """Hand-written call sequences that run before the random ones: the classic hazards
    of call order (stepping before or after initialization, initializing twice, FMU
    states carried across initialization, reset and terminate, parameters changed
    after initialization, non-finite inputs)."""
    init = [("setup",), ("enter",), ("exit",)]
    seeds = [
        [("step_next",)],
        [("setup",), ("step_next",)],
        [("setup",), ("enter",), ("step_next",), ("exit",), ("step_next",)],
        init + [("terminate",), ("step_next",), ("get_state",), ("set_state", 0)],
        init + [("enter",), ("exit",), ("step_next",)],
        [("get_state",)] + init + [("step_next",), ("set_state", 0), ("step_next",)],
        init + [("step_next",), ("get_state",), ("reset",), ("set_state", 0), ("step_next",)],
        init + [("step_next",), ("get_state",), ("serialize", 0), ("reset",), ("deserialize", 0),
                ("set_state", 1), ("step_next",)],
        init + [("terminate",), ("reset",)] + init + [("step_next",)],
    ]
    params = [v for v in md.modelVariables if v.causality == "parameter" and v.type == "Real"]
    for v in params[:3]:
        for bad in (-1e3, math.nan):
            seeds.append(init + [("set", "Real", ([v.valueReference], [bad])), ("step_next",),
                                 ("get_state",), ("reset",), ("set_state", 0), ("step_next",)])
    ins = [v.valueReference for v in md.modelVariables if v.causality == "input" and v.type == "Real"]
    if ins:
        seeds.append(init + [("set", "Real", (ins, [math.nan] * len(ins))), ("step_next",),
                             ("step_next",), ("get_state",), ("set_state", 0)])
    return seeds


def check_fuzz(r: Runner, opts: dict) -> str:
    try:
        from hypothesis import HealthCheck, Phase, given, settings
    except ImportError:
        raise Skip("the fuzz check needs hypothesis, which is not installed: pip install 'quadfmu[check]' "
                   "(or: pip install hypothesis)") from None

    lib = r.load()
    n = int(opts.get("fuzz_examples", DEFAULT_FUZZ_EXAMPLES))
    found: list[str] = []
    count = [0, 0]
    progress = opts.get("progress", lambda s: None)

    @settings(max_examples=n, derandomize=True, database=None, deadline=None,
              phases=(Phase.explicit, Phase.generate), suppress_health_check=list(HealthCheck),
              report_multiple_bugs=False)
    @given(_fuzz_strategies(r.md))
    def fuzz(seq):
        if found:
            return
        count[0] += 1
        count[1] += len(seq)
        progress(f"sequence {count[0]}")
        msg = _fuzz_execute(lib, seq, progress)
        if msg:
            found.append(msg)

    for seq in _fuzz_seeds(r.md):
        count[0] += 1
        count[1] += len(seq)
        progress(f"seed sequence {count[0]}")
        msg = _fuzz_execute(lib, seq, progress)
        if msg:
            raise Fail(msg)
    fuzz()
    if found:
        raise Fail(found[0])
    return (f"{count[0]} random call sequences ({count[1]} calls) on fresh instances: "
            f"no crash, no hang, no fmi2Fatal")
