"""SSP 1.0 export: the archive is schema-valid, describes the scenario's system, and
libcosim and Ecos run it directly with the results of our orchestrator (Jacobi)."""
from __future__ import annotations

import hashlib
import zipfile
from pathlib import Path

import numpy as np
import pytest

from quadfmu import cli
from quadfmu.interop import masters, ssp
from quadfmu.orchestrator import load_scenario, prepare_system, run_scenario

from tests import engines

pytestmark = pytest.mark.interop

ROOT = Path(__file__).resolve().parents[1]
LEMNISCATE = ROOT / "scenarios" / "lemniscate-jacobi.toml"   # the engines' algorithm, at 200 Hz
TOL = 1e-9


def _export(tmp_path_factory, *options):
    out = tmp_path_factory.mktemp("ssp") / "lemniscate.ssp"
    args = cli.build_parser().parse_args(["export-ssp", str(LEMNISCATE), "--out", str(out), *options])
    assert args._handler(args) == 0
    return out


@pytest.fixture(scope="module")
def archive(quad_fmus, tmp_path_factory):
    return _export(tmp_path_factory)


@pytest.fixture(scope="module")
def bare_archive(quad_fmus, tmp_path_factory):
    """Without system connectors: libcosim and Ecos refuse connections to them."""
    return _export(tmp_path_factory, "--no-system-connectors")


@pytest.fixture(scope="module")
def system(quad_fmus):
    _, system, _ = prepare_system(load_scenario(LEMNISCATE), quad_fmus, algorithm="jacobi")
    return system


def test_ssd_is_valid_ssp_1_0(archive):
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


def test_archive_holds_the_system(archive, system, quad_fmus):
    from fmpy import read_model_description
    from fmpy.ssp.ssd import read_ssd

    doc = read_ssd(str(archive), validate=False)
    comps = {c.name: c for c in doc.system.elements}
    typed = ssp.read_experiment(archive).components
    assert set(comps) == set(system.fmus)
    with zipfile.ZipFile(archive) as zf:
        names = set(zf.namelist())
        for name, comp in comps.items():
            # the FMU under resources/ is the very file the scenario resolves to
            assert comp.source in names, comp.source
            assert comp.source.startswith("resources/")
            built = Path(quad_fmus[system.fmus[name].fmu]).read_bytes()
            assert hashlib.sha256(zf.read(comp.source)).digest() == hashlib.sha256(built).digest()
            # connectors: every input, output and parameter, with its type
            md = read_model_description(str(quad_fmus[system.fmus[name].fmu]), validate=False)
            want = {v.name: (v.causality, v.type) for v in md.modelVariables
                    if v.causality in ("input", "output", "parameter")}
            assert {c.name: c.kind for c in comp.connectors} == {k: v[0] for k, v in want.items()}
            assert typed[name].connectors == want
    # connections between components: the scenario's, one per scalar link
    inner = [c for c in doc.system.connections if c.startElement and c.endElement]
    got = {(c.startElement, c.startConnector, c.endElement, c.endConnector) for c in inner}
    want = {(l.src_fmu, l.src.name, l.dst_fmu, l.dst.name) for l in system.links}
    assert got == want and len(inner) == len(system.links)
    # components in the stepping order the scenario implies (Jacobi here: states first)
    assert [c.name for c in doc.system.elements] == ["reference", "plant", "sequencer", "position", "attitude"]


def test_archive_declares_system_inputs_and_outputs(archive, system):
    """A tool that exposes only what the SSD declares can drive every event input and observe
    every recorded output: each is a system connector connected to its component."""
    from fmpy.ssp.ssd import read_ssd

    exp = ssp.read_experiment(archive)
    event_vars = {(f, v.name): v for _, _, sets in system.events for f, v, _ in sets}
    recorded = {(f, v.name): v for f in system.fmus for v in system.record_vars[f] if v.causality == "output"}
    # no events (the sequencer drives the discrete inputs); every recorded signal is an output here
    assert len(event_vars) == 0 and len(recorded) == len(system.recorded)
    want = {f"{f}.{n}": (v.causality, v.type) for (f, n), v in {**event_vars, **recorded}.items()}
    assert exp.system_connectors == want
    assert sorted(exp.system_inputs) == sorted((f"{f}.{n}", f, n) for f, n in event_vars)
    assert sorted(exp.system_outputs) == sorted((f"{f}.{n}", f, n) for f, n in recorded)
    # and an independent reader sees them on the system
    doc = read_ssd(str(archive), validate=True)
    assert {c.name: c.kind for c in doc.system.connectors} == {k: v[0] for k, v in want.items()}


def test_archive_parameter_bindings_and_default_experiment(archive, system):
    exp = ssp.read_experiment(archive)
    sc = system.scenario
    for name in system.fmus:
        got = {p: ssp._parse_value(t, v) for p, (t, v) in exp.components[name].parameters.items()}
        want = {v.name: value for v, value in system.parameters[name]}
        assert got == want
        types = {p: t for p, (t, _) in exp.components[name].parameters.items()}
        assert types == {v.name: v.type for v, _ in system.parameters[name]}
    assert exp.start_time == sc.start_time
    assert exp.stop_time == pytest.approx(sc.stop_time, abs=1e-12)
    assert exp.step_size == sc.step_size
    assert exp.n_steps == sc.n_steps
    want_events = [(t, [(f, v.name, v.type, value) for f, v, value in sets]) for _, t, sets in system.events]
    assert exp.events == want_events


@pytest.fixture(scope="module")
def jacobi(quad_fmus):
    r = run_scenario(LEMNISCATE, resolver=quad_fmus, algorithm="jacobi", plots=False)
    assert r.status == "completed", r.message
    return r


def test_system_connectors_can_be_left_out(bare_archive):
    exp = ssp.read_experiment(bare_archive)
    assert not exp.system_connectors and not exp.system_inputs and not exp.system_outputs
    assert ssp.validate_ssd(bare_archive) == []


@pytest.mark.parametrize("engine", list(masters.ENGINES))
def test_engines_run_the_archive_with_our_results(engine, archive, bare_archive, jacobi):
    engines.require(engine)
    # the container takes the archive as written; libcosim and Ecos need it without the
    # system's own connectors
    archive = archive if engine == "container" else bare_archive
    spec = masters.system_from_ssp(archive, record=jacobi.names)
    run = masters.ENGINES[engine](spec, ssp=archive)
    ours = jacobi.exchanged[:, [jacobi.names.index(s) for s in run.names]]   # the Real signals
    assert run.names == [s for s in jacobi.names if not s.startswith("sequencer.")]
    assert run.values.shape == ours.shape
    assert np.array_equal(run.values[0], ours[0])
    table = masters.compare(run.names, ours, run.values, jacobi.time)
    worst = sorted(table, key=lambda a: -a.max_abs / a.scale)[:3]
    print(f"\n{engine} from SSP: largest differences " + ", ".join(
        f"{a.signal} {a.max_abs:.3g} at t = {a.at_time:g} s" for a in worst))
    bad = [a for a in table if not a.max_abs <= TOL * a.scale]
    assert not bad, "; ".join(f"{a.signal}: {a.max_abs:.3g} at t = {a.at_time:g} s" for a in bad[:5])
