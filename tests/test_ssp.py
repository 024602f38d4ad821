"""SSP 1.0 export: the archive is schema-valid, describes the scenario's system in a form
each runner reads (libcosim, Ecos, the FMU Container, OMSimulator, fmpy), and libcosim and
Ecos run it directly with the results of our orchestrator (Jacobi)."""
from __future__ import annotations

import hashlib
import zipfile
from pathlib import Path

import numpy as np
import pytest

from quadfmu import cli
from quadfmu.interop import masters, ssp
from quadfmu.orchestrator import read_scenario, prepare_system, run_scenario

from tests import engines

pytestmark = pytest.mark.interop

ROOT = Path(__file__).resolve().parents[1]
LEMNISCATE = ROOT / "scenarios" / "lemniscate.toml"   # QuadController: every engine flies it at 100 Hz
TOL = 1e-9


def _export(tmp_path_factory, *options):
    out = tmp_path_factory.mktemp("ssp") / "lemniscate.ssp"
    args = cli.build_parser().parse_args(["export-ssp", str(LEMNISCATE), "--out", str(out), *options])
    assert args._handler(args) == 0
    return out


@pytest.fixture(scope="module")
def archive(quad_fmus, tmp_path_factory):
    """The default archive: no system connectors (libcosim and Ecos refuse connections to
    them), the parameters in configured FMU copies and, but for Strings, in bindings."""
    return _export(tmp_path_factory)


@pytest.fixture(scope="module")
def connected_archive(quad_fmus, tmp_path_factory):
    return _export(tmp_path_factory, "--system-connectors", "--string-bindings")


@pytest.fixture(scope="module")
def system(quad_fmus):
    _, system, _ = prepare_system(read_scenario(LEMNISCATE), quad_fmus, algorithm="jacobi")
    return system


@pytest.mark.parametrize("which", ["archive", "connected_archive"])
def test_ssd_is_valid_ssp_1_0(which, request):
    archive = request.getfixturevalue(which)
    assert ssp.validate_ssd(archive) == []
    from fmpy.ssp.ssd import read_ssd     # an independent reader, validating against the schema
    doc = read_ssd(str(archive), validate=True)
    assert doc.version == "1.0"


def test_schema_check_can_fail(archive, tmp_path):
    bad = tmp_path / "bad.ssp"
    with zipfile.ZipFile(archive) as zin, zipfile.ZipFile(bad, "w") as zout:
        for item in zin.infolist():
            data = zin.read(item.filename)
            if item.filename == "SystemStructure.ssd":
                data = data.replace(b'kind="input"', b'kind="sideways"', 1)
            zout.writestr(item, data)
    assert ssp.validate_ssd(bad)


def _md_variables(fmu: bytes) -> dict:
    """name -> (causality, type, start text) from an FMU's modelDescription.xml (read here
    with the standard library, independently of the exporter)."""
    import io
    from xml.etree import ElementTree as ET
    with zipfile.ZipFile(io.BytesIO(fmu)) as z:
        md = ET.fromstring(z.read("modelDescription.xml"))
    out = {}
    for sv in md.iter("ScalarVariable"):
        typed = next(iter(sv))
        out[sv.get("name")] = (sv.get("causality", "local"), typed.tag, typed.get("start"))
    return out


def test_archive_holds_the_system(archive, system, quad_fmus, tmp_path):
    from fmpy.ssp.ssd import read_ssd
    from fmpy.validation import validate_fmu

    doc = read_ssd(str(archive), validate=False)
    comps = {c.name: c for c in doc.system.elements}
    typed = ssp.read_experiment(archive).components
    assert set(comps) == set(system.fmus)
    with zipfile.ZipFile(archive) as zf:
        names = set(zf.namelist())
        for name, comp in comps.items():
            assert comp.source in names, comp.source
            assert comp.source.startswith("resources/")
            built = Path(quad_fmus[system.fmus[name].fmu]).read_bytes()
            packed = zf.read(comp.source)
            # the packed FMU is the built one, file for file, but for its start values
            with zipfile.ZipFile(Path(quad_fmus[system.fmus[name].fmu])) as zb, \
                    zipfile.ZipFile(__import__("io").BytesIO(packed)) as zp:
                extra = set(zp.namelist()) - set(zb.namelist())
                assert extra <= {f"resources/{ssp.START_FILE}"}
                for item in zb.namelist():
                    if item != "modelDescription.xml":
                        assert zp.read(item) == zb.read(item), item
            # and a valid FMU (fmpy's validation: schema, start values, model structure)
            (tmp_path / f"{name}.fmu").write_bytes(packed)
            assert validate_fmu(str(tmp_path / f"{name}.fmu")) == [], name
            want_md, got_md = _md_variables(built), _md_variables(packed)
            assert set(want_md) == set(got_md)
            # connectors: every input, output and parameter with its type, but String ones
            want = {v: (c, t) for v, (c, t, _) in want_md.items()
                    if c in ("input", "output", "parameter") and t != "String"}
            assert {c.name: c.kind for c in comp.connectors} == {k: v[0] for k, v in want.items()}
            assert typed[name].connectors == want
    # connections between components: the scenario's, one per scalar link
    inner = [c for c in doc.system.connections if c.startElement and c.endElement]
    got = {(c.startElement, c.startConnector, c.endElement, c.endConnector) for c in inner}
    want = {(l.src_fmu, l.src.name, l.dst_fmu, l.dst.name) for l in system.links}
    assert got == want and len(inner) == len(system.links)
    # components in the order a runner that initializes them in that order needs: the units
    # whose initial outputs follow no input (states, sources) first, then the controller that
    # computes ahead, whose initial outputs follow its inputs, then units with feedthrough
    listed = [c.name for c in doc.system.elements]
    fed = [n for n in listed if any(system.infos[n].has_feedthrough(o) for o in system.infos[n].outputs)]
    assert listed[len(listed) - len(fed):] == fed
    assert listed.index("controller") > max(listed.index("plant"), listed.index("reference"),
                                            listed.index("sequencer"))


def test_archive_declares_system_inputs_and_outputs(connected_archive, system):
    """With --system-connectors, a tool that exposes only what the SSD declares can drive
    every event input and observe every recorded output: each is a system connector
    connected to its component."""
    from fmpy.ssp.ssd import read_ssd

    archive = connected_archive
    exp = ssp.read_experiment(archive)
    event_vars = {(f, v.name): v for _, _, sets in system.events for f, v, _ in sets}
    recorded = {(f, v.name): v for f in system.fmus for v in system.record_vars[f] if v.causality == "output"}
    assert len(recorded) == len(system.recorded)     # every recorded signal is an output here
    want = {f"{f}.{n}": (v.causality, v.type) for (f, n), v in {**event_vars, **recorded}.items()}
    assert exp.system_connectors == want
    assert sorted(exp.system_inputs) == sorted((f"{f}.{n}", f, n) for f, n in event_vars)
    assert sorted(exp.system_outputs) == sorted((f"{f}.{n}", f, n) for f, n in recorded)
    # and an independent reader sees them on the system
    doc = read_ssd(str(archive), validate=True)
    assert {c.name: c.kind for c in doc.system.connectors} == {k: v[0] for k, v in want.items()}


def test_every_parameter_is_in_a_form_each_runner_reads(archive, connected_archive, system):
    """The scenario's parameters are the start values of the packed FMU copies (read by
    every runner, the toolbox's SSP reader and OMSimulator included) and, but for Strings
    (which OMSimulator drops: "Unknown ParameterBinding-type"), inline bindings (libcosim,
    Ecos, OMSimulator, fmpy)."""
    import json

    exp = ssp.read_experiment(archive)
    sc = system.scenario
    with zipfile.ZipFile(archive) as zf:
        for name in system.fmus:
            want = {v.name: (v.type, value) for v, value in system.parameters[name]}
            got = {p: (t, ssp._parse_value(t, v)) for p, (t, v) in exp.components[name].parameters.items()}
            assert got == {k: v for k, v in want.items() if v[0] != "String"}
            packed = zf.read(exp.components[name].source)
            md = _md_variables(packed)
            for var, (type_, value) in want.items():
                assert md[var][1] == type_
                assert ssp._parse_value(type_, md[var][2]) == value, (name, var)
            with zipfile.ZipFile(__import__("io").BytesIO(packed)) as z:
                assert json.loads(z.read(f"resources/{ssp.START_FILE}")) == {k: v for k, (_, v) in want.items()}
    assert any(v.type == "String" for n in system.fmus for v, _ in system.parameters[n])
    # with --string-bindings the Strings are bound too
    exp2 = ssp.read_experiment(connected_archive)
    for name in system.fmus:
        got = {p: ssp._parse_value(t, v) for p, (t, v) in exp2.components[name].parameters.items()}
        assert got == {v.name: value for v, value in system.parameters[name]}
    assert exp.start_time == sc.start_time
    assert exp.stop_time == pytest.approx(sc.stop_time, abs=1e-12)
    assert exp.step_size == sc.step_size
    assert exp.n_steps == sc.n_steps
    want_events = [(t, [(f, v.name, v.type, value) for f, v, value in sets]) for _, t, sets in system.events]
    assert exp.events == want_events


def test_archive_meets_omsimulators_needs(archive):
    """What OMSimulator 2.1.2 needs (measured; it cannot run here): identifier names for the
    model, the system and the components ("not a valid ident", then abort); its vendor
    annotation on the system, a fixed-step master with the step size ("internal error",
    abort without it); no String connector or binding (dropped); typed connectors."""
    from xml.etree import ElementTree as ET

    with zipfile.ZipFile(archive) as zf:
        text = zf.read("SystemStructure.ssd").decode()
    root = ET.fromstring(text)
    ns = ssp.NS
    ident = __import__("re").compile(r"[A-Za-z_][A-Za-z0-9_]*\Z")
    system_el = root.find("ssd:System", ns)
    names = [root.get("name"), system_el.get("name")] + \
        [c.get("name") for c in system_el.findall("ssd:Elements/ssd:Component", ns)]
    assert all(ident.match(n) for n in names), names
    assert root.get("name") == "lemniscate"
    # OMSimulator matches elements by their literal prefixes (pugixml, not namespace-aware)
    assert 'xmlns:oms="https://raw.githubusercontent.com/OpenModelica/OMSimulator/master/schema/oms.xsd"' in text
    notes = [a for a in system_el.findall("ssd:Annotations/ssc:Annotation", ns)
             if a.get("type") == "org.openmodelica"]
    assert len(notes) == 1
    master = notes[0].find("oms:Annotations/oms:SimulationInformation/oms:FixedStepMaster", ns)
    assert master is not None and master.get("description") == "oms-ma"
    assert float(master.get("stepSize")) == read_scenario(LEMNISCATE).step_size
    assert "<oms:FixedStepMaster" in text
    # no String connector, no String binding; every connector typed
    for con in root.iter(f"{{{ns['ssd']}}}Connector"):
        types = [ch.tag.split("}")[1] for ch in con if ch.tag.startswith(f"{{{ns['ssc']}}}")]
        assert len(types) == 1 and types[0] in ("Real", "Integer", "Boolean"), (con.get("name"), types)
    assert not list(root.iter(f"{{{ns['ssv']}}}String"))
    # the Integer and Boolean signals of the system keep their types
    typed = {t for c in ssp.read_experiment(archive).components.values() for _, t in c.connectors.values()}
    assert {"Real", "Integer", "Boolean"} <= typed


def test_configured_fmu_starts_from_its_start_values(quad_fmus, tmp_path):
    """A packed FMU copy starts from the scenario's values, Strings included, in a host that
    sets nothing (fmpy here): the circle's reference FMU is no longer a lemniscate."""
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave

    from quadfmu.fmus import slave

    assert slave.START_FILE == ssp.START_FILE
    out = ssp.export_ssp(ROOT / "scenarios" / "circle.toml", tmp_path / "circle.ssp", quad_fmus)
    exp = ssp.read_experiment(out)
    src = exp.components["reference"].source
    with zipfile.ZipFile(out) as zf:
        (tmp_path / "ref.fmu").write_bytes(zf.read(src))
    md = read_model_description(str(tmp_path / "ref.fmu"))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=extract(str(tmp_path / "ref.fmu"), str(tmp_path / "x")),
                    modelIdentifier=md.coSimulation.modelIdentifier, instanceName="reference")
    fmu.instantiate()
    try:
        fmu.setupExperiment(startTime=0.0)
        fmu.enterInitializationMode()
        fmu.exitInitializationMode()
        assert fmu.getString([vr["kind"], vr["yaw_mode"]]) == [b"circle", b"heading"]
        assert fmu.getReal([vr["radius"], vr["p0_x"]]) == [1.5, 1.5]
        # the circle starts at p0 = (1.5, 0, -1): the reference output is there
        fmu.doStep(currentCommunicationPoint=0.0, communicationStepSize=0.01)
        assert fmu.getReal([vr["p_d_x"], vr["p_d_z"]]) == pytest.approx([1.5, -1.0], abs=1e-9)
        fmu.terminate()
    finally:
        fmu.freeInstance()


def test_a_bad_start_file_is_refused_at_initialization(quad_fmus, tmp_path, capfd):
    """A start-value file naming a variable the FMU does not have: an fmi2Error message
    naming it, and doStep refused, not a crash."""
    import io
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave

    src = Path(quad_fmus["QuadReference"])
    buf = io.BytesIO()
    with zipfile.ZipFile(src) as zin, zipfile.ZipFile(buf, "w") as zout:
        for item in zin.infolist():
            zout.writestr(item, zin.read(item.filename))
        zout.writestr(f"resources/{ssp.START_FILE}", '{"no_such_parameter": 1}')
    (tmp_path / "bad.fmu").write_bytes(buf.getvalue())
    md = read_model_description(str(tmp_path / "bad.fmu"))
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=extract(str(tmp_path / "bad.fmu"), str(tmp_path / "x")),
                    modelIdentifier=md.coSimulation.modelIdentifier, instanceName="reference")
    fmu.instantiate(loggingOn=True, callbacks=None)
    try:
        fmu.setupExperiment(startTime=0.0)
        fmu.enterInitializationMode()
        fmu.exitInitializationMode()
        with pytest.raises(Exception, match="discard|error"):
            fmu.doStep(currentCommunicationPoint=0.0, communicationStepSize=0.01)
    finally:
        fmu.freeInstance()
    assert "'no_such_parameter' is not a parameter or input" in capfd.readouterr().out


#: the flight up to the end of the convergence after the take-off (keeps the engine runs short)
SHORT_STOP = 9.5


@pytest.fixture(scope="module")
def short_scenario():
    import dataclasses
    return dataclasses.replace(read_scenario(LEMNISCATE), stop_time=SHORT_STOP)


@pytest.fixture(scope="module")
def short_archive(quad_fmus, short_scenario, tmp_path_factory):
    return ssp.export_ssp(short_scenario, tmp_path_factory.mktemp("ssp") / "short.ssp", quad_fmus)


@pytest.fixture(scope="module")
def jacobi(quad_fmus, short_scenario):
    r = run_scenario(short_scenario, resolver=quad_fmus, algorithm="jacobi", plots=False)
    assert r.status == "completed", r.message
    return r


def test_no_system_connectors_by_default(archive):
    exp = ssp.read_experiment(archive)
    assert not exp.system_connectors and not exp.system_inputs and not exp.system_outputs


# the container assembles and unpacks every FMU again (tens of seconds): slow
@pytest.mark.parametrize("engine", [pytest.param(e, marks=pytest.mark.slow) if e == "container" else e
                                    for e in masters.ENGINES])
def test_engines_run_the_archive_with_our_results(engine, short_archive, jacobi):
    """Each engine loads the plain archive itself (nothing applied from here): its record
    is ours, first point included, to 1e-9 relative (signals it cannot record aside)."""
    engines.require(engine)
    archive = short_archive
    spec = masters.system_from_ssp(archive, record=jacobi.names, events=False)
    assert spec.events == []
    run = masters.ENGINES[engine](spec, ssp=archive)
    assert run.values.shape == jacobi.exchanged.shape
    kept = [j for j, s in enumerate(jacobi.names) if s not in run.unrecorded]
    if engine == "omsimulator":       # its CSV holds 12 significant digits
        assert np.allclose(run.values[0, kept], jacobi.exchanged[0, kept], rtol=1e-11, atol=1e-12)
    else:
        assert np.array_equal(run.values[0, kept], jacobi.exchanged[0, kept])
    assert set(run.unrecorded) <= {"sequencer.enable"}        # libcosim: no Boolean time series
    table = masters.compare(jacobi.names, jacobi.exchanged, run.values, jacobi.time, skip=run.unrecorded)
    worst = sorted(table, key=lambda a: -a.max_abs / a.scale)[:3]
    print(f"\n{engine} from SSP: largest differences " + ", ".join(
        f"{a.signal} {a.max_abs:.3g} at t = {a.at_time:g} s" for a in worst))
    bad = [a for a in table if not a.max_abs <= TOL * a.scale]
    assert not bad, "; ".join(f"{a.signal}: {a.max_abs:.3g} at t = {a.at_time:g} s" for a in bad[:5])


@pytest.fixture(scope="module")
def bindings_only(quad_fmus, tmp_path_factory):
    """The short flight with a heavier vehicle (plant.m, Real) and the other K_Delta
    (controller.coupling, String), as an archive of the built FMUs as they are
    (`--built-fmus --string-bindings`): the scenario's parameters are in its bindings only.
    Returns the scenario, our Jacobi run of it and the archive."""
    import dataclasses
    sc = dataclasses.replace(read_scenario(LEMNISCATE), stop_time=SHORT_STOP)
    sc.fmus["plant"].parameters["m"] = 0.57
    sc.fmus["controller"].parameters["coupling"] = "full"
    ours = run_scenario(sc, resolver=quad_fmus, algorithm="jacobi", plots=False)
    assert ours.status == "completed", ours.message
    archive = ssp.export_ssp(sc, tmp_path_factory.mktemp("ssp") / "bindings.ssp", quad_fmus,
                             configured_fmus=False, string_bindings=True)
    return sc, ours, archive


def test_the_bindings_only_archive_packs_the_built_fmus_and_its_bindings_matter(quad_fmus, bindings_only):
    """The packed FMUs are byte for byte the built ones, and bindings of every type differ
    from those FMUs' own start values (the sequencer's switches, the mass, K_Delta's form):
    a binding an engine did not apply would show in its record."""
    from fmpy import read_model_description

    sc, _, archive = bindings_only
    exp = ssp.read_experiment(archive)
    differ = {}
    with zipfile.ZipFile(archive) as zf:
        for name, comp in exp.components.items():
            built = Path(quad_fmus[sc.fmus[name].fmu])
            assert zf.read(comp.source) == built.read_bytes(), name
            starts = {v.name: v.start for v in read_model_description(str(built)).modelVariables}
            for var, (type_, text) in comp.parameters.items():
                if ssp._parse_value(type_, text) != ssp._parse_value(type_, starts[var]):
                    differ[f"{name}.{var}"] = type_
    assert {"sequencer.mode0": "Integer", "sequencer.mode_t_1": "Real", "sequencer.enable0": "Boolean",
            "plant.m": "Real", "controller.coupling": "String"}.items() <= differ.items(), differ


@pytest.mark.parametrize("engine", ["libcosim", "ecos"])
def test_engines_fly_the_archives_parameter_bindings_alone(engine, bindings_only):
    """libcosim and Ecos, which read parameter bindings, fly the bindings-only archive with
    our record (to 1e-9 relative, first point included)."""
    engines.require(engine)
    _, ours, archive = bindings_only
    spec = masters.system_from_ssp(archive, record=ours.names, events=False)
    run = masters.ENGINES[engine](spec, ssp=archive)
    kept = [j for j, s in enumerate(ours.names) if s not in run.unrecorded]
    assert run.values.shape == ours.exchanged.shape
    assert np.array_equal(run.values[0, kept], ours.exchanged[0, kept])
    table = masters.compare(ours.names, ours.exchanged, run.values, ours.time, skip=run.unrecorded)
    bad = [a for a in table if not a.max_abs <= TOL * a.scale]
    assert not bad, "; ".join(f"{a.signal}: {a.max_abs:.3g} at t = {a.at_time:g} s" for a in bad[:5])


def test_libcosim_flies_the_plain_archive_by_itself(quad_fmus, tmp_path):
    """The archive `quadfmu export-ssp` writes, run by libcosimpy alone as its user would
    (CosimExecution.from_ssp_file, the step size from the archive, its time-series observer,
    simulate_until), with no quadfmu code between the archive and the engine: the flight
    sequence is in the archive (the sequencer FMU), so the vehicle rests on the ground until
    it is armed at 4.5 s, takes off and converges to ||e_p|| < 0.1 m within 3 s of the
    position controller taking over at 6 s (the scenario's convergence criterion), and every
    sample agrees with our orchestrator's Jacobi run to 1e-9 relative. The flight is cut at
    9.5 s (the take-off and the convergence) to keep the test short."""
    engines.require("libcosim")
    import dataclasses

    from libcosimpy.CosimEnums import CosimVariableType
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimObserver import CosimObserver

    log_output_level(CosimLogLevel.ERROR)
    sc = dataclasses.replace(read_scenario(LEMNISCATE), stop_time=9.5)
    assert sc.events == [] and any(f.fmu == "QuadSequencer" for f in sc.fmus.values())
    archive = ssp.export_ssp(sc, tmp_path / "flight.ssp", quad_fmus)
    ours = run_scenario(sc, resolver=quad_fmus, algorithm="jacobi", plots=False)
    assert ours.status == "completed", ours.message
    n = sc.n_steps

    # --- libcosimpy only, from here to the samples
    ex = CosimExecution.from_ssp_file(str(archive))
    obs = CosimObserver.create_time_series(buffer_size=n + 1)
    ex.add_observer(obs)
    signals = [s for s in ours.names if s.split(".")[0] in ("plant", "reference", "controller")]
    slots = {}
    for sig in signals:
        inst, var = sig.split(".", 1)
        i = ex.slave_index_from_instance_name(inst)
        ref = {v.name.decode(): v.reference for v in ex.slave_variables(i)}[var]
        obs.start_time_series(i, ref, CosimVariableType.REAL)
        slots[sig] = (i, ref)
    assert ex.simulate_until(int(round(sc.stop_time * 1e9)))
    got, steps = {}, {}
    for sig, (i, ref) in slots.items():       # (time points in ns, step numbers, values)
        times_ns, steps[sig], got[sig] = map(np.array, obs.time_series_real_samples(
            i, ref, from_step=1, sample_count=n))
    # --- end of libcosimpy

    for sig, x in got.items():
        assert len(x) == n and list(steps[sig]) == list(range(1, n + 1)), sig
    t = times_ns * 1e-9                               # after steps 1 .. n
    assert np.max(np.abs(t - (sc.start_time + np.arange(1, n + 1) * sc.step_size))) < 1e-9
    p = np.stack([got[f"plant.p_{a}"] for a in "xyz"])
    p_d = np.stack([got[f"reference.p_d_{a}"] for a in "xyz"])
    # on the ground, motors idle, until armed at 4.5 s; then off the ground
    assert np.all(p[:, t < 4.5 - 1e-9] == 0.0)
    assert p[2, -1] < -0.5
    # the scenario's convergence criterion: ||e_p|| < 0.1 m from 9 s on
    e = np.linalg.norm(p - p_d, axis=0)
    assert np.all(e[t >= 9.0 - 1e-9] < 0.1), float(e[t >= 9.0 - 1e-9].max())
    # and the samples are our orchestrator's (the read after step k is exchanged row k)
    for j, sig in enumerate(ours.names):
        if sig in got:
            x, y = got[sig], ours.exchanged[1:n + 1, j]
            scale = max(1.0, float(np.max(np.abs(y))))
            assert np.max(np.abs(x - y)) <= TOL * scale, sig


@pytest.mark.slow
def test_fmpys_ssp_runner_flies_the_plain_archive(short_archive, short_scenario):
    """fmpy's own SSP runner (what a user who only has fmpy tries first), on the plain
    archive with nothing else: the sequencer arms the vehicle at 4.5 s, it rests on the
    ground before, and it converges to ||e_p|| < 0.1 m within 3 s of the position
    controller taking over at 6 s (the scenario's convergence criterion). fmpy's runner has
    its own coupling, so only the flight's properties are checked, not our records."""
    from fmpy.ssp.simulation import simulate_ssp

    sc = short_scenario
    r = simulate_ssp(str(short_archive), stop_time=sc.stop_time, step_size=sc.step_size)
    # fmpy's runner labels the values it reads after doStep(t, h) with t; it adds up its time,
    # so at 0.01 s it may take one step past the stop time
    t = r["time"] + sc.step_size
    keep = t <= sc.stop_time + sc.step_size / 2
    t = t[keep]
    assert len(t) == sc.n_steps and t[-1] == pytest.approx(sc.stop_time)
    p = np.stack([r[f"plant.p_{a}"][keep] for a in "xyz"])
    p_d = np.stack([r[f"reference.p_d_{a}"][keep] for a in "xyz"])
    mode = r["sequencer.mode"][keep]
    assert np.all(p[:, t < 4.5 - 1e-9] == 0.0)
    assert np.all(mode[t < 4.5 - 1e-9 - sc.step_size] == 0) and mode[-1] == 2
    e = np.linalg.norm(p - p_d, axis=0)
    assert np.all(e[t >= 9.0 - 1e-9] < 0.1), float(e[t >= 9.0 - 1e-9].max())


def test_masters_evaluates_the_scenarios_criteria_on_the_engines_record(quad_fmus, short_scenario):
    """`quadfmu masters --ssp`: libcosim runs the plain archive with nothing applied, and the
    scenario's criteria, evaluated with our metrics code on what libcosim recorded
    (time-aligned as our orchestrator aligns its own record), give our run's verdicts and
    values (to 1e-9 relative): the convergence after the take-off passes there, and the
    bounds on the thrust and on ||u_sat||."""
    engines.require("libcosim")
    rep = masters.agreement_report(short_scenario, quad_fmus, engines=["libcosim"], ssp=True,
                                   algorithms=["jacobi"])
    ours = rep["references"]["jacobi"].criteria
    (col,) = [c for c in rep["columns"] if c.source == "SSP"]
    assert col.criteria is not None and len(col.criteria) == len(ours)
    for mine, theirs in zip(ours, col.criteria):
        assert (mine.name, mine.passed) == (theirs.name, theirs.passed)
        if np.isfinite(mine.value):
            assert theirs.value == pytest.approx(mine.value, rel=1e-9, abs=1e-12), mine.name
        else:
            assert not np.isfinite(theirs.value), mine.name
    passed = {c.metric for c in col.criteria if c.passed}
    assert {"settle_takeoff_s", "min_thrust_N", "max_usat_minus_kmin"} <= passed


def test_built_fmus_only_with_string_bindings(quad_fmus, tmp_path):
    """--built-fmus packs the built FMUs unchanged; a scenario's String parameters then
    live only in String bindings, so without --string-bindings the export is refused
    (naming them) rather than writing an archive that runs other Strings."""
    circle = ROOT / "scenarios" / "circle.toml"
    with pytest.raises(ValueError, match=r"reference\.kind.*would be lost"):
        ssp.export_ssp(circle, tmp_path / "a.ssp", quad_fmus, configured_fmus=False)
    out = ssp.export_ssp(circle, tmp_path / "b.ssp", quad_fmus, configured_fmus=False, string_bindings=True)
    exp = ssp.read_experiment(out)
    assert exp.components["reference"].parameters["kind"] == ("String", "circle")
    with zipfile.ZipFile(out) as zf:
        packed = zf.read(exp.components["reference"].source)
    assert packed == Path(quad_fmus["QuadReference"]).read_bytes()


def test_copies_of_one_fmu_get_guids_of_their_own_and_libcosim_runs_each_with_its_start_values(quad_fmus,
                                                                                                  tmp_path):
    """lemniscate-conventions has four QuadConventions with different String parameters, which only
    the configured copies carry (no String bindings): each copy has a GUID of its own (libcosim
    unpacks one FMU per GUID, and gave every copy the first's start values), the other FMUs keep
    theirs, and libcosim's record of the archive is ours, every adapter output included."""
    import dataclasses
    import io
    from xml.etree import ElementTree as ET
    engines.require("libcosim")
    sc = read_scenario(ROOT / "scenarios" / "lemniscate-conventions.toml")
    out = ssp.export_ssp(sc, tmp_path / "c.ssp", quad_fmus, algorithm="jacobi", n_steps=5)
    guids = {}
    with zipfile.ZipFile(out) as zf:
        for name in zf.namelist():
            if name.endswith(".fmu"):
                with zipfile.ZipFile(io.BytesIO(zf.read(name))) as fmu:
                    guids[name] = ET.fromstring(fmu.read("modelDescription.xml")).get("guid")
    adapters = [g for n, g in guids.items() if "QuadConventions" in n]
    assert len(adapters) == len(set(adapters)) == 4
    built = {n: ET.fromstring(zipfile.ZipFile(p).read("modelDescription.xml")).get("guid") for n, p in quad_fmus.items()}
    assert all(g == built["QuadPlant"] for n, g in guids.items() if "QuadPlant" in n)
    ours = run_scenario(dataclasses.replace(sc, stop_time=sc.start_time + 5 * sc.step_size), resolver=quad_fmus,
                        algorithm="jacobi")
    names = [n for n in ours.names if n.split(".")[0] in ("state_enu", "state_ned", "command_rotors", "command_thrust")]
    assert {n.split(".")[0] for n in names} == {"state_enu", "state_ned", "command_rotors", "command_thrust"}
    run = masters.run_libcosim(masters.system_from_ssp(out, names, events=False), ssp=out)
    for n in names:
        assert np.array_equal(run.signal(n)[:5], ours.exchanged[:5, ours.names.index(n)]), n
