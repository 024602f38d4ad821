"""The steps of lag the conventions adapter adds under Jacobi, told to QuadController as
``algorithms.jacobi`` start values (what ``quadfmu slot --write`` writes): with quadfmu's plant behind
an identity adapter on the state's path and one on the command's, horizon = 3, preview = 2 and the
sequencer's lead = 2 make the Jacobi flight the Gauss-Seidel flight without the adapters to the
rounding of the identity adapter's arithmetic (an ulp of the position), as long as the prediction is
exact (the nominal model, no bias predicted, a constant reference: the lemniscate's hover to 12 s).
Not told, the same loop leaves the Gauss-Seidel flight when the vehicle is armed (4.5 s)."""
from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np

from quadfmu.orchestrator import parse_scenario, run_scenario
from quadfmu.orchestrator.reader import read_scenario_data

SCENARIOS = Path(__file__).resolve().parent.parent / "scenarios"
P = [f"plant.p_{c}" for c in "xyz"]


def lemniscate(adapters: bool, told: bool = True, seconds: float = 12.0):
    data = read_scenario_data(SCENARIOS / "lemniscate.toml")
    data["scenario"]["name"] = "lag"
    data["fmus"]["controller"].setdefault("parameters", {})["predict_bias"] = "zero"
    if adapters:
        data["fmus"]["state"] = {"fmu": "QuadConventions"}
        data["fmus"]["command"] = {"fmu": "QuadConventions",
                                   "parameters": {"command": "to_quadfmu", "actuation": "thrust_torque"}}
        data["connections"] = [
            {"from": "plant", "to": "state", "match": "name", "prefix_to": "in_"},
            {"from": "state", "to": "controller", "match": "name", "prefix_from": "out_"},
            {"from": "reference", "to": "controller", "match": "name"},
            {"from": "controller", "to": "command", "match": "name", "prefix_to": "in_"},
            {"from": "command", "to": "plant", "match": "name", "prefix_from": "out_"},
            {"from": "sequencer", "to": "controller", "match": "name"}]
        if told:
            data["fmus"]["controller"]["algorithms"] = {"jacobi": {"parameters": {"horizon": 3, "preview": 2}}}
            data["fmus"]["sequencer"]["algorithms"] = {"jacobi": {"parameters": {"lead": 2}}}
    sc = parse_scenario(data, file="lag", base_dir=SCENARIOS)
    return dataclasses.replace(sc, stop_time=seconds, metrics={}, criteria=[], plots=[], claims=[])


def positions(run):
    return np.stack([run.signal(n) for n in P], 1)


def test_told_the_adapters_lag_the_jacobi_flight_is_the_gauss_seidel_one_while_the_prediction_is_exact(quad_classes):
    plain = run_scenario(lemniscate(False), resolver=quad_classes, in_process=True)
    told = run_scenario(lemniscate(True), resolver=quad_classes, in_process=True, algorithm="jacobi")
    untold = run_scenario(lemniscate(True, told=False, seconds=6.5), resolver=quad_classes, in_process=True,
                          algorithm="jacobi")
    through_gs = run_scenario(lemniscate(True), resolver=quad_classes, in_process=True)
    assert plain.status == told.status == through_gs.status == "completed"
    assert np.ptp(plain.signal("plant.p_z")) > 0.5          # it took off and flew to the hover point
    ulp = np.spacing(1.0)
    assert np.abs(positions(told) - positions(plain)).max() <= ulp
    assert np.abs(positions(through_gs) - positions(plain)).max() <= ulp   # Gauss-Seidel: no lag, nothing told
    n = len(untold.time)
    late = np.abs(positions(untold) - positions(plain)[:n]).max(1)
    assert late[untold.time < 4.5].max() <= ulp and late[-1] > 1e-6
