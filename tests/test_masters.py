"""The lemniscate system on independent co-simulation engines, libcosim, Ecos,
fmu-manipulation-toolbox's FMU Container (and OMSimulator where its program is), against our
orchestrator, over the whole run.

Agreement: for every recorded signal x, max_k |x_engine - x_ours| <= 1e-9 * max(1, max_k |x_ours|),
and the first recorded point (after the initialization exchange) is identical.
Both engines have only a Jacobi algorithm. The lemniscate's arming and mode switches come
from the sequencer FMU, connected to the controllers as Integer and Boolean signals (libcosim's
time-series observer cannot record a Boolean: sequencer.enable is not compared there).
"""
from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from quadfmu.orchestrator import read_scenario, run_scenario
from quadfmu.interop import masters

from tests import engines

pytestmark = [pytest.mark.interop, pytest.mark.slow]

ROOT = Path(__file__).resolve().parents[1]
# The lemniscate under Jacobi coupling: QuadController at the paper's 100 Hz, and the two
# controller FMUs with direct feedthrough at 200 Hz.
SCENARIOS = [ROOT / "scenarios" / "lemniscate.toml", ROOT / "scenarios" / "lemniscate-jacobi.toml"]
#: the two controller FMUs, whose flight depends on the master's algorithm
SPLIT = ROOT / "scenarios" / "lemniscate-split.toml"


@pytest.fixture(scope="module", params=SCENARIOS, ids=lambda p: p.stem)
def scenario_path(request):
    return request.param
TOL = 1e-9


def need(engine: str) -> None:
    engines.require(engine)


@pytest.fixture(scope="module")
def jacobi(quad_fmus, scenario_path):
    r = run_scenario(scenario_path, resolver=quad_fmus, algorithm="jacobi", plots=False)
    assert r.status == "completed", r.message
    return r


@pytest.fixture(scope="module")
def spec(quad_fmus, jacobi, scenario_path):
    return masters.system_from_scenario(scenario_path, quad_fmus, record=jacobi.names)


@pytest.fixture(scope="module")
def engine_runs(spec):
    runs = {}
    for engine, run in masters.ENGINES.items():
        if masters.engine_available(engine)[0]:
            runs[engine] = run(spec)
    return runs


@pytest.fixture(scope="module")
def gauss_seidel(quad_fmus, scenario_path):
    return run_scenario(scenario_path, resolver=quad_fmus, algorithm="gauss-seidel", plots=False)


@pytest.fixture(scope="module")
def without_switches(quad_fmus, scenario_path, tmp_path_factory):
    """The same system with every switch of the sequencer after the end of the run: the
    controllers keep mode 0 and enable false, as they would if an engine did not deliver
    the sequencer's Integer and Boolean outputs."""
    path = tmp_path_factory.mktemp("no-switches") / "no-switches.toml"
    path.write_text(f"extends = {str(scenario_path)!r}\n[fmus.sequencer]\n"
                    "parameters = { mode_t_1 = 1000.0, mode_t_2 = 1001.0, enable_t_1 = 1000.0 }\n")
    return run_scenario(path, resolver=quad_fmus, algorithm="jacobi", plots=False)


def agreement_table(ref, run) -> list[masters.Agreement]:
    return masters.compare(ref.names, ref.exchanged, run.values, ref.time, skip=run.unrecorded)


@pytest.mark.parametrize("engine", list(masters.ENGINES))
def test_engine_matches_jacobi_over_the_whole_run(engine, engine_runs, jacobi, spec, scenario_path):
    need(engine)
    run = engine_runs[engine]
    assert run.values.shape == jacobi.exchanged.shape == (spec.n_steps + 1, len(jacobi.names))
    assert jacobi.sim_s == pytest.approx(read_scenario(scenario_path).stop_time, abs=1e-9)
    table = agreement_table(jacobi, run)
    bad = [a for a in table if not a.max_abs <= TOL * a.scale]
    worst = sorted(table, key=lambda a: -a.max_abs / a.scale)[:5]
    print(f"\n{engine}: largest differences " + ", ".join(
        f"{a.signal} {a.max_abs:.3g} at t = {a.at_time:g} s" for a in worst))
    assert not bad, "; ".join(f"{a.signal}: {a.max_abs:.3g} (limit {TOL * a.scale:.3g}) at t = "
                              f"{a.at_time:g} s" for a in bad[:5])


@pytest.mark.parametrize("engine", list(masters.ENGINES))
def test_first_point_after_initialization_is_identical(engine, engine_runs, jacobi):
    need(engine)
    run = engine_runs[engine]
    kept = [j for j, s in enumerate(jacobi.names) if s not in run.unrecorded]
    assert set(run.unrecorded) <= {"sequencer.enable"}
    assert np.array_equal(run.values[0, kept], jacobi.exchanged[0, kept])


@pytest.mark.parametrize("engine", list(masters.ENGINES))
def test_engine_time_grid(engine, engine_runs, spec):
    need(engine)
    t = engine_runs[engine].time
    grid = spec.start_time + np.arange(spec.n_steps + 1) * spec.step_size
    assert len(t) == len(grid)
    # libcosim: integer nanoseconds; Ecos: repeated additions (rounding drift only)
    assert np.max(np.abs(t - grid)) < 1e-9


@pytest.mark.parametrize("engine", list(masters.ENGINES))
def test_engines_run_jacobi_and_the_controller_that_computes_ahead_flies_it_as_gauss_seidel(
        engine, engine_runs, gauss_seidel, scenario_path):
    """With the two controller FMUs the comparison tells the algorithms apart: the system
    under Gauss-Seidel differs from the engine by far more than the tolerance. With
    QuadController, whose outputs have no direct feedthrough, our Gauss-Seidel run is the
    engine's Jacobi flight too."""
    need(engine)
    gs = gauss_seidel
    run = engine_runs[engine]
    table = masters.compare(gs.names, gs.exchanged, run.values, gs.time, skip=run.unrecorded)
    worst = max(a.max_abs / a.scale for a in table)
    if scenario_path.stem == "lemniscate":
        assert worst <= TOL
    else:
        assert worst > 1e3 * TOL


@pytest.mark.parametrize("engine", list(masters.ENGINES))
def test_the_sequencer_drives_the_controllers(engine, engine_runs, without_switches):
    """Without the sequencer's switches the run is a different one (the vehicle stays on
    the ground); the engine's run is the one with them: the engine delivers the Integer
    and Boolean signals."""
    need(engine)
    other = without_switches
    run = engine_runs[engine]
    table = masters.compare(other.names, other.exchanged, run.values, other.time, skip=run.unrecorded)
    assert max(a.max_abs / a.scale for a in table) > 1e3 * TOL


def test_container_is_bit_identical_to_our_jacobi_run(engine_runs, jacobi):
    """The container is a third master written independently of ours (C, fmu-manipulation-
    toolbox); under Jacobi coupling it reproduces our run bit for bit, first row included."""
    need("container")
    assert engine_runs["container"].values.tobytes() == jacobi.exchanged.tobytes()


def test_container_sequential_mode_is_our_gauss_seidel(quad_fmus):
    """Sequential mode steps the FMUs one after another in the listed order: listed in our
    Gauss-Seidel order it reproduces our Gauss-Seidel run of the lemniscate with the two
    controller FMUs (the scenario's own algorithm) bit for bit after the first row."""
    need("container")
    gs = run_scenario(SPLIT, resolver=quad_fmus, plots=False)
    assert gs.algorithm == "gauss-seidel" and gs.status == "completed"
    spec = masters.system_from_scenario(SPLIT, quad_fmus, record=gs.names, algorithm="gauss-seidel")
    assert spec.order == gs.order
    run = masters.run_container(spec, algorithm="gauss-seidel")
    assert run.values.shape == gs.exchanged.shape
    assert run.values[1:].tobytes() == gs.exchanged[1:].tobytes()
    # The first row differs only where the container's initialization order explains it: it
    # initializes the FMUs in the listed order, so a unit listed before a source of its inputs
    # is initialized without that source's values.
    listed = {name: i for i, name in enumerate(spec.order)}
    late_source = {dst for src, _, dst, _ in spec.connections if listed[src] > listed[dst]}
    differs = {gs.names[j].split(".")[0] for j in np.flatnonzero(run.values[0] != gs.exchanged[0])}
    assert differs <= late_source
    # listed the other way round (sources first), sequential mode is not our Gauss-Seidel
    n = 800                   # through the take-off at 4.5 s and the take-over at 6 s
    wrong = dataclasses.replace(spec, order=["reference", "plant", "sequencer", "controller", "attitude"], n_steps=n)
    other = masters.run_container(wrong, algorithm="gauss-seidel")
    table = masters.compare(gs.names, gs.exchanged[:n + 1], other.values, gs.time[:n + 1], skip=other.unrecorded)
    assert max(a.max_abs / a.scale for a in table) > 1e3 * TOL


def test_libcosim_refuses_a_step_size_off_the_nanosecond_grid(spec):
    need("libcosim")
    odd = dataclasses.replace(spec, step_size=1e-10 / 3, n_steps=1)
    with pytest.raises(ValueError, match="nanoseconds"):
        masters.run_libcosim(odd)


def test_an_engine_that_does_not_load_fails_its_tests_unless_opted_out(monkeypatch):
    """A pinned engine that is missing is a failure naming the install command, not a skip;
    QUADFMU_ALLOW_MISSING_ENGINES=1 makes it a skip."""
    monkeypatch.setattr(masters, "engine_available",
                        lambda engine: (False, "OSError: libtbb.so.12: cannot open shared object file"))
    monkeypatch.delenv(engines.OPT_OUT, raising=False)
    for engine in ("ecos", "libcosim", "container"):
        with pytest.raises(pytest.fail.Exception, match=r"Install it: pip install '\.\[test\]';") as e:
            engines.require(engine)
        assert "apt-get" not in str(e.value)
    monkeypatch.setenv(engines.OPT_OUT, "1")
    with pytest.raises(pytest.skip.Exception):
        engines.require("ecos")


def test_outputs_in_initialization_follow_parameters_set_there(quad_fmus, tmp_path):
    """FMI 2.0 lets a host set a fixed parameter in initialization mode, and Ecos applies its
    parameter sets so (after each instance's enterInitializationMode, before its exchange of
    initial values): the outputs a get answers there must follow that value. The
    sequencer's start mode 0 set after enterInitializationMode is its output at once, not
    its default 2; and the position controller's thrust at t = 0 under Ecos, with the mode
    connected from it and the values given as an Ecos parameter set, is the idle one (0)."""
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave

    path = str(quad_fmus["QuadSequencer"])
    md = read_model_description(path)
    vr = {v.name: v.valueReference for v in md.modelVariables}
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=extract(path, str(tmp_path / "seq")),
                    modelIdentifier=md.coSimulation.modelIdentifier, instanceName="sequencer")
    fmu.instantiate()
    try:
        fmu.setupExperiment(startTime=0.0)
        fmu.enterInitializationMode()
        assert fmu.getInteger([vr["mode"]]) == [2]              # the default, mode0 = 2
        fmu.setInteger([vr["mode0"]], [0])
        assert fmu.getInteger([vr["mode"]]) == [0]
        fmu.exitInitializationMode()
        assert fmu.getInteger([vr["mode"]]) == [0]
        fmu.terminate()
    finally:
        fmu.freeInstance()

    need("ecos")
    spec = masters.SystemSpec(
        name="idle", instances={"sequencer": path, "position": str(quad_fmus["QuadPositionController"])},
        parameters={"sequencer": [("mode0", "Integer", 0)], "position": [("a_takeoff", "Real", 0.5)]},
        connections=[("sequencer", "mode", "position", "mode")], connection_types=["Integer"],
        events=[], step_size=0.01, start_time=0.0, n_steps=2, record=["position.T"])
    run = masters.run_ecos(spec)
    assert list(run.values[:, 0]) == [0.0, 0.0, 0.0]       # idle: no thrust, from t = 0 on


def test_the_container_in_sequential_mode_flies_the_papers_loop_with_horizon_0(quad_fmus):
    """A sequential host that steps the plant, the reference and the sequencer before the
    controller hands it their new outputs: with horizon = preview = 0 and the sequencer's lead
    = 0 QuadController then computes from the state its command applies to, and the FMU
    Container's sequential mode, listed so, flies the paper's loop: lemniscate-split's flight
    (the two controller FMUs with direct feedthrough under our Gauss-Seidel), bit for bit.
    The same settings in a master that exchanges at communication points lag the loop a step,
    and our Gauss-Seidel run of them diverges."""
    need("container")
    sc = read_scenario(SCENARIOS[0])
    fmus = dict(sc.fmus)
    fmus["controller"] = dataclasses.replace(fmus["controller"], parameters={
        **fmus["controller"].parameters, "horizon": 0, "preview": 0})
    fmus["sequencer"] = dataclasses.replace(fmus["sequencer"], parameters={**fmus["sequencer"].parameters, "lead": 0})
    sc = dataclasses.replace(sc, fmus=fmus)
    paper = run_scenario(SPLIT, resolver=quad_fmus, plots=False)
    assert paper.status == "completed", paper.message
    record = ["plant.p_x", "plant.p_y", "plant.p_z"]
    spec = masters.system_from_scenario(sc, quad_fmus, record=record, algorithm="gauss-seidel")
    spec = dataclasses.replace(spec, order=["reference", "plant", "sequencer", "controller"])
    run = masters.run_container(spec, algorithm="gauss-seidel")
    assert run.values.tobytes() == np.column_stack([paper.signal(s) for s in record]).tobytes()
    lagged = run_scenario(dataclasses.replace(sc, stop_time=10.0), resolver=quad_fmus, plots=False)
    assert lagged.status != "completed" or not lagged.passed
