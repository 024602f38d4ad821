"""``quadfmu slot SLOT FILE.fmu``: does a foreign FMU fit a slot of quadfmu's loop?

It reads the FMU's model description and matches its inputs and outputs to the slot's
contract (quadfmu.fmus.slots): by quadfmu's own names first, then by the names other tools
give the same signals (``r``, ``pos[1]``, ``x y z``, ``phi theta psi``, Simulink's
bus-flattened ``attitude_cmd.tau[1]``: the bus path is kept, the signal's name and index are
matched), then in the other representations the conventions adapter (QuadConventions)
converts (Euler angles or a rotation matrix for the attitude, rotor speeds or thrusts for the
thrust and torques). It reads each matched variable's description and unit for the
conventions it states (ENU or NED, FLU or FRD, a scalar-first quaternion, a world-frame
velocity) and says what needs the adapter, with the adapter's parameters.

The result (:class:`SlotMatch`) holds, for every variable of quadfmu's in the slot, the
endpoint a scenario connects in its place (the foreign FMU's variable, or the adapter's),
the connections between the foreign FMU and each adapter, the adapters' parameters, and
the vector connections that a frame change alone turns into a signed permutation
(``linear``: one source per target with a factor of +-1, and for a yaw in ENU an offset
of pi/2), so that a scenario can be
written from it.

Exit codes: 0 when every required port is matched, 1 when one is not (the verdict lists
it), 2 on bad input (one line: a file that is no FMU, an FMU for Model Exchange only, FMI
1.0 or 3.0, a slot that does not exist).
"""
from __future__ import annotations

import argparse
import json
import math
import re
import sys
import zipfile
from dataclasses import asdict, dataclass, field
from pathlib import Path
from xml.etree import ElementTree

from quadfmu.fmus.slots import SLOT_NAMES, Slot, SlotPort, slots

EXIT_OK, EXIT_MISSING, EXIT_BAD_INPUT = 0, 1, 2

#: the foreign FMU's instance in the match's endpoints, and the adapters' instances: one per bundle
#: (a master that orders its FMUs as units, as quadfmu's Gauss-Seidel does, needs the state and the
#: command of a loop in separate instances, though one QuadConventions declares both paths'
#: dependencies apart)
FOREIGN = "slot"
ADAPTERS = {"state": "conventions_state", "command": "conventions_command", "desired": "conventions_desired"}


class BadInput(ValueError):
    """Input ``quadfmu slot`` cannot judge; ``str()`` is the one line it prints."""


# --------------------------------------------------------------------------- the FMU


@dataclass(frozen=True)
class Variable:
    name: str
    causality: str
    type: str
    description: str
    unit: str
    start: str = ""                    # the start value as the model description writes it


@dataclass(frozen=True)
class ForeignModel:
    path: str
    model_name: str
    fmi_version: str
    variables: tuple[Variable, ...]
    output_dependencies: dict          # output name -> tuple of input names, or None (all)


def read_fmu(path) -> ForeignModel:
    """The variables of an FMI 2.0 co-simulation FMU; :class:`BadInput` for anything else."""
    path = Path(path)
    if not path.is_file():
        raise BadInput(f"{path}: no such file")
    try:
        with zipfile.ZipFile(path) as zf:
            try:
                xml = zf.read("modelDescription.xml")
            except KeyError:
                raise BadInput(f"{path}: not an FMU (the archive has no modelDescription.xml)") from None
    except zipfile.BadZipFile:
        raise BadInput(f"{path}: not an FMU (not a zip archive)") from None
    try:
        root = ElementTree.fromstring(xml)
    except ElementTree.ParseError as e:
        raise BadInput(f"{path}: modelDescription.xml does not parse: {e}") from None
    version = root.get("fmiVersion", "")
    if root.tag != "fmiModelDescription" or not version:
        raise BadInput(f"{path}: modelDescription.xml is not an FMI model description")
    if not version.startswith("2."):
        raise BadInput(f"{path}: an FMI {version} FMU; quadfmu's slots take FMI 2.0 co-simulation FMUs")
    if root.find("CoSimulation") is None:
        raise BadInput(f"{path}: a Model Exchange FMU only (no CoSimulation); quadfmu's slots take FMI 2.0 "
                       "co-simulation FMUs")
    units = {}
    for t in root.iterfind("TypeDefinitions/SimpleType"):
        real = t.find("Real")
        if real is not None and real.get("unit"):
            units[t.get("name")] = real.get("unit")
    variables = []
    for sv in root.iterfind("ModelVariables/ScalarVariable"):
        typed = next((c for c in sv if c.tag in ("Real", "Integer", "Boolean", "String", "Enumeration")), None)
        if typed is None:
            continue
        unit = typed.get("unit") or units.get(typed.get("declaredType", ""), "")
        variables.append(Variable(sv.get("name", ""), sv.get("causality", "local"), typed.tag,
                                  sv.get("description", ""), unit, typed.get("start", "")))
    index = {i + 1: v.name for i, v in enumerate(variables)}
    deps: dict = {}
    for u in root.iterfind("ModelStructure/Outputs/Unknown"):
        name = index.get(int(u.get("index", "0")))
        d = u.get("dependencies")
        deps[name] = None if d is None else tuple(index.get(int(i), "?") for i in d.split())
    return ForeignModel(str(path), root.get("modelName", ""), version, tuple(variables), deps)


# --------------------------------------------------------------------------- names


@dataclass(frozen=True)
class Name:
    """A variable name read as bus path, signal and index: ``attitude_cmd.tau[1]`` is
    (("attitude_cmd",), "tau", (1,)); ``p_x`` is ((), "p", ("x",)); ``R[1,2]`` and ``R_12``
    give (1, 2); a name without an index has ``index`` ()."""
    path: tuple[str, ...]
    base: str
    index: tuple


def _split_path(name: str) -> list[str]:
    parts, depth, cur = [], 0, ""
    for ch in name:
        if ch in "[(":
            depth += 1
        elif ch in "])":
            depth -= 1
        if ch == "." and depth == 0:
            parts.append(cur)
            cur = ""
        else:
            cur += ch
    parts.append(cur)
    return parts


_BRACKET = re.compile(r"^(?P<base>.+?)\s*[\[(]\s*(?P<i>\d+)\s*(?:,\s*(?P<j>\d+)\s*)?[\])]$")
_SUFFIX_LETTER = re.compile(r"^(?P<base>.+?)_(?P<c>[xyzw])$")
_SUFFIX_DIGITS = re.compile(r"^(?P<base>.+?)_(?P<d>\d{1,2})$")
_TRAILING_DIGIT = re.compile(r"^(?P<base>[A-Za-z]+)(?P<d>\d)$")


def parse_names(name: str) -> list[Name]:
    """Every reading of a variable name (``R_12`` is entry (1, 2) of ``R`` or entry 12 of ``R``)."""
    parts = _split_path(name)
    path, leaf = tuple(parts[:-1]), parts[-1]
    out = [Name(path, leaf, ())]
    m = _BRACKET.match(leaf)
    if m:
        idx = (int(m["i"]),) if m["j"] is None else (int(m["i"]), int(m["j"]))
        return [Name(path, m["base"], idx)]
    m = _SUFFIX_LETTER.match(leaf)
    if m:
        out.append(Name(path, m["base"], (m["c"],)))
    m = _SUFFIX_DIGITS.match(leaf)
    if m:
        d = m["d"]
        out.append(Name(path, m["base"], (int(d),)))
        if len(d) == 2:
            out.append(Name(path, m["base"], (int(d[0]), int(d[1]))))
    m = _TRAILING_DIGIT.match(leaf)
    if m:
        out.append(Name(path, m["base"], (int(m["d"]),)))
    return out


def _component_orders(n: int) -> list[tuple]:
    """The index sets that name the n components of a vector, in the contract's order: 1-based,
    0-based, x y z (a quaternion: x y z w, the scalar last as quadfmu's)."""
    orders = [tuple((i,) for i in range(1, n + 1)), tuple((i,) for i in range(n))]
    if n == 3:
        orders.append((("x",), ("y",), ("z",)))
    if n == 4:
        orders.append((("x",), ("y",), ("z",), ("w",)))
    if n == 9:
        orders.append(tuple((i, j) for i in (1, 2, 3) for j in (1, 2, 3)))
    return orders


# --------------------------------------------------------------------------- conventions


def _norm_unit(u: str) -> str:
    u = (u or "").strip()
    if u in ("", "-", "1", "one"):
        return "1"
    return re.sub(r"[\s.*]+", " ", u.replace("^", "")).strip()


#: units a foreign model may use for a signal whose slot unit is the key, with the factor to it
UNIT_FACTORS = {"rad": {"deg": "pi/180"}, "rad/s": {"deg/s": "pi/180", "rpm": "2 pi/60", "rev/min": "2 pi/60"},
                "m": {"mm": "1e-3", "cm": "1e-2"}, "N m": {"N mm": "1e-3"}}

_WORLD = (("ENU", re.compile(r"\bENU\b|east[-, ]+north[-, ]+up|\bz[- ]up\b", re.I)),
          ("NED", re.compile(r"\bNED\b|north[-, ]+east[-, ]+down|\bz[- ]down\b", re.I)))
_BODY = (("FLU", re.compile(r"\bFLU\b|forward[-, ]+left[-, ]+up", re.I)),
         ("FRD", re.compile(r"\bFRD\b|forward[-, ]+right[-, ]+down", re.I)))
_INERTIAL = re.compile(r"\b(world|inertial|earth|navigation|ENU|NED|ground)\b", re.I)
_BODY_WORD = re.compile(r"\bbody\b", re.I)
_SCALAR = re.compile(r"\bscalar\b", re.I)
_SCALAR_FIRST = re.compile(r"scalar[- _]first|scalar part first|\(\s*w\s*,\s*x\s*,\s*y\s*,\s*z\s*\)", re.I)
_SCALAR_LAST = re.compile(r"scalar[- _]last|scalar part last|\(\s*x\s*,\s*y\s*,\s*z\s*,\s*w\s*\)", re.I)
_VELOCITY_HINTS = {"v_e": "inertial", "V_e": "inertial", "v_world": "inertial", "v_inertial": "inertial",
                   "v_b": "body", "V_b": "body", "v_body": "body"}


def _first(patterns, text: str) -> str:
    for value, rx in patterns:
        if rx.search(text):
            return value
    return ""


# --------------------------------------------------------------------------- the match


@dataclass
class PortMatch:
    """How one port of the slot is matched. ``status``: "matched" (the foreign variables carry
    it in quadfmu's conventions), "adapter" (through a conventions adapter), "linear" (a frame
    change, on the connections: see SlotMatch.linear), "missing"."""
    port: str
    causality: str
    required: bool
    status: str
    foreign: list = field(default_factory=list)      # the foreign variables, in the contract's order
    representation: str = ""                          # euler | matrix | rotor_speed | rotor_thrust
    conventions: dict = field(default_factory=dict)   # what the foreign descriptions state
    notes: list = field(default_factory=list)


@dataclass
class SlotMatch:
    slot: str
    fmu: str
    model_name: str
    ports: list
    #: quadfmu's variable -> (instance, variable) a scenario connects in its place; the instance
    #: is FOREIGN (the foreign FMU) or one of ADAPTERS' instances
    endpoints: dict
    #: connections between the foreign FMU and the adapters: ((instance, variable), (instance, variable))
    internal: list
    #: adapter instance -> QuadConventions parameters
    adapters: dict
    #: (quadfmu variable, foreign variable, factor, offset, causality of the port in the slot):
    #: the same signal in another frame or order, a signed permutation of quadfmu's components
    #: (factor +-1), or a yaw about another world axis (factor -1, offset pi/2: the map is its
    #: own inverse); the connection runs from the foreign variable to quadfmu's for an output of
    #: the slot, the other way for an input: target = factor * source + offset
    linear: list
    #: foreign inputs no port feeds (they keep their start values) and outputs no port reads
    unfed: list
    unread: list
    notes: list
    #: start-value ports of the slot (its initial state) -> the foreign parameters that set them
    initial: dict = field(default_factory=dict)

    @property
    def missing(self) -> list:
        return [p.port for p in self.ports if p.status == "missing" and p.required]

    @property
    def ok(self) -> bool:
        return not self.missing

    def to_json(self) -> str:
        d = asdict(self)
        d["missing"] = self.missing
        d["ok"] = self.ok
        return json.dumps(d, indent=2)


class _Index:
    """The foreign FMU's inputs and outputs by (causality, path, base) -> {index: variable}."""

    def __init__(self, model: ForeignModel):
        self.by_name = {v.name: v for v in model.variables}
        self.groups: dict = {}
        self.scalars: dict = {}
        for v in model.variables:
            if v.causality not in ("input", "output", "parameter"):
                continue
            for n in parse_names(v.name):
                if n.index:
                    self.groups.setdefault((v.causality, n.path, n.base), {})[n.index] = v
                else:
                    self.scalars.setdefault((v.causality, n.path, n.base), v)

    def vector(self, causality: str, bases, n: int):
        """The first foreign vector with one of ``bases`` and n components: (variables in the
        contract's order, the index style), or None."""
        for base in bases:
            for (c, path, b), comps in self.groups.items():
                if c != causality or b != base:
                    continue
                for order in _component_orders(n):
                    if all(i in comps for i in order) and len({comps[i].name for i in order}) == n:
                        return [comps[i] for i in order], order
        return None

    def components(self, causality: str, names_sets):
        """Scalars named as the components (x, y, z / phi, theta, psi) under one bus path."""
        for names in names_sets:
            paths = {p for (c, p, b) in self.scalars if c == causality and b == names[0]}
            for path in sorted(paths):
                found = [self.scalars.get((causality, path, nm)) for nm in names]
                if all(found):
                    return found
        return None

    def scalar(self, causality: str, bases):
        for base in bases:
            for (c, path, b), v in self.scalars.items():
                if c == causality and b == base:
                    return v
        return None


def _quaternion_order(variables, order_style) -> tuple[str, str]:
    """(order, how it was found) of four foreign quaternion variables in index order."""
    if order_style and order_style[-1] == ("w",):
        return "scalar_last", "named x, y, z, w"
    if order_style and order_style[0] == (0,):
        return "scalar_first", "indexed from 0 (q0 is the scalar)"
    text = " ".join(v.description for v in variables)
    if _SCALAR_FIRST.search(text):
        return "scalar_first", "its description says scalar first"
    if _SCALAR_LAST.search(text):
        return "scalar_last", "its description says scalar last"
    if _SCALAR.search(variables[0].description):
        return "scalar_first", "the first component's description says scalar"
    if _SCALAR.search(variables[3].description):
        return "scalar_last", "the last component's description says scalar"
    return "", ""


def _is_quaternion(port: SlotPort) -> bool:
    return port.size == 4 and "scalar last" in port.convention


def _conventions(port: SlotPort, variables, order_style, model_world: str, model_body: str,
                 representation: str = "") -> tuple[dict, list]:
    """The conventions the foreign variables state, and notes on what was assumed."""
    text = " ".join(v.description for v in variables)
    conv, notes = {}, []
    world_sensitive = port.name in ("p", "v", "q", "q_d") or "world" in port.frame
    body_sensitive = port.name in ("v", "w", "tau", "q", "q_d", "w_d") or "body" in port.frame
    if port.name == "e_q" or port.size == 1:   # an error quaternion is the same in any frame pair, and a
        world_sensitive = body_sensitive = False   # scalar (a thrust magnitude, a yaw) has no components
    if world_sensitive:
        w = _first(_WORLD, text) or model_world
        if w:
            conv["world"] = w
    if body_sensitive:
        b = _first(_BODY, text) or model_body
        if b:
            conv["body"] = b
    if _is_quaternion(port) and not representation:
        order, how = _quaternion_order(variables, order_style)
        if order:
            conv["quaternion"] = order
            if order != "scalar_last":
                notes.append(f"order: {how}")
        else:
            notes.append("the quaternion order is not stated: taken as quadfmu's (scalar last); set the "
                         "adapter's quaternion if it is not")
    if port.name == "v":
        base = parse_names(variables[0].name)[-1].base
        hint = _VELOCITY_HINTS.get(base)
        if hint is None:
            body_word, inertial_word = bool(_BODY_WORD.search(text)), bool(_INERTIAL.search(text))
            hint = "inertial" if inertial_word and not body_word else ("body" if body_word else "")
        if hint:
            conv["velocity"] = hint
        else:
            notes.append("the velocity's frame is not stated: taken as the body frame (quadfmu's)")
    return conv, notes


def _unit_notes(port: SlotPort, variables, unit: str | None = None) -> list:
    want = _norm_unit(port.unit if unit is None else unit)
    unit = port.unit if unit is None else unit
    out = []
    for v in variables:
        have = _norm_unit(v.unit)
        if not v.unit or have == want:
            continue
        factor = UNIT_FACTORS.get(want, {}).get(have)
        out.append(f"{v.name} is in {v.unit}, the slot's unit is {unit}"
                   + (f": a factor {factor} on its connection" if factor else ": check the unit"))
    return out


_QUADFMU = {"world": "NED", "body": "FRD", "quaternion": "scalar_last", "velocity": "body"}
#: yaw signals and the offset of their map to an ENU world with an FLU body: R_ENU,FLU = M R C =
#: Rz(pi/2 - psi) Ry(-theta) Rx(phi) for R = Rz(psi) Ry(theta) Rx(phi), so the yaw is pi/2 - psi and
#: its derivatives change sign
YAWS = {"psi_d": math.pi / 2, "psi_d_dot": 0.0, "psi_d_ddot": 0.0}


def _foreign_convention(conv: dict) -> dict:
    """The conventions that differ from quadfmu's."""
    return {k: v for k, v in conv.items() if _QUADFMU.get(k) != v}


def _adapter_names(adapter_port: str, n: int, side: str) -> list[str]:
    """QuadConventions' variables of a port (``in_p_x`` ...), as its port table names them."""
    from quadfmu.fmus.quadfmu_conventions import QuadConventions
    table = {p.name: p for p in QuadConventions.INPUTS + QuadConventions.OUTPUTS}
    names = list(table[f"{side}_{adapter_port}"].names)
    assert len(names) == n or adapter_port in ("f", "omega")
    return names


def _signed_permutation(frame: str, kind: str):
    """(source component, factor) of each component of a vector after a frame change from quadfmu's
    frame to ``frame`` (world ENU, body FLU); the map is its own inverse."""
    if kind == "world" and frame == "ENU":
        return ((1, 1.0), (0, 1.0), (2, -1.0))
    if kind == "body" and frame == "FLU":
        return ((0, 1.0), (1, -1.0), (2, -1.0))
    return ((0, 1.0), (1, 1.0), (2, 1.0))


def match(slot_name: str, fmu) -> SlotMatch:
    """Match the FMU at ``fmu`` to the slot ``slot_name``; :class:`BadInput` for an unknown slot or
    a file that is no FMI 2.0 co-simulation FMU."""
    table = slots()
    if slot_name not in table:
        raise BadInput(f"unknown slot {slot_name!r} (one of {', '.join(SLOT_NAMES)})")
    slot = table[slot_name]
    model = read_fmu(fmu)
    return _match(slot, model)


def _match(slot: Slot, model: ForeignModel) -> SlotMatch:
    idx = _Index(model)
    all_text = " ".join(v.description for v in model.variables)
    model_world, model_body = _first(_WORLD, all_text), _first(_BODY, all_text)
    ports: list[PortMatch] = []

    for port in slot.ports:
        n = port.size
        causality = port.causality
        pm = PortMatch(port.name, causality, port.required, "missing")
        got = None
        exact = [idx.by_name.get(v) for v in port.variables]
        if all(x is not None and x.causality == causality for x in exact):
            got = (exact, None)
        elif n == 1:
            v = idx.scalar(causality, (port.name,) + port.aliases)
            if v is not None:
                got = ([v], None)
        else:
            got = idx.vector(causality, (port.name,) + port.aliases, n)
            if got is None and port.components:
                comps = idx.components(causality, port.components)
                if comps is not None:
                    got = (comps, None)
        if got is None:
            for label, value, bases, comp_sets, size in port.adapter:
                alt = idx.vector(causality, bases, size)
                if alt is None and comp_sets:
                    comps = idx.components(causality, comp_sets)
                    alt = (comps, None) if comps else None
                if alt is not None:
                    got = alt
                    pm.representation = value
                    pm.notes.append(f"as {label}")
                    break
        if got is not None:
            variables, style = got
            if any(v.type != port.type and not (port.type == "Integer" and v.type == "Enumeration")
                   for v in variables):
                pm.notes.append(f"type {variables[0].type}, the slot's is {port.type}: not connectable")
                got = None
        if got is None:
            if port.note:
                pm.notes.append(port.note)
            ports.append(pm)
            continue
        variables, style = got
        pm.foreign = [v.name for v in variables]
        if pm.representation in ("rotor_speed", "rotor_thrust"):
            pm.conventions = {}
            pm.notes += _unit_notes(port, variables, "rad/s" if pm.representation == "rotor_speed" else "N")
        else:
            pm.conventions, notes = _conventions(port, variables, style, model_world, model_body,
                                                 pm.representation)
            pm.notes += notes
            pm.notes += _unit_notes(port, variables, {"euler": "rad", "matrix": "1"}.get(pm.representation))
        pm.status = "matched"
        ports.append(pm)

    # which bundles need the conventions adapter
    by_port = {p.port: p for p in ports}
    contract = {p.name: p for p in slot.ports}
    needs: list[str] = []                 # the bundles that need an adapter, in the slot's order
    for p in ports:
        sp = contract[p.port]
        if p.status == "matched" and sp.bundle and sp.bundle not in needs and \
                (p.representation or _foreign_convention(p.conventions)):
            needs.append(sp.bundle)
    adapters: dict[str, dict] = {}
    endpoints: dict[str, tuple] = {}
    internal: list = []
    linear: list = []
    notes: list = []
    for bundle in needs:
        inst = ADAPTERS[bundle]
        members = [p for p in slot.ports if p.bundle == bundle]
        params = adapters.setdefault(inst, {})
        conv: dict = {}
        for sp in members:
            pm = by_port[sp.name]
            if pm.status != "matched":
                continue
            for k, v in pm.conventions.items():
                if conv.setdefault(k, v) != v:
                    notes.append(f"{sp.name} states {k} {v}, another port {conv[k]}: check the adapter's {k}")
            if pm.representation in ("euler", "matrix"):
                params["attitude"] = pm.representation
            if pm.representation in ("rotor_speed", "rotor_thrust"):
                params["actuation"] = pm.representation
        direction = "to_quadfmu" if members[0].causality == "output" else "from_quadfmu"
        key = "command" if bundle == "command" else "state"
        params[key] = direction
        for k in ("world", "body", "quaternion", "velocity"):
            if k in conv and key == "state":
                params[k] = conv[k]
        if key == "command" and "body" in conv:
            params["body"] = conv["body"]
        for sp in members:
            pm = by_port[sp.name]
            ours_side, foreign_side = ("out", "in") if direction == "to_quadfmu" else ("in", "out")
            if sp.adapter_port == "euler" and pm.status != "matched" and direction == "to_quadfmu":
                # quadfmu's Euler angles from the adapter's attitude, though the FMU gives none
                pm.status = "adapter"
                pm.notes.append("from the adapter's attitude")
            if pm.status != "matched" and pm.status != "adapter":
                continue
            for ours, theirs in zip(sp.variables, _adapter_names(sp.adapter_port, sp.size, ours_side)):
                endpoints[ours] = (inst, theirs)
            if pm.status == "matched":
                port_name = {"rotor_speed": "omega", "rotor_thrust": "f"}.get(pm.representation) or \
                    {"euler": "euler", "matrix": "R"}.get(pm.representation) or sp.adapter_port
                if port_name in ("omega", "f") and sp.name != "T":
                    pm.status = "adapter"           # the rotors carry T and tau together, once
                    continue
                if sp.adapter_port == "euler" and direction == "to_quadfmu" and \
                        by_port["q"].representation != "euler":
                    pm.status = "adapter"           # from the adapter's attitude, not the FMU's angles
                    pm.notes.append("from the adapter's attitude")
                    continue
                names = _adapter_names(port_name, len(pm.foreign), foreign_side)
                for theirs, adapter_var in zip(pm.foreign, names):
                    pair = ((FOREIGN, theirs), (inst, adapter_var)) if direction == "to_quadfmu" else \
                        ((inst, adapter_var), (FOREIGN, theirs))
                    internal.append(pair)
                pm.status = "adapter"

    for inst, params in adapters.items():
        for k in ("world", "body", "quaternion", "velocity"):
            if params.get(k) == _QUADFMU[k]:
                del params[k]                       # the adapter's default: quadfmu's own
        if "actuation" in params:
            notes.append(f"the adapter {inst} needs the foreign model's rotors: config, arm, k_f and k_m (rotor "
                         "speeds) or kappa (rotor thrusts); --write reads them from the FMU's parameters of "
                         "those names (arm also as l), config stays 'x'")
    # ports outside the adapters' bundles: direct, or a signed permutation for a frame change
    for sp in slot.ports:
        pm = by_port[sp.name]
        if pm.status != "matched":
            continue
        foreign = _foreign_convention(pm.conventions)
        if pm.representation:
            pm.notes.append("needs the conventions adapter, which has no channel for it")
            pm.status = "missing"
            continue
        if set(foreign) == {"quaternion"} and sp.size == 4:
            for k, src in enumerate((3, 0, 1, 2)):        # scalar first: (q_4, q_1, q_2, q_3)
                linear.append((sp.variables[src], pm.foreign[k], 1.0, 0.0, sp.causality))
            pm.status = "linear"
            pm.notes.append("the components are reordered on the connections")
            continue
        if foreign and sp.size == 3 and ("world" in foreign or "body" in foreign) and \
                set(foreign) <= {"world", "body"}:
            kind = "world" if "world" in sp.frame else "body"
            frame = foreign.get(kind, "")
            perm = _signed_permutation(frame, kind)
            for k, (src, factor) in enumerate(perm):
                linear.append((sp.variables[src], pm.foreign[k], factor, 0.0, sp.causality))
            pm.status = "linear"
            pm.notes.append(f"{kind} {frame}: the components swap and change sign on the connections")
            continue
        if sp.name in YAWS and model_world == "ENU":
            linear.append((sp.variables[0], pm.foreign[0], -1.0, YAWS[sp.name], sp.causality))
            pm.status = "linear"
            pm.notes.append("a yaw in ENU/FLU (from east, anticlockwise): psi_ENU = pi/2 - psi_NED, on the "
                            "connection")
            continue
        if foreign:
            pm.notes.append(f"states {', '.join(f'{k} {v}' for k, v in foreign.items())}: needs a conversion "
                            "quadfmu's connections do not make")
            pm.status = "missing"
            continue
        for ours, theirs in zip(sp.variables, pm.foreign):
            endpoints[ours] = (FOREIGN, theirs)
    fed = {b[1] for a, b in internal if b[0] == FOREIGN} | {e[1] for e in endpoints.values() if e[0] == FOREIGN} \
        | {f for _, f, _, _, _ in linear}
    unfed = [v.name for v in model.variables if v.causality == "input" and v.name not in fed]
    unread = [v.name for v in model.variables if v.causality == "output" and v.name not in fed]
    # the step the slot expects: feedthrough as declared in ModelStructure
    outs = [v for v in model.variables if v.causality == "output"]
    inputs = {v.name for v in model.variables if v.causality == "input"}
    through = [o.name for o in outs if model.output_dependencies.get(o.name, None) is None and inputs
               or any(d in inputs for d in (model.output_dependencies.get(o.name) or ()))]
    if slot.feedthrough is False and through:
        undeclared = [o for o in through if model.output_dependencies.get(o, ()) is None]
        notes.append(f"the slot expects outputs without direct feedthrough; {len(through)} output(s) of this "
                     "FMU depend on its inputs" + (" (no dependencies declared: FMI 2.0 then means all "
                                                  "inputs)" if undeclared else ""))
    if slot.feedthrough and outs and not through and inputs:
        notes.append("the slot expects direct feedthrough; this FMU declares none: the loop gets one step "
                     "of lag")
    initial = {}
    for sp in slot.initial:
        exact = [idx.by_name.get(v) for v in sp.variables]
        got = [x for x in exact] if all(x is not None and x.causality == "parameter" for x in exact) else None
        if got is None:
            found = idx.vector("parameter", (sp.name,) + sp.aliases, sp.size)
            got = found[0] if found else None
        if got is not None and all(v.type == "Real" for v in got):
            initial[sp.name] = [v.name for v in got]
    return SlotMatch(slot.name, model.path, model.model_name, ports, endpoints, internal, adapters, linear,
                     unfed, unread, notes, initial)


# --------------------------------------------------------------------------- the report


def report(m: SlotMatch) -> str:
    slot = slots()[m.slot]
    lines = [f"{m.fmu}: model {m.model_name!r} in the {m.slot} slot ({slot.title})"]
    width = max(len(p.port) for p in m.ports)
    for causality, title in (("input", "inputs the slot receives"), ("output", "outputs the slot gives")):
        rows = [p for p in m.ports if p.causality == causality]
        if not rows:
            continue
        lines.append(f"  {title}:")
        for p in rows:
            need = "required" if p.required else "optional"
            what = ", ".join(p.foreign) if p.foreign else ""
            conv = _foreign_convention(p.conventions)
            extra = [f"{k} {v}" for k, v in conv.items()] + p.notes
            lines.append(f"    {p.port:<{width}}  {need}  {p.status:<8} {what}"
                         + (f"  ({'; '.join(extra)})" if extra else ""))
    for inst, params in m.adapters.items():
        lines.append(f"  adapter {inst} (QuadConventions): " + ", ".join(f"{k} = {v!r}" for k, v in params.items()))
    if m.linear:
        lines.append("  on the connections (another frame or order): " + ", ".join(
            (f"{theirs} -> {ours}" if c == "output" else f"{ours} -> {theirs}") + (" x -1" if f < 0 else "")
            + (f" + {o:.6g}" if o else "") for ours, theirs, f, o, c in m.linear))
    if m.unfed:
        lines.append(f"  foreign inputs no port feeds (they keep their start values): {', '.join(m.unfed)}")
    for port, names in m.initial.items():
        lines.append(f"  start value {port}: {', '.join(names)} (a scenario's value is written to them)")
    for n in m.notes:
        lines.append(f"  note: {n}")
    if m.ok:
        via = sum(p.status in ("adapter", "linear") for p in m.ports if p.required)
        lines.append("  verdict: every required port is matched" + (f" ({via} through the adapter or a frame "
                                                                    "change)" if via else ""))
    else:
        lines.append(f"  verdict: required port(s) missing: {', '.join(m.missing)}")
    return "\n".join(lines)


def configure(p: argparse.ArgumentParser) -> None:
    p.add_argument("slot", metavar="SLOT", help="the slot: " + ", ".join(SLOT_NAMES))
    p.add_argument("fmu", metavar="FILE.fmu", type=Path, help="the foreign FMU (FMI 2.0 co-simulation)")
    p.add_argument("--json", action="store_true", help="print the match as JSON (ports, endpoints, the "
                                                       "adapters' parameters, connections)")
    p.add_argument("--write", metavar="FILE", type=Path, default=None,
                   help="write a scenario that extends --scenario with the FMU in the slot, through the "
                        "conventions adapter where needed (not written when a required port is missing)")
    p.add_argument("--scenario", default="lemniscate",
                   help="the scenario (a shipped one's name, or a file) the written one extends, whose FMU "
                        "in SLOT is replaced (default: %(default)s)")
    p.add_argument("--instance", default=None,
                   help="the key of the FMU to replace (default: the scenario's FMU whose slot is SLOT)")


def command(args: argparse.Namespace, scenarios=None) -> int:
    try:
        m = match(args.slot, args.fmu)
    except BadInput as e:
        print(f"quadfmu slot: {e}", file=sys.stderr)
        return EXIT_BAD_INPUT
    print(m.to_json() if args.json else report(m))
    if not m.ok:
        if args.write is not None:
            print(f"  {args.write} not written: a required port is missing")
        return EXIT_MISSING
    if args.write is not None:
        try:
            notes = write_scenario(args, m, scenarios)
        except BadInput as e:
            print(f"quadfmu slot: {e}", file=sys.stderr)
            return EXIT_BAD_INPUT
        for n in notes:
            print(f"  {n}")
    return EXIT_OK


def write_scenario(args: argparse.Namespace, m: SlotMatch, scenarios=None) -> list[str]:
    """``--write``: the scenario that extends ``--scenario`` with the FMU in the slot
    (quadfmu.swap), checked by reading it back before it is kept; the lines to print."""
    from quadfmu import api, swap
    from quadfmu.orchestrator.command import resolve_scenario_path

    out = Path(args.write)
    if out.suffix != ".toml":
        raise BadInput(f"{out}: a scenario file's name ends in .toml")
    base = resolve_scenario_path(args.scenario, scenarios)
    if out.resolve() == Path(base).resolve():
        raise BadInput(f"{out}: the scenario to write is the one it extends")
    try:
        sc = api.load_scenario(Path(base))
        model = read_fmu(args.fmu)
        system = api._resolved(sc.spec)
        ref = api.known_model_name(Path(args.fmu), model.model_name) or swap.fmu_path_for(Path(args.fmu), out)
        plan = swap.plan_swap(sc.spec, system, slots()[m.slot], m, model, ref, args.instance)
    except (api.InputError, swap.SwapError) as e:
        raise BadInput(str(e)) from None
    via = f" through QuadConventions ({', '.join(plan.adapters)})" if plan.adapters else ""
    plan.overlay = {"scenario": {"name": out.stem, "description": (
        f"{sc.description.rstrip('.')}; {model.model_name} in the {m.slot} slot{via}")}, **plan.overlay}
    command = f"quadfmu slot {m.slot} {Path(args.fmu).name} --write {out.name}" + \
        (f" --scenario {sc.name}" if sc.name != "lemniscate" else "") + \
        (f" --instance {args.instance}" if args.instance else "")
    header = [f"{sc.name} with {model.model_name} in the {m.slot} slot{via}, written by `{command}` "
              f"(docs/swapping.md): the scenario it extends, with the FMU '{plan.instance}' replaced, its "
              "connections going to the variables they match, and what reads them reading those."]
    header += [f"- {n}" for n in plan.notes]
    if plan.not_applicable:
        header.append(f"- n/a where the FMU lacks their signals: {', '.join(plan.not_applicable)}")
    text = swap.scenario_toml(plan.overlay, swap.extends_path(Path(base), out), header)
    out.parent.mkdir(parents=True, exist_ok=True)
    partial = out.with_name(out.name + ".partial.toml")
    partial.write_text(text, encoding="utf-8")
    try:                                     # read back and checked as a run checks it
        api._check_variables(api.load_scenario(partial).spec)
    except (api.InputError, api.ScenarioError) as e:
        partial.unlink()
        raise BadInput(f"{out}: the written scenario does not read back: {e}") from None
    partial.replace(out)
    return [f"wrote {out}: {sc.name} with {model.model_name} in the {m.slot} slot ('{plan.instance}')"
            + (f", {len(plan.adapters)} adapter(s)" if plan.adapters else "")
            + (f"; n/a: {', '.join(plan.not_applicable)}" if plan.not_applicable else "")]
