"""Putting a foreign FMU in a slot of a scenario's system: what ``quadfmu slot SLOT FILE.fmu
--write FILE`` writes and what ``quadfmu.Scenario.swap`` applies, one code path.

From the match of the FMU to the slot (:func:`quadfmu.slotmatch.match`) and the scenario's
resolved system, :func:`plan_swap` makes the *overlay*: the keys a scenario that extends the
given one says, so that

* the FMU takes the place of the slot's FMU (the same instance key, ``replace = true``: none of
  the old model's parameters reach it), with the start values the scenario gave the slot's
  inputs carried over to the variables they matched, and ``feedthrough = false`` where the slot
  expects no feedthrough and the FMU declares no output dependencies;
* the conventions adapters (QuadConventions) the match asks for are added, with the match's
  parameters and, for rotor speeds or thrusts, the rotor constants read from the FMU's own
  parameters of those names (``k_f``, ``k_m``, ``arm`` or ``l``, ``kappa``);
* every connection to or from the slot's FMU goes to the endpoint the match gives (the FMU's
  variable, or the adapter's), with the factor and offset of a frame change (``linear``)
  composed with the connection's own; the connections between the FMU and the adapters are
  added; a port the FMU lacks loses its connections;
* the metrics, plots, ``[record]``, ``[abort]``, ``[[agree]]`` and ``[[events]]`` that name the
  slot's variables name their endpoints; a metric whose signal has no endpoint is marked as
  written for the old model (``models``), so that it is n/a with a note where the FMU lacks
  the signal; a plot that shows one is left out; an [[agree]] entry on a variable the FMU
  lacks is left out;
* the scenario's variants and comparisons are left out (the overlay flies one system);
* under Jacobi each adapter on a path adds one step of lag (docs/slots/): a controller that
  computes ahead and is told its lag (``horizon``, ``preview``) and a sequencer that leads
  (``lead``) get the values that compensate it as ``algorithms.jacobi`` start values, so that
  ``quadfmu run --algorithm jacobi`` and the SSP export for Jacobi engines set them.

:func:`scenario_toml` writes the overlay as the scenario file that extends the given one.
"""
from __future__ import annotations

import copy
import math
import os
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping

from quadfmu.orchestrator.schema import ScenarioError, ScenarioSpec, split_signal

#: QuadConventions' rotor constants and the names a foreign model may give them
ROTOR_CONSTANTS = {"k_f": ("k_f", "kf", "k_T", "kT", "c_T", "cT", "k_thrust"),
                   "k_m": ("k_m", "km", "k_Q", "kQ", "c_Q", "cQ", "k_drag", "k_torque"),
                   "arm": ("arm", "l", "L", "arm_length", "d"),
                   "kappa": ("kappa", "k_yaw")}
#: parameters of quadfmu's models that count steps of lag, and the adapter paths whose lag they
#: take up under Jacobi (docs/decisions.md: horizon = 1 + D_m + D_c, preview = 1 + D_c, lead = 1 + D_c)
LAG_PARAMETERS = {"QuadController": {"horizon": ("state", "command"), "preview": ("command",)},
                  "QuadSequencer": {"lead": ("command",)}}


class SwapError(ValueError):
    """A swap that cannot be made; ``str()`` is one line."""


@dataclass
class Swap:
    instance: str                        # the key of the slot's FMU
    overlay: dict                        # what a scenario extending the given one says
    notes: list = field(default_factory=list)
    not_applicable: list = field(default_factory=list)   # metrics marked as the old model's
    adapters: dict = field(default_factory=dict)         # adapter instance -> parameters


def slot_instance(spec: ScenarioSpec, slot: str, instance: str | None = None) -> str:
    """The key of the FMU that fills ``slot`` in the scenario (its ``slot`` key)."""
    held = [k for k, s in spec.fmus.items() if s.slot == slot]
    if instance is not None:
        if instance not in spec.fmus:
            raise SwapError(f"{spec.file}: no FMU {instance!r} (its FMUs: {', '.join(spec.fmus)})")
        if spec.fmus[instance].slot not in (None, slot):
            raise SwapError(f"{spec.file}: fmus.{instance} fills the {spec.fmus[instance].slot} slot, not {slot}")
        return instance
    if len(held) == 1:
        return held[0]
    slots = ", ".join(f"{k} ({s.slot})" for k, s in spec.fmus.items() if s.slot) or "none named"
    if not held:
        raise SwapError(f"{spec.file}: no FMU of the scenario fills the {slot} slot (its slots: {slots})")
    raise SwapError(f"{spec.file}: several FMUs fill the {slot} slot ({', '.join(held)}): name one (--instance)")


def _number(text: str) -> float | None:
    try:
        x = float(text)
    except (TypeError, ValueError):
        return None
    return x if math.isfinite(x) else None


def _rotor_constants(model) -> tuple[dict, list]:
    """The adapter's rotor constants from the foreign model's parameters of those names."""
    params = {v.name: v for v in model.variables if v.causality == "parameter" and v.type == "Real"}
    out, notes = {}, []
    for ours, names in ROTOR_CONSTANTS.items():
        for n in names:
            if n in params and _number(params[n].start) is not None:
                out[ours] = _number(params[n].start)
                if n != ours:
                    notes.append(f"the adapter's {ours} is the FMU's {n} = {out[ours]:g}")
                break
    return out, notes


def plan_swap(spec: ScenarioSpec, system, slot, match, model, fmu_ref: str, instance: str | None = None,
              adapter: bool | Mapping[str, Mapping[str, Any]] = True,
              parameters: Mapping[str, Any] | None = None) -> Swap:
    """The overlay that puts the foreign FMU (its match ``match`` to the slot ``slot``, its model
    description ``model``, named in the scenario by ``fmu_ref``) in the scenario's slot.
    ``system`` is the scenario's resolved system (its links, variables and models). ``adapter``:
    True (the adapters the match asks for), a mapping adapter instance -> parameters over the
    match's, or False (no adapter: a port that needs one is refused). ``parameters``: the FMU's
    own start values."""
    if not match.ok:
        raise SwapError(f"{model.path}: the {slot.name} slot's required port(s) "
                        f"{', '.join(match.missing)} cannot be matched")
    inst = slot_instance(spec, slot.name, instance)
    from quadfmu import slotmatch
    swap = Swap(inst, {})
    if adapter is False and match.adapters:
        needs = [p.port for p in match.ports if p.status == "adapter"]
        raise SwapError(f"{model.path}: the port(s) {', '.join(needs)} need the conventions adapter "
                        "(adapter=False)")
    extra = dict(adapter) if isinstance(adapter, Mapping) else {}
    names = {slotmatch.FOREIGN: inst}
    for a in match.adapters:
        name, n = a, 2
        while name in spec.fmus and name != inst:
            name, n = f"{a}_{n}", n + 1
        names[a] = name
    bad = set(extra) - set(match.adapters)
    if bad:
        raise SwapError(f"adapter parameters for {', '.join(sorted(bad))}: the match has no such adapter "
                        f"(its adapters: {', '.join(match.adapters) or 'none'})")

    # what replaces each of the slot's variables: (instance, variable, factor, offset)
    ends: dict[str, tuple[str, str, float, float]] = {}
    for ours, (i, v) in match.endpoints.items():
        ends[ours] = (names[i], v, 1.0, 0.0)
    for ours, theirs, f, o, _ in match.linear:
        ends[ours] = (inst, theirs, f, o)
    slot_vars = {v: p for p in slot.ports for v in p.variables}

    def signal(sig: str) -> str | None:
        """A signal of the scenario with the slot's FMU's variable replaced by its endpoint (a
        signal read as it is: only endpoints without a factor); None when it has none."""
        fmu, var = split_signal(sig)
        if fmu != inst:
            return sig
        if var == "*":
            return sig
        if var in ends and ends[var][2:] == (1.0, 0.0):
            return f"{ends[var][0]}.{ends[var][1]}"
        if var in {v.name for v in model.variables}:
            return sig
        return None

    ov = swap.overlay
    # ---- the FMU and its adapters ----------------------------------------------------
    old = spec.fmus[inst]
    old_model = system.infos[inst].model_name
    given = {v.name: x for v, x in system.parameters.get(inst, [])}
    starts: dict[str, Any] = {}
    for var, value in given.items():
        e = ends.get(var)
        if var in slot_vars and slot_vars[var].causality == "input" and e and e[0] == inst:
            starts[e[1]] = value * e[2] + e[3] if isinstance(value, float) else value
    initial = _initial_state(slot, match, system.infos[inst], given, swap.notes)
    carried = {v for v in given if v in slot_vars and ends.get(v, ("",))[0] == inst}
    carried |= {v for sp in slot.initial if sp.name in match.initial for v in sp.variables}
    dropped = sorted(set(given) - carried)
    if dropped:
        swap.notes.append(f"the scenario's start values of {old_model} that the FMU does not take (it keeps its "
                          f"own): {', '.join(dropped)}")
    starts.update(initial)
    starts.update(parameters or {})
    table: dict[str, Any] = {"replace": True, "fmu": fmu_ref, "slot": slot.name}
    if starts:
        table["parameters"] = starts
    outs = [v for v in model.variables if v.causality == "output"]
    ins = [v for v in model.variables if v.causality == "input"]
    if slot.feedthrough is False and ins and outs and all(model.output_dependencies.get(v.name) is None for v in outs):
        table["feedthrough"] = False
        swap.notes.append("feedthrough = false: the slot has no direct feedthrough and the FMU declares no "
                          "output dependencies")
    fmus_ov: dict[str, Any] = {inst: table}
    for a, params in match.adapters.items():
        params = dict(params)
        if "actuation" in params:
            consts, notes = _rotor_constants(model)
            params.update(consts)
            swap.notes += notes
            swap.notes.append(f"the adapter {names[a]}'s rotor layout is QuadConventions' config 'x': set its "
                              "config if the FMU's rotors are '+'")
        params.update(extra.get(a, {}))
        swap.adapters[names[a]] = params
        fmus_ov[names[a]] = {"fmu": "QuadConventions", "parameters": params}
    ov["fmus"] = fmus_ov

    # ---- connections -----------------------------------------------------------------
    source_conns = list((spec.source or {}).get("connections", []))
    by_key: dict[str, list] = {}
    for link in system.links:
        by_key.setdefault(link.key, []).append(link)
    conns: list[dict] = []
    lost: list[str] = []
    for i, c in enumerate(source_conns):
        links = by_key.get(f"connections[{i}]", [])
        if not any(inst in (link.src_fmu, link.dst_fmu) for link in links):
            conns.append(c)
            continue
        for link in links:
            conv = (link.factor, link.offset)
            named = {}
            for side, (fmu, var) in (("from", (link.src_fmu, link.src.name)), ("to", (link.dst_fmu, link.dst.name))):
                named[side] = f"{fmu}.{var}"
                if fmu != inst:
                    continue
                e = ends.get(var)
                if e is None:
                    lost.append(named[side])
                    break
                named[side] = f"{e[0]}.{e[1]}"
                # an output of the slot is e_f theirs + e_o, then the connection's map; an input
                # takes the connection's map, then e_f x + e_o
                conv = _compose(conv, e[2:]) if side == "from" else _compose(e[2:], conv)
            else:
                conns.append(_connection(named["from"], named["to"], *conv))
    for (a, va), (b, vb) in match.internal:
        conns.append(_connection(f"{names[a]}.{va}", f"{names[b]}.{vb}", 1.0, 0.0))
    if lost:
        swap.notes.append(f"not connected (the FMU has no such port): {', '.join(sorted(set(lost)))}")
    ov["connections"] = conns

    # ---- what the scenario reads ------------------------------------------------------
    metrics_ov: dict[str, Any] = {}
    for name, m in spec.metrics.items():
        changed: dict[str, Any] = {}
        lacking = False
        for key in ("signals", "minus", "divide"):
            value = getattr(m, key)
            items = value if isinstance(value, list) else [value]
            new = []
            for x in items:
                if isinstance(x, str):
                    y = signal(x)
                    if y is None:
                        lacking, y = True, x
                    new.append(y)
                else:
                    new.append(x)
            if new != items:
                changed[key] = new if isinstance(value, list) else new[0]
        if lacking and not (m.models and inst in m.models):
            changed["models"] = {**(m.models or {}), inst: old_model}
        if lacking:
            swap.not_applicable.append(name)
        if changed:
            metrics_ov[name] = changed
    if metrics_ov:
        ov["metrics"] = metrics_ov
    plots_ov = []
    for p in spec.plots:
        change: dict[str, Any] = {}
        lacking = False
        for key in ("signals", "minus", "overlay", "hline"):
            value = getattr(p, key)
            if not value:
                continue
            new = []
            for x in value:
                y = signal(x) if isinstance(x, str) else x
                if y is None:
                    lacking = True
                new.append(y)
            if new != value:
                change[key] = new
        if lacking:
            plots_ov.append({"file": p.file, "remove": True})
            swap.notes.append(f"plot {p.file} left out: it shows a signal the FMU lacks")
        elif change:
            plots_ov.append({"file": p.file, **change})
    if plots_ov:
        ov["plots"] = plots_ov
    record = [y for y in (signal(s) for s in spec.record) if y is not None]
    record += [f"{names[a]}.*" for a in match.adapters if f"{names[a]}.*" not in record]
    if record != spec.record:
        ov["record"] = {"signals": record}
    if spec.abort is not None:
        sigs = [y for y in (signal(s) for s in spec.abort.signals) if y is not None]
        if sigs != spec.abort.signals:
            ov["abort"] = {"signals": sigs} if sigs else {"remove": True}
    agree_ov = []
    for a in spec.agree:
        if not any(split_signal(v)[0] == inst for v in a.variables) or (a.models and inst in a.models):
            continue
        new = [signal(v) for v in a.variables]
        if any(y is None for y in new):
            agree_ov.append({"variables": a.variables, "remove": True})
        elif new != a.variables:
            agree_ov.append({"replace": a.variables, **_agree_dict(a), "variables": new})
    if agree_ov:
        ov["agree"] = agree_ov
    if any(fmu == inst for e in spec.events for fmu, _, _ in e.sets):
        events = []
        for e in spec.events:
            sets = {}
            for fmu, var, value in e.sets:
                end = ends.get(var) if fmu == inst else (fmu, var, 1.0, 0.0)
                if end is None:
                    swap.notes.append(f"event at {e.time:g} s: {inst}.{var} left out (the FMU has no such port)")
                    continue
                sets[f"{end[0]}.{end[1]}"] = value * end[2] + end[3] if isinstance(value, float) else value
            if sets:
                events.append({"time": e.time, "set": sets})
        ov["events"] = events

    # ---- one system: no variants ------------------------------------------------------
    if spec.variants:
        ov["variants"] = {"remove": True}
        if spec.comparisons:
            ov["comparisons"] = [{"name": c.name, "remove": True} for c in spec.comparisons]
        for key, entries in (("criteria", spec.criteria), ("claims", spec.claims)):
            kept = [x for x in entries if x.variants is not None]
            if kept:
                ov[key] = [{"replace": x.name, **_entry(spec, key, x.index)} for x in kept]
        swap.notes.append(f"the scenario's variants ({', '.join(spec.variants)}) are left out: the swapped "
                          "system is its own system")

    # ---- the lag the adapters add under Jacobi --------------------------------------
    paths = [a.removeprefix("conventions_") for a in match.adapters]
    lag_ov: dict[str, dict] = {}
    for name, info in system.infos.items():
        lag_table = LAG_PARAMETERS.get(info.model_name)
        if not lag_table or name == inst:
            continue
        base = {v.name: x for v, x in system.parameters.get(name, [])}
        jacobi = spec.fmus[name].algorithms.get("jacobi", {})
        values = {}
        for pname, on in lag_table.items():
            steps = sum(paths.count(p) for p in on)
            if not steps or pname not in info.variables:
                continue
            now = jacobi.get(pname, base.get(pname, _start(info.variables[pname])))
            values[pname] = int(now) + steps
        if values:
            lag_ov[name] = {"algorithms": {"jacobi": {"parameters": values}}}
            swap.notes.append(f"under Jacobi '{name}' is told the steps of lag the adapters add: "
                              + ", ".join(f"{k} = {v}" for k, v in values.items()))
    for name, t in lag_ov.items():
        ov["fmus"][name] = t
    return swap


def _initial_state(slot, match, info, given: Mapping[str, Any], notes: list) -> dict[str, float]:
    """The foreign FMU's start values of its initial state (the slot's ``initial`` ports: the
    plant's position and attitude), from the values the scenario gives quadfmu's model there (or its
    defaults), in the foreign conventions of the state adapter."""
    from quadfmu.plant.conventions import order_quaternion, quaternion_to_frames, world_vector
    conv = match.adapters.get("conventions_state", {})
    world, body = conv.get("world", "NED"), conv.get("body", "FRD")
    order = conv.get("quaternion", "scalar_last")
    out: dict[str, float] = {}
    for sp in slot.initial:
        if not all(v in info.variables for v in sp.variables):
            continue
        values = []
        for v in sp.variables:
            x = given.get(v, info.variables[v].start)
            values.append(float(x) if x is not None else 0.0)
        names = match.initial.get(sp.name)
        if names is None:
            notes.append(f"the FMU has no start value of its {sp.description} ({', '.join(sp.variables)} = "
                         f"{', '.join(f'{x:g}' for x in values)} in the scenario): it starts from its own")
            continue
        if sp.size == 3:
            values = list(world_vector(tuple(values), world))
        elif sp.size == 4:
            values = list(order_quaternion(quaternion_to_frames(tuple(values), world, body), order))
        out.update(zip(names, [x + 0.0 for x in values]))      # no -0.0 in a written file
    return out


def _start(v) -> Any:
    try:
        return int(float(v.start))
    except (TypeError, ValueError):
        return 0


def _compose(outer: tuple[float, float], inner: tuple[float, float]) -> tuple[float, float]:
    """(factor, offset) of x -> outer(inner(x)), each x -> factor x + offset."""
    return outer[0] * inner[0], outer[0] * inner[1] + outer[1]


def _connection(src: str, dst: str, factor: float, offset: float) -> dict:
    c: dict[str, Any] = {"from": src, "to": dst}
    if factor != 1.0:
        c["factor"] = factor
    if offset != 0.0:
        c["offset"] = offset
    return c


def _agree_dict(a) -> dict:
    d: dict[str, Any] = {}
    if a.note:
        d["note"] = a.note
    if a.rtol:
        d["rtol"] = a.rtol
    if a.models:
        d["models"] = dict(a.models)
    return d


def _entry(spec: ScenarioSpec, key: str, index: int) -> dict:
    """A criterion's or claim's table as the scenario has it, without ``variants``."""
    entry = copy.deepcopy((spec.source or {}).get(key, [])[index])
    entry.pop("variants", None)
    return entry


# --------------------------------------------------------------------------- TOML


_BARE = re.compile(r"^[A-Za-z0-9_-]+$")
#: the order of the sections of a written scenario
_ORDER = ("scenario", "fmus", "connections", "events", "record", "abort", "metrics", "criteria", "claims",
          "plots", "agree", "comparisons", "summary", "variants", "sweep")


def _key(k: str) -> str:
    return k if _BARE.match(k) else _string(k)


def _string(s: str) -> str:
    return '"' + s.replace("\\", "\\\\").replace('"', '\\"').replace("\n", "\\n") + '"'


def _value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if math.isnan(v):
            return "nan"
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        return repr(v)
    if isinstance(v, str):
        return _string(v)
    if isinstance(v, list):
        return "[" + ", ".join(_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{ " + ", ".join(f"{_key(k)} = {_value(x)}" for k, x in v.items()) + " }"
    raise TypeError(f"no TOML for {type(v).__name__}")


def _table(path: list[str], data: dict, out: list[str]) -> None:
    """``[path]`` with the scalar and inline values of ``data``, then its sub-tables."""
    inline = {k: v for k, v in data.items() if not (isinstance(v, dict) and any(isinstance(x, dict) for x in v.values()))
              and not (isinstance(v, dict) and k in ("models", "algorithms"))}
    nested = {k: v for k, v in data.items() if k not in inline}
    if inline or not nested:
        out.append("")
        out.append("[" + ".".join(_key(p) for p in path) + "]")
        out += [f"{_key(k)} = {_value(v)}" for k, v in inline.items()]
    for k, v in nested.items():
        if k in ("models", "algorithms"):
            for cond, body in v.items():
                _table(path + [k, cond], body, out)
        else:
            _table(path + [k], v, out)


def scenario_toml(overlay: Mapping[str, Any], extends: str, header: list[str]) -> str:
    """The scenario file of an overlay that extends the file ``extends``: ``header`` as comment
    lines, then the keys (connections and events as arrays of inline tables, one per line)."""
    import textwrap
    out = []
    for line in header:
        indent = "  " if line.startswith("- ") else ""
        out += [f"# {x}".rstrip() for x in textwrap.wrap(line, 96, subsequent_indent=indent,
                                                        break_on_hyphens=False, break_long_words=False)]
    out += ["", f"extends = {_string(extends)}"]
    keys = sorted(overlay, key=lambda k: _ORDER.index(k) if k in _ORDER else len(_ORDER))
    for k in keys:                      # the values that are not tables come before the first table
        v = overlay[k]
        if isinstance(v, dict) and v.get("remove") is True and len(v) == 1:
            out.append(f"{_key(k)} = {{ remove = true }}")
        elif k in ("connections", "events"):
            out += ["", f"{k} = [          # an array replaces the base's whole"]
            out += [f"  {_value(x)}," for x in v] + ["]"]
    for k in keys:
        v = overlay[k]
        if isinstance(v, dict) and v.get("remove") is True and len(v) == 1 or k in ("connections", "events"):
            continue
        if isinstance(v, list):
            for entry in v:
                out += ["", f"[[{k}]]"] + [f"{_key(kk)} = {_value(x)}" for kk, x in entry.items()]
        elif k in ("fmus", "metrics", "variants"):
            for name, body in v.items():
                _table([k, name], body, out)
        elif isinstance(v, dict):
            _table([k], v, out)
        else:
            out.append(f"{_key(k)} = {_value(v)}")
    return "\n".join(out) + "\n"


def extends_path(base: Path, written: Path) -> str:
    """How a written scenario names the file it extends: relative to its folder when the base is
    in that folder or below it, else the absolute path."""
    base, folder = Path(base).resolve(), Path(written).resolve().parent
    try:
        return base.relative_to(folder).as_posix()
    except ValueError:
        return str(base)


def fmu_path_for(path: Path, written: Path) -> str:
    """An FMU file as a written scenario names it (see :func:`extends_path`)."""
    return extends_path(path, written)


def check_slots(slot_table, sc, fmus, refs, system=None) -> None:
    """quadfmu's check of a system before a run: every FMU that names its slot and is not one
    of quadfmu's models for it (the slot's ``ours``) must have each of the slot's required ports
    (matched as ``quadfmu slot`` matches them) and, once the system is resolved (``system``),
    connect the variables that carry them. A ScenarioError of one line names the port."""
    from quadfmu import slotmatch
    for name, spec in fmus.items():
        slot = slot_table.get(spec.slot) if spec.slot else None
        if slot is None:
            continue
        info = refs[name][1]
        if info.model_name in slot.ours:
            continue
        ref = refs[name][0]
        if not isinstance(ref, (str, os.PathLike)):
            continue
        try:
            m = slotmatch.match(slot.name, ref)
        except slotmatch.BadInput as e:
            raise sc.error(f"{spec.key}.fmu", str(e)) from None
        for port in slot.ports:
            if not port.required:
                continue
            pm = next(p for p in m.ports if p.port == port.name)
            if pm.status == "missing":
                raise sc.error(f"{spec.key}", f"{info.model_name} ({Path(ref).name}) lacks the {slot.name} slot's "
                                              f"required port '{port.name}' ({port.description})")
            if system is None:
                continue
            linked = {link.dst.name for link in system.links if link.dst_fmu == name} if port.causality == "input" \
                else {link.src.name for link in system.links if link.src_fmu == name}
            loose = [v for v in pm.foreign if v not in linked]
            if loose:
                raise sc.error(f"{spec.key}", f"the {slot.name} slot's required port '{port.name}' is "
                                              f"{info.model_name}'s {', '.join(pm.foreign)}, and "
                                              f"{', '.join(loose)} {'is' if len(loose) == 1 else 'are'} not "
                                              f"connected (quadfmu slot {slot.name} FILE.fmu --write writes the "
                                              "scenario that connects it)")


__all__ = ["Swap", "SwapError", "plan_swap", "slot_instance", "scenario_toml", "extends_path", "check_slots",
           "ScenarioError"]
