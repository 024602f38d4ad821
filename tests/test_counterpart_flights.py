"""The native C counterparts in their slots fly the shipped scenarios (lemniscate-counterpart-plant,
lemniscate-counterpart-plant-jacobi, step-2-2-2-counterpart-attitude): every criterion that
applies passes, and the flight is quadfmu's own to the integrators' and the floating point's
difference, in quadfmu's master under both algorithms and in the FMU Container and libcosim.

"quadfmu's own" is the same loop with quadfmu's model in the slot: for the attitude law,
step-2-2-2-split; for the plant, the lemniscate with QuadPlant fed through QuadRotors (the X mixer
of the adapter's rotor constants, no motor lag, rotor thrusts clipped at 0 as the adapter clips the
rotor speeds) and read through an identity QuadConventions, so that the rotors' limit and, under
Jacobi, the two adapters' steps of lag are the counterpart's too. ``python -m pytest -s
tests/test_counterpart_flights.py`` prints the figures docs/swapping.md quotes."""
from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

import quadfmu
from quadfmu import api
from quadfmu.interop import masters
from quadfmu.orchestrator import parse_scenario, read_scenario, run_scenario
from quadfmu.orchestrator.reader import read_scenario_data

from tests import engines

pytestmark = [pytest.mark.interop, pytest.mark.slow]

SCENARIOS = Path(__file__).resolve().parent.parent / "scenarios"
THROUGH = [f"conventions_state.out_p_{c}" for c in "xyz"]
P = [f"plant.p_{c}" for c in "xyz"]


@pytest.fixture(scope="module")
def models():
    try:
        api.counterpart_fmus()
    except api.UsageError as e:
        pytest.skip(str(e))
    return api.application_models()


def ours_with_rotors(step_size: float):
    """The lemniscate with QuadPlant behind QuadRotors and an identity QuadConventions, the controller
    and the sequencer told those two steps of lag under Jacobi as in lemniscate-counterpart-plant."""
    data = read_scenario_data(SCENARIOS / "lemniscate.toml")
    data["scenario"].update(name="lemniscate-rotors", step_size=step_size)
    written = read_scenario(SCENARIOS / "lemniscate-counterpart-plant.toml").fmus["conventions_command"].parameters
    data["fmus"]["state"] = {"fmu": "QuadConventions"}
    data["fmus"]["rotors"] = {"fmu": "QuadRotors", "parameters": {
        "config": "x", "arm": written["arm"], "kappa": written["k_m"] / written["k_f"], "t_motor": 0.0,
        "f_min": 0.0, "f_max": 0.0, "pwm_levels": 0, "h": step_size}}
    data["fmus"]["controller"]["algorithms"] = {"jacobi": {"parameters": {"horizon": 3, "preview": 2}}}
    data["fmus"]["sequencer"]["algorithms"] = {"jacobi": {"parameters": {"lead": 2}}}
    data["connections"] = [
        {"from": "plant", "to": "state", "match": "name", "prefix_to": "in_"},
        {"from": "state", "to": "controller", "match": "name", "prefix_from": "out_"},
        {"from": "reference", "to": "controller", "match": "name"},
        {"from": "controller", "to": "rotors", "match": "name"},
        {"from": "rotors", "to": "plant", "match": "name", "prefix_from": "applied_"},
        {"from": "sequencer", "to": "controller", "match": "name"}]
    data["record"]["signals"] += ["rotors.clipped"]
    return parse_scenario(data, file="lemniscate-rotors", base_dir=SCENARIOS)


def positions(run, names) -> np.ndarray:
    return np.stack([run.signal(n) for n in names], 1)


def largest(a: np.ndarray, b: np.ndarray) -> float:
    n = min(len(a), len(b))
    return float(np.abs(a[:n] - b[:n]).max())


def test_the_counterpart_plant_flies_the_lemniscate_as_quadfmus_plant(models, capsys):
    """Gauss-Seidel, 100 Hz: every criterion that applies passes, the one on the plant's on_ground
    (which the counterpart lacks) is n/a. The position is quadfmu's plant's behind the same rotors
    to 1e-8 m over the whole flight; against the lemniscate itself (T and tau straight to QuadPlant)
    to 1e-9 m until the saturated entry at 12 s asks one rotor for a negative thrust, which a rotor
    cannot give (both adapters' rotors clip it at the same sample)."""
    r = run_scenario(SCENARIOS / "lemniscate-counterpart-plant.toml", resolver=models)
    assert r.status == "completed" and r.passed, [(c.name, c.value) for c in r.criteria if not c.passed]
    assert [c.name for c in r.criteria if c.na] == ["no ground contact after take-off"]
    rotors = run_scenario(ours_with_rotors(0.01), resolver=models)
    lem = run_scenario(SCENARIOS / "lemniscate.toml", resolver=models)
    p = positions(r, THROUGH)
    vs_rotors = largest(p, positions(rotors, P))
    clip = int(np.argmax(r.signal("conventions_command.clipped") > 0))
    # the same command: the adapter counts it in the sample it converts, QuadRotors when the step ends
    assert clip and int(np.argmax(rotors.signal("rotors.clipped") > 0)) == clip + 1
    before = largest(p[:clip + 1], positions(lem, P)[:clip + 1])
    after = largest(p, positions(lem, P))
    with capsys.disabled():
        print(f"\nlemniscate-counterpart-plant (Gauss-Seidel, 100 Hz): |p - p_ours| {vs_rotors:.2g} m against "
              f"QuadPlant behind the same rotors; against the lemniscate {before:.2g} m up to the first clipped "
              f"rotor command at t = {r.time[clip]:.2f} s, {after:.2g} m over the flight")
    assert vs_rotors < 1e-8 and before < 1e-9


def test_under_jacobi_the_counterpart_plant_flies_at_200_hz_and_is_refused_at_100_hz_as_quadfmus(models, capsys):
    """lemniscate-counterpart-plant-jacobi (200 Hz, the controller told the two adapters' steps of
    lag) passes, and is QuadPlant's flight behind the same rotors under Jacobi to 1e-9 m. At 100 Hz
    (quadfmu run lemniscate-counterpart-plant --algorithm jacobi) the flight ends in the saturated
    entry at the same step as with QuadPlant behind the same rotors: the controller refuses its
    step (the counterpart), or the plant leaves the scenario's [abort] bound in that step."""
    r = run_scenario(SCENARIOS / "lemniscate-counterpart-plant-jacobi.toml", resolver=models)
    assert r.algorithm == "jacobi" and r.status == "completed" and r.passed
    ours = run_scenario(ours_with_rotors(0.005), resolver=models, algorithm="jacobi")
    assert ours.status == "completed"
    d = largest(positions(r, THROUGH), positions(ours, P))
    slow = run_scenario(SCENARIOS / "lemniscate-counterpart-plant.toml", resolver=models, algorithm="jacobi")
    slow_ours = run_scenario(ours_with_rotors(0.01), resolver=models, algorithm="jacobi")
    with capsys.disabled():
        print(f"\nlemniscate-counterpart-plant-jacobi (Jacobi, 200 Hz): |p - p_ours| {d:.2g} m; at 100 Hz both "
              f"end at t = {slow.steps * 0.01:.2f} s ({slow.status}: {slow.message[:60]}) and "
              f"{slow_ours.steps * 0.01:.2f} s ({slow_ours.status}: {slow_ours.message[:60]})")
    assert d < 1e-9
    assert slow.status == "failed" and slow.failure["fmu"] == "controller"
    assert slow_ours.status in ("failed", "diverged")
    assert slow.steps == slow_ours.steps and 1200 < slow.steps < 1300


def test_the_counterpart_attitude_law_flies_the_step_as_quadfmus(models, capsys):
    """step-2-2-2-counterpart-attitude passes, and its position is step-2-2-2-split's (quadfmu's
    attitude controller in the same loop) to the floating point: the two implementations of
    (57)-(73) and the adapter's reordering of the quaternions."""
    r = run_scenario(SCENARIOS / "step-2-2-2-counterpart-attitude.toml", resolver=models)
    ours = run_scenario(SCENARIOS / "step-2-2-2-split.toml", resolver=models)
    assert r.status == ours.status == "completed" and r.passed and ours.passed
    d = largest(positions(r, P), positions(ours, P))
    with capsys.disabled():
        print(f"\nstep-2-2-2-counterpart-attitude (Gauss-Seidel): |p - p_ours| {d:.2g} m")
    assert d < 1e-12


def _first(path: Path, seconds: float):
    """A scenario's first seconds (the saturated entry at 12 s included), without what reads later."""
    sc = read_scenario(path)
    return dataclasses.replace(sc, stop_time=seconds, metrics={}, criteria=[], claims=[], plots=[])


@pytest.mark.parametrize("scenario, algorithm, engine, seconds", [
    ("lemniscate-counterpart-plant", "gauss-seidel", "container", 13.0),
    ("step-2-2-2-counterpart-attitude", "gauss-seidel", "container", 25.0),
    ("lemniscate-counterpart-plant-jacobi", "jacobi", "container", 13.0),
    ("lemniscate-counterpart-plant-jacobi", "jacobi", "libcosim", 13.0)])
def test_the_engines_fly_the_counterparts_as_quadfmus_master(models, scenario, algorithm, engine, seconds, capsys):
    """The FMU Container (sequential mode for Gauss-Seidel) and libcosim (Jacobi), from the system
    built in code: every recorded signal is quadfmu's master's to 1e-9 of its size (quadfmu masters
    compares the whole flights)."""
    engines.require(engine)
    rep = masters.agreement_report(_first(SCENARIOS / f"{scenario}.toml", seconds), models, engines=[engine],
                                   algorithms=[algorithm])
    assert not rep["engine_failed"] and not rep["failed"], (rep["engine_failed"], rep["failed"])
    (col,) = rep["columns"]
    worst = max(a.max_abs / a.scale for a in col.agreement if a.compared)
    with capsys.disabled():
        print(f"\n{scenario} ({algorithm}, {engine}, first {seconds:g} s): largest relative difference {worst:.2g}")
    assert worst <= 1e-9
