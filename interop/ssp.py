"""SSP 1.0 export of a scenario's system, and the ``quadfmu export-ssp`` subcommand.

    quadfmu export-ssp SCENARIO --out X.ssp [--variant NAME] [--fmu-dir DIR]
                       [--system-connectors] [--string-bindings] [--built-fmus]

The archive holds ``SystemStructure.ssd`` and the FMUs under ``resources/``, in a form
that libcosim, Ecos, the FMU Container of fmu-manipulation-toolbox, OMSimulator and
fmpy's SSP runner all read (docs/interop.md has the table of who reads what):

* identifier names: the model and the system are named by the scenario's name with
  every character other than a letter, digit or ``_`` replaced by ``_`` (OMSimulator
  refuses other names); a component is named by its scenario key, which must be an
  identifier;
* one ``ssd:Component`` per FMU instance (``source = resources/<file>.fmu``), listed in
  the stepping order the scenario implies (Gauss-Seidel: its order; Jacobi, and a loop
  exchanged at communication points: units without direct feedthrough first, those whose
  initial outputs follow their inputs (a controller that computes ahead) after the others,
  then the units with feedthrough in feedthrough order, an order that also initializes them
  consistently), with an ``ssd:Connector`` for each of its inputs,
  outputs and parameters typed by the model description (``ssc:Real``, ``ssc:Integer``,
  ``ssc:Boolean``; ``ssc:String`` only with ``string_bindings``);
* every scenario parameter in two forms: as the start value of a configured copy of the
  FMU (its ``modelDescription.xml`` start values rewritten and the same values in
  ``resources/quadfmu-start.json``, which the quadfmu FMUs apply when they are
  instantiated; two copies of one pythonfmu FMU with a GUID each, as libcosim unpacks one
  FMU per GUID), which every runner reads, even one that skips parameter bindings
  (the toolbox's SSP reader) or drops String ones (OMSimulator); and, for Real, Integer
  and Boolean parameters, as an inline parameter binding (``ssd:ParameterValues`` with
  an ``ssv:ParameterSet`` named :data:`PARAMETER_SET`; with ``string_bindings`` the
  String ones too, and the FMUs are then the built ones when ``configured_fmus`` is
  off);
* one ``ssd:Connection`` per scalar connection of the scenario (Real, Integer and
  Boolean signals alike), with an ``ssc:LinearTransformation`` (``factor``, ``offset``)
  where the scenario gives the connection a factor and an offset;
* the start values of the algorithm the archive is written for (an FMU's
  ``algorithms.<algorithm>`` start values: the Jacobi ones for Jacobi engines);
* OMSimulator's vendor annotation on the system (``ssc:Annotation type=
  "org.openmodelica"`` / ``oms:Annotations`` / ``oms:SimulationInformation`` /
  ``oms:FixedStepMaster description="oms-ma" stepSize=...``), without which it does not
  know the system is a co-simulation one;
* only with ``system_connectors``: system connectors, an input ``<fmu>.<variable>`` for
  every variable a scenario event sets and an output for every recorded output, each
  connected to its component (libcosim 0.0.6 and Ecos 0.7.2 refuse an archive with
  them);
* ``ssd:DefaultExperiment`` with the start and stop time. SSP 1.0 has no step size
  and no timed events; they are kept in annotations of the default experiment that
  other tools may ignore: ``com.opensimulationplatform`` (``osp:FixedStepAlgorithm
  baseStepSize``, read by libcosim) and :data:`ANNOTATION_TYPE` (the step size, the
  scenario's algorithm and its ``[[events]]``, read by :func:`read_experiment`; no other
  runner applies those events: a flight that needs a sequence carries it in a
  sequencer FMU).

The SSD is valid against the SSP 1.0 schemas (fmpy ships them).
"""
from __future__ import annotations

import argparse
import io
import json
import math
import re
import zipfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any
from xml.etree import ElementTree as ET

__all__ = ["export_ssp", "read_experiment", "SspExperiment", "configure", "command", "PARAMETER_SET",
           "ANNOTATION_TYPE", "OMS_ANNOTATION_TYPE", "START_FILE", "NS", "identifier"]

NS = {
    "ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
    "ssc": "http://ssp-standard.org/SSP1/SystemStructureCommon",
    "ssv": "http://ssp-standard.org/SSP1/SystemStructureParameterValues",
    "osp": "http://opensimulationplatform.com/SSP/OSPAnnotations",
    "qf": "urn:quadfmu:ssp:scenario:1",
    # OMSimulator reads its annotations by their literal prefix (pugixml): keep "oms"
    "oms": "https://raw.githubusercontent.com/OpenModelica/OMSimulator/master/schema/oms.xsd",
}
PARAMETER_SET = "initialValues"
ANNOTATION_TYPE = "org.quadfmu.scenario"
OMS_ANNOTATION_TYPE = "org.openmodelica"
#: the start values of a configured FMU copy, under its resources/; the same name as
#: quadfmu.fmus.slave.START_FILE, which the FMUs read (tests/test_ssp.py checks it)
START_FILE = "quadfmu-start.json"
_IDENT = re.compile(r"[A-Za-z_][A-Za-z0-9_]*\Z")
_KINDS = {"input": "input", "output": "output", "parameter": "parameter",
          "calculatedParameter": "calculatedParameter"}

for _prefix, _uri in NS.items():
    ET.register_namespace(_prefix, _uri)


def _q(prefix: str, tag: str) -> str:
    return f"{{{NS[prefix]}}}{tag}"


def identifier(name: str) -> str:
    """``name`` as an identifier: every character other than a letter, digit or ``_``
    becomes ``_`` (and a leading digit gets a ``_`` before it)."""
    out = re.sub(r"[^A-Za-z0-9_]", "_", name)
    return out if _IDENT.match(out) else "_" + out


def is_identifier(name: str) -> bool:
    return bool(_IDENT.match(name))


def _xs_double(x: float) -> str:
    x = float(x)
    if math.isnan(x):
        return "NaN"
    if math.isinf(x):
        return "INF" if x > 0 else "-INF"
    return repr(x)


def _xs_value(type_: str, value: Any) -> str:
    if type_ == "Real":
        return _xs_double(value)
    if type_ == "Boolean":
        return "true" if value else "false"
    if type_ in ("Integer", "Enumeration"):
        return str(int(value))
    return str(value)


def _unique_file_names(paths: dict[str, Path], configured: set[str] = frozenset()) -> dict[str, str]:
    """FMU instance -> file name under resources/: one file per distinct FMU, and one per
    instance in ``configured`` (its own copy, ``<model>_<instance>.fmu``)."""
    by_path: dict[Path, str] = {}
    used: set[str] = set()
    out: dict[str, str] = {}

    def fresh(stem: str) -> str:
        n, cand = 1, f"{stem}.fmu"
        while cand in used:
            n += 1
            cand = f"{stem}_{n}.fmu"
        used.add(cand)
        return cand

    for name, p in paths.items():
        rp = Path(p).resolve()
        if name in configured:
            out[name] = fresh(f"{rp.stem}_{name}")
            continue
        if rp not in by_path:
            by_path[rp] = fresh(rp.stem)
        out[name] = by_path[rp]
    return out


def _start_text(type_: str, value: Any) -> str:
    """A start value as a model description writes it."""
    if type_ == "Real":
        return repr(float(value))
    if type_ == "Boolean":
        return "true" if value else "false"
    if type_ in ("Integer", "Enumeration"):
        return str(int(value))
    return str(value)


def configured_fmu(fmu: bytes | Path, values: list[tuple[Any, Any]], instance: str | None = None) -> bytes:
    """A copy of an FMU (bytes or path) whose parameters ``values`` ((variable, value))
    start from those values: rewritten as the start values of its modelDescription.xml,
    and written as JSON to ``resources/START_FILE``, which the quadfmu FMUs apply when
    they are instantiated. With ``instance``, the copy gets a GUID of its own (derived from
    the FMU's and the instance name), so that an engine that unpacks an FMU once per GUID
    (libcosim) does not give two copies of one model each other's start values; only a
    pythonfmu FMU's (its binary does not compare the GUID it is given with its own, as a
    binary may). Every other file is copied unchanged."""
    data = fmu if isinstance(fmu, bytes) else Path(fmu).read_bytes()
    starts = {var.name: (var.type, value) for var, value in values}
    out = io.BytesIO()
    with zipfile.ZipFile(io.BytesIO(data)) as zin, zipfile.ZipFile(out, "w", zipfile.ZIP_DEFLATED) as zout:
        if not any(n.startswith("resources/pythonfmu/") for n in zin.namelist()):
            instance = None
        for item in zin.infolist():
            if item.filename == f"resources/{START_FILE}":
                continue
            body = zin.read(item.filename)
            if item.filename == "modelDescription.xml":
                md = ET.fromstring(body)
                found = set()
                for sv in md.iter("ScalarVariable"):
                    name = sv.get("name")
                    if name in starts:
                        type_, value = starts[name]
                        typed = sv.find(type_)
                        if typed is None:
                            raise ValueError(f"{name}: not a {type_} variable of the FMU")
                        typed.set("start", _start_text(type_, value))
                        found.add(name)
                missing = sorted(set(starts) - found)
                if missing:
                    raise ValueError(f"the FMU has no variables {missing}")
                if instance is not None and md.get("guid"):
                    md.set("guid", _instance_guid(md.get("guid"), instance))
                body = ET.tostring(md, encoding="UTF-8", xml_declaration=True)
            zout.writestr(item, body)
        payload = {name: (float(v) if t == "Real" else int(v) if t == "Integer" else
                          bool(v) if t == "Boolean" else str(v)) for name, (t, v) in starts.items()}
        zout.writestr(f"resources/{START_FILE}", json.dumps(payload, indent=1, sort_keys=True))
    return out.getvalue()


def _instance_guid(guid: str, instance: str) -> str:
    """A GUID for an instance's copy of an FMU: a name-based UUID of the FMU's GUID and the
    instance name, in the FMU's notation (braces kept)."""
    import uuid
    braced = guid.startswith("{") and guid.endswith("}")
    new = str(uuid.uuid5(uuid.NAMESPACE_OID, f"{guid}/{instance}"))
    return "{" + new + "}" if braced else new


def system_connectors(system) -> tuple[list[tuple[str, str, Any]], list[tuple[str, Any]]]:
    """The system's inputs, ((fmu, kind, variable) for every variable an event sets; kind
    is the variable's causality), and outputs ((fmu, variable) for every recorded output)."""
    inputs: list[tuple[str, str, Any]] = []
    seen = set()
    for _, _, sets in system.events:
        for fmu, var, _ in sets:
            if (fmu, var.name) not in seen:
                seen.add((fmu, var.name))
                inputs.append((fmu, var.causality, var))
    outputs = [(fmu, v) for fmu in system.fmus for v in system.record_vars[fmu]
               if v.causality == "output"]
    return inputs, outputs


def component_order(system, plan) -> list[str]:
    """The components in the stepping order the scenario implies (see the module docstring)."""
    if plan.algorithm == "gauss-seidel" and plan.held is None:
        return list(plan.order)
    infos = system.infos
    feedthrough = {n for n in system.fmus if any(infos[n].has_feedthrough(o) for o in infos[n].outputs)}
    # units whose initial outputs follow their inputs (a controller that computes ahead) after
    # the sources and states they read, so that a runner that initializes in this order hands
    # them those values
    ahead = {n for n in system.fmus if n not in feedthrough and infos[n].initial_follows_inputs()}
    return [n for n in system.fmus if n not in feedthrough and n not in ahead] + \
        [n for n in system.fmus if n in ahead] + [n for n in plan.init_order if n in feedthrough]


def build_ssd(system, refs: dict[str, tuple[Any, Any]], files: dict[str, str],
              order: list[str] | None = None, with_system_connectors: bool = False,
              algorithm: str | None = None, string_bindings: bool = False) -> ET.Element:
    """The SystemStructureDescription element of a resolved system (see the module
    docstring); String connectors and bindings only with ``string_bindings``."""
    sc = system.scenario
    for name in system.fmus:
        if not is_identifier(name):
            raise ValueError(f"{sc.file}: fmus.{name}: an SSP component needs an identifier name "
                             f"(letters, digits, _), as OMSimulator requires")
    kept = ("Real", "Integer", "Boolean", "String") if string_bindings else ("Real", "Integer", "Boolean")
    root = ET.Element(_q("ssd", "SystemStructureDescription"),
                      {"version": "1.0", "name": identifier(sc.name)})
    sys_el = ET.SubElement(root, _q("ssd", "System"), {"name": identifier(sc.name)})
    if sc.description:
        sys_el.set("description", sc.description)
    sys_inputs, sys_outputs = system_connectors(system) if with_system_connectors else ([], [])
    sys_inputs = [x for x in sys_inputs if x[2].type in kept]
    if sys_inputs or sys_outputs:
        conns = ET.SubElement(sys_el, _q("ssd", "Connectors"))
        for fmu, kind, var in sys_inputs:
            c = ET.SubElement(conns, _q("ssd", "Connector"), {"name": f"{fmu}.{var.name}", "kind": kind})
            if var.description:
                c.set("description", var.description)
            ET.SubElement(c, _q("ssc", var.type))
        for fmu, var in sys_outputs:
            c = ET.SubElement(conns, _q("ssd", "Connector"), {"name": f"{fmu}.{var.name}", "kind": "output"})
            if var.description:
                c.set("description", var.description)
            ET.SubElement(c, _q("ssc", var.type))
    elements = ET.SubElement(sys_el, _q("ssd", "Elements"))
    for name in order or list(system.fmus):
        info = refs[name][1]
        comp = ET.SubElement(elements, _q("ssd", "Component"), {
            "name": name, "type": "application/x-fmu-sharedlibrary",
            "source": f"resources/{files[name]}", "implementation": "CoSimulation"})
        conns = ET.SubElement(comp, _q("ssd", "Connectors"))
        for v in sorted(info.variables.values(), key=lambda v: v.index):
            kind = _KINDS.get(v.causality)
            if kind is None or v.type not in kept:
                continue
            c = ET.SubElement(conns, _q("ssd", "Connector"), {"name": v.name, "kind": kind})
            if v.description:
                c.set("description", v.description)
            ET.SubElement(c, _q("ssc", v.type))
        params = [(var, value) for var, value in system.parameters.get(name) or [] if var.type in kept]
        if params:
            bindings = ET.SubElement(comp, _q("ssd", "ParameterBindings"))
            binding = ET.SubElement(bindings, _q("ssd", "ParameterBinding"))
            values = ET.SubElement(binding, _q("ssd", "ParameterValues"))
            pset = ET.SubElement(values, _q("ssv", "ParameterSet"),
                                 {"version": "1.0", "name": PARAMETER_SET})
            plist = ET.SubElement(pset, _q("ssv", "Parameters"))
            for var, value in params:
                p = ET.SubElement(plist, _q("ssv", "Parameter"), {"name": var.name})
                ET.SubElement(p, _q("ssv", var.type), {"value": _xs_value(var.type, value)})
    if system.links or sys_inputs or sys_outputs:
        connections = ET.SubElement(sys_el, _q("ssd", "Connections"))
        for link in system.links:
            c = ET.SubElement(connections, _q("ssd", "Connection"), {
                "startElement": link.src_fmu, "startConnector": link.src.name,
                "endElement": link.dst_fmu, "endConnector": link.dst.name})
            if link.converts:            # target = factor * source + offset
                ET.SubElement(c, _q("ssc", "LinearTransformation"),
                              {"factor": _xs_double(link.factor), "offset": _xs_double(link.offset)})
        for fmu, _, var in sys_inputs:      # from a system connector: no startElement
            ET.SubElement(connections, _q("ssd", "Connection"), {
                "startConnector": f"{fmu}.{var.name}", "endElement": fmu, "endConnector": var.name})
        for fmu, var in sys_outputs:        # to a system connector: no endElement
            ET.SubElement(connections, _q("ssd", "Connection"), {
                "startElement": fmu, "startConnector": var.name, "endConnector": f"{fmu}.{var.name}"})
    # OMSimulator: a co-simulation ("weakly coupled") system with its fixed-step master
    sys_notes = ET.SubElement(sys_el, _q("ssd", "Annotations"))
    oms = ET.SubElement(sys_notes, _q("ssc", "Annotation"), {"type": OMS_ANNOTATION_TYPE})
    info_el = ET.SubElement(ET.SubElement(oms, _q("oms", "Annotations")), _q("oms", "SimulationInformation"))
    ET.SubElement(info_el, _q("oms", "FixedStepMaster"), {"description": "oms-ma",
                                                          "stepSize": _xs_double(sc.step_size)})
    exp = ET.SubElement(root, _q("ssd", "DefaultExperiment"),
                        {"startTime": _xs_double(sc.start_time),
                         "stopTime": _xs_double(sc.start_time + sc.n_steps * sc.step_size)})
    notes = ET.SubElement(exp, _q("ssd", "Annotations"))
    osp = ET.SubElement(notes, _q("ssc", "Annotation"), {"type": "com.opensimulationplatform"})
    alg = ET.SubElement(osp, _q("osp", "Algorithm"))
    ET.SubElement(alg, _q("osp", "FixedStepAlgorithm"), {"baseStepSize": _xs_double(sc.step_size)})
    ours = ET.SubElement(notes, _q("ssc", "Annotation"), {"type": ANNOTATION_TYPE})
    scen = ET.SubElement(ours, _q("qf", "Scenario"), {
        "name": sc.name, "stepSize": _xs_double(sc.step_size), "algorithm": algorithm or sc.algorithm,
        "steps": str(sc.n_steps)})
    for index, t, sets in system.events:
        ev = ET.SubElement(scen, _q("qf", "Event"), {"time": _xs_double(t)})
        for fmu, var, value in sets:
            ET.SubElement(ev, _q("qf", "Set"), {"element": fmu, "connector": var.name,
                                                "type": var.type, "value": _xs_value(var.type, value)})
    return root


def export_ssp(scenario, out, resolver=None, variant: str | None = None,
               system_connectors: bool = False, algorithm: str | None = None,
               string_bindings: bool = False, configured_fmus: bool = True,
               n_steps: int | None = None) -> Path:
    """Write the scenario's system (with a variant's changes, if named) as an SSP 1.0 archive.

    ``system_connectors=True`` adds the system's own connectors and their connections
    (libcosim 0.0.6 and Ecos 0.7.2 refuse a connection without a start or end element).
    ``algorithm`` overrides the scenario's (it decides the order of the components and is
    written in the annotation). ``string_bindings`` writes String connectors and
    parameter bindings too (OMSimulator drops them). ``configured_fmus=False`` packs the
    built FMUs as they are, the scenario's parameters only in the bindings (then a runner
    that skips bindings, or String ones, runs the FMUs' defaults). ``n_steps`` shortens
    the default experiment to that many steps."""
    import dataclasses

    from quadfmu.orchestrator import ScenarioSpec, read_scenario, prepare_system

    sc = scenario if isinstance(scenario, ScenarioSpec) else read_scenario(scenario)
    if n_steps is not None:
        if not 0 < int(n_steps) <= sc.n_steps:
            raise ValueError(f"n_steps must be in 1 .. {sc.n_steps}, got {n_steps}")
        sc = dataclasses.replace(sc, stop_time=sc.start_time + int(n_steps) * sc.step_size)
    refs, system, plan = prepare_system(sc, resolver, variant=variant, algorithm=algorithm)
    paths = {name: Path(refs[name][0]) for name in system.fmus}
    configured = {name for name in system.fmus if system.parameters.get(name)} if configured_fmus else set()
    if not configured_fmus and not string_bindings:
        dropped = [f"{name}.{v.name}" for name in system.fmus for v, _ in system.parameters.get(name) or []
                   if v.type == "String"]
        if dropped:
            raise ValueError(f"{sc.file}: the String parameters {', '.join(dropped)} would be lost: "
                             f"keep the configured FMUs or write String bindings")
    files = _unique_file_names(paths, configured)
    # copies of one FMU with different start values: each its own GUID (see configured_fmu)
    sources: dict[Path, list[str]] = {}
    for name in configured:
        sources.setdefault(paths[name].resolve(), []).append(name)
    shared = {name for names in sources.values() if len(names) > 1 for name in names}
    root = build_ssd(system, refs, files, component_order(system, plan), system_connectors,
                     plan.algorithm, string_bindings)
    ET.indent(root, space="  ")
    xml = ET.tostring(root, encoding="UTF-8", xml_declaration=True)
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_name(out.name + ".partial")
    with zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as zf:
        zf.writestr("SystemStructure.ssd", xml)
        written = set()
        for name, fname in files.items():
            if fname in written:
                continue
            written.add(fname)
            if name in configured:
                zf.writestr(f"resources/{fname}", configured_fmu(paths[name], system.parameters[name],
                                                                 name if name in shared else None))
            else:
                zf.write(paths[name], f"resources/{fname}")
    tmp.replace(out)
    return out


# --------------------------------------------------------------------------- reading back


@dataclass
class SspComponent:
    name: str
    source: str
    connectors: dict[str, tuple[str, str]] = field(default_factory=dict)   # name -> (kind, type)
    parameters: dict[str, tuple[str, str]] = field(default_factory=dict)   # name -> (type, text)


@dataclass
class SspExperiment:
    """What an SSP runner needs beyond the system: time grid and timed events."""
    name: str
    start_time: float
    stop_time: float | None
    step_size: float | None
    n_steps: int | None
    algorithm: str | None
    events: list[tuple[float, list[tuple[str, str, str, Any]]]]   # (time, [(element, connector, type, value)])
    components: dict[str, SspComponent]            # in the order of the SSD
    connections: list[tuple[str, str, str, str]]   # between components
    # (factor, offset) of each connection's ssc:LinearTransformation, (1.0, 0.0) without one
    transformations: list[tuple[float, float]] = field(default_factory=list)
    # system connectors: name -> (kind, type), and their connections to components:
    # (system connector, element, connector)
    system_connectors: dict[str, tuple[str, str]] = field(default_factory=dict)
    system_inputs: list[tuple[str, str, str]] = field(default_factory=list)
    system_outputs: list[tuple[str, str, str]] = field(default_factory=list)


def _parse_value(type_: str, text: str) -> Any:
    if type_ == "Real":
        return float({"INF": "inf", "-INF": "-inf", "NaN": "nan"}.get(text, text))
    if type_ in ("Integer", "Enumeration"):
        return int(text)
    if type_ == "Boolean":
        return text.strip() in ("true", "1")
    return text


def _ssd_bytes(path) -> bytes:
    """SystemStructure.ssd of an .ssp archive or of an unpacked folder."""
    path = Path(path)
    if path.is_dir():
        return (path / "SystemStructure.ssd").read_bytes()
    with zipfile.ZipFile(path) as zf:
        return zf.read("SystemStructure.ssd")


def read_experiment(path) -> SspExperiment:
    """Read the SSD of an .ssp archive (or folder): components, connections, defaults."""
    data = _ssd_bytes(path)
    root = ET.fromstring(data)
    sys_el = root.find("ssd:System", NS)
    comps: dict[str, SspComponent] = {}
    for c in sys_el.findall("ssd:Elements/ssd:Component", NS):
        comp = SspComponent(name=c.get("name"), source=c.get("source"))
        for con in c.findall("ssd:Connectors/ssd:Connector", NS):
            type_ = next((ch.tag.split("}")[1] for ch in con if ch.tag.startswith(f"{{{NS['ssc']}}}")), "")
            comp.connectors[con.get("name")] = (con.get("kind"), type_)
        for p in c.findall("ssd:ParameterBindings/ssd:ParameterBinding/ssd:ParameterValues/"
                           "ssv:ParameterSet/ssv:Parameters/ssv:Parameter", NS):
            ch = next(iter(p))
            comp.parameters[p.get("name")] = (ch.tag.split("}")[1], ch.get("value"))
        comps[comp.name] = comp
    sys_connectors = {}
    for con in sys_el.findall("ssd:Connectors/ssd:Connector", NS):
        type_ = next((ch.tag.split("}")[1] for ch in con if ch.tag.startswith(f"{{{NS['ssc']}}}")), "")
        sys_connectors[con.get("name")] = (con.get("kind"), type_)
    conns, transforms, sys_in, sys_out = [], [], [], []
    for c in sys_el.findall("ssd:Connections/ssd:Connection", NS):
        a, ac, b, bc = c.get("startElement"), c.get("startConnector"), c.get("endElement"), c.get("endConnector")
        if a is None:
            sys_in.append((ac, b, bc))
        elif b is None:
            sys_out.append((bc, a, ac))
        else:
            conns.append((a, ac, b, bc))
            lt = c.find("ssc:LinearTransformation", NS)
            transforms.append((1.0, 0.0) if lt is None else
                              (_parse_value("Real", lt.get("factor", "1.0")), _parse_value("Real", lt.get("offset", "0.0"))))
    exp = root.find("ssd:DefaultExperiment", NS)
    start = float(exp.get("startTime", "0")) if exp is not None else 0.0
    stop = float(exp.get("stopTime")) if exp is not None and exp.get("stopTime") else None
    step = n_steps = algorithm = None
    name = root.get("name", "")
    events: list = []
    if exp is not None:
        for a in exp.findall("ssd:Annotations/ssc:Annotation", NS):
            if a.get("type") == "com.opensimulationplatform" and step is None:
                fs = a.find("osp:Algorithm/osp:FixedStepAlgorithm", NS)
                if fs is not None:
                    step = float(fs.get("baseStepSize"))
            elif a.get("type") == ANNOTATION_TYPE:
                s = a.find("qf:Scenario", NS)
                if s is None:
                    continue
                step = float(s.get("stepSize")) if s.get("stepSize") else step
                n_steps = int(s.get("steps")) if s.get("steps") else None
                algorithm = s.get("algorithm")
                for ev in s.findall("qf:Event", NS):
                    sets = [(x.get("element"), x.get("connector"), x.get("type"),
                             _parse_value(x.get("type"), x.get("value"))) for x in ev.findall("qf:Set", NS)]
                    events.append((float(ev.get("time")), sets))
    if n_steps is None and step and stop is not None:
        n_steps = int(round((stop - start) / step))
    return SspExperiment(name=name, start_time=start, stop_time=stop, step_size=step, n_steps=n_steps,
                         algorithm=algorithm, events=events, components=comps, connections=conns,
                         transformations=transforms, system_connectors=sys_connectors, system_inputs=sys_in,
                         system_outputs=sys_out)


def validate_ssd(path) -> list[str]:
    """Problems of the archive's SSD against the SSP 1.0 schemas shipped with fmpy."""
    from lxml import etree
    import fmpy.ssp

    schema_dir = Path(fmpy.ssp.__file__).parent / "schema"
    schema = etree.XMLSchema(etree.parse(str(schema_dir / "SystemStructureDescription.xsd")))
    data = _ssd_bytes(path)
    doc = etree.fromstring(data)
    if schema.validate(doc):
        return []
    return [f"line {e.line}: {e.message}" for e in schema.error_log]


# --------------------------------------------------------------------------- CLI


def configure(p: argparse.ArgumentParser) -> None:
    p.add_argument("scenario", help="scenario file (or the name of a listed scenario)")
    p.add_argument("--out", type=Path, required=True, help="the .ssp archive to write")
    p.add_argument("--variant", default=None, help="export this variant's system")
    p.add_argument("--fmu-dir", type=Path, default=None,
                   help="take FMUs by model name from DIR/<name>.fmu instead of building them")
    p.add_argument("--algorithm", choices=("gauss-seidel", "jacobi"), default=None,
                   help="the algorithm the component order and the annotation are written for "
                        "(default: the scenario's; libcosim and Ecos have Jacobi only)")
    p.add_argument("--step-size", type=float, default=None,
                   help="write the system at this step instead of the scenario's (e.g. 0.005 for "
                        "Jacobi coupling, unstable at the paper's 100 Hz)")
    p.add_argument("--system-connectors", action="store_true",
                   help="add the system's inputs (the event variables) and outputs (the recorded "
                        "signals); libcosim and Ecos refuse an archive with them")
    p.add_argument("--no-system-connectors", action="store_true", help=argparse.SUPPRESS)   # the default
    p.add_argument("--string-bindings", action="store_true",
                   help="also write String connectors and parameter bindings (OMSimulator drops them)")
    p.add_argument("--built-fmus", action="store_true",
                   help="pack the built FMUs unchanged, the parameters only as bindings (a runner "
                        "that skips bindings then runs the FMUs' defaults); needs --string-bindings "
                        "when the scenario sets a String parameter")
    p.add_argument("--standalone", action="store_true",
                   help="the archive's FMUs carry their own Python runtime (quadfmu build --standalone)")


def command(args: argparse.Namespace, fmus, scenarios=None) -> int:
    """``export-ssp``: ``fmus()`` gives the model name -> .fmu path of the application."""
    from quadfmu.orchestrator import read_scenario
    from quadfmu.orchestrator.command import UsageError, model_resolver, resolve_scenario_path

    sc = read_scenario(resolve_scenario_path(args.scenario, scenarios))
    if args.variant is not None and args.variant not in sc.variants:
        raise UsageError(f"{sc.file}: unknown variant {args.variant!r}")
    if args.system_connectors and args.no_system_connectors:
        raise UsageError("--system-connectors and --no-system-connectors contradict each other")
    resolver = model_resolver(args, fmus, dict)
    if args.out.suffix.lower() != ".ssp":
        raise UsageError(f"{args.out}: the archive name must end in .ssp")
    if args.step_size is not None:
        if not (math.isfinite(args.step_size) and args.step_size > 0):
            raise UsageError(f"--step-size: must be a positive number, got {args.step_size}")
        import dataclasses
        n = int(round((sc.stop_time - sc.start_time) / args.step_size))
        sc = dataclasses.replace(sc, step_size=args.step_size, stop_time=sc.start_time + n * args.step_size)
    try:
        out = export_ssp(sc, args.out, resolver, args.variant, args.system_connectors, args.algorithm,
                         string_bindings=args.string_bindings, configured_fmus=not args.built_fmus)
    except ValueError as e:
        raise UsageError(str(e)) from None
    exp = read_experiment(out)
    n_in = sum(1 for k, _ in exp.system_connectors.values() if k != "output")
    print(f"{out}: {len(exp.components)} components, {len(exp.connections)} connections, "
          f"{n_in} system inputs, {len(exp.system_connectors) - n_in} system outputs, "
          f"{sum(len(c.parameters) for c in exp.components.values())} parameter bindings, "
          f"t = {exp.start_time:g} .. {exp.stop_time:g} s, step {exp.step_size:g} s")
    if exp.events:
        print(f"# {sc.file}: {len(exp.events)} [[events]] kept only in the {ANNOTATION_TYPE} "
              f"annotation: no other runner applies them (a sequencer FMU carries a flight's sequence)")
    return 0
