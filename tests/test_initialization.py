"""Initial values and time-aligned records.

* FMI 2.0 (section 2.2.8): outputs whose value in initialization mode is computed are
  ``initial="calculated"`` and listed in ModelStructure/InitialUnknowns with what they
  depend on; a get in initialization mode returns the value for the inputs set so far.
* The master propagates those values before the first step, so the first recorded row is
  what the FMUs exchange and apply at t0.
* Every row of the record is one instant: plant and reference at t_k, and the command the
  controllers compute from them at t_k and apply over [t_k, t_k + h).
"""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave

from quadfmu.controllers.attitude import BacksteppingAttitudeController
from quadfmu.controllers.position import MODE_ACTIVE, SaturatedPositionController
from quadfmu.fmus import build
from quadfmu.orchestrator import read_scenario, run_scenario
from quadfmu.plant.dynamics import QuadrotorPlant
from quadfmu.plant.kinematics import q_axis_angle, qnormalize

pytestmark = pytest.mark.slow

ROOT = Path(__file__).resolve().parent.parent
SCENARIOS = ROOT / "scenarios"
FEEDTHROUGH = {"QuadPositionController", "QuadAttitudeController", "QuadPositionNested",
               "QuadPositionComponentwise", "QuadPositionComponentwiseRobust", "QuadRotors",
               "QuadSensors", "QuadConventions"}
#: controllers without direct feedthrough: their initial outputs follow their inputs, their
#: outputs in the steps depend on no input
AHEAD = {"QuadController"}
#: feedthrough FMUs whose outputs each depend on some inputs only: the adapter's two paths
PER_PATH = {"QuadConventions"}


def _instance(path: Path, tmp_path: Path, name: str) -> tuple[FMU2Slave, dict]:
    md = read_model_description(str(path))
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=extract(str(path), str(tmp_path / name)),
                    modelIdentifier=md.coSimulation.modelIdentifier, instanceName=name)
    fmu.instantiate()
    fmu.setupExperiment(startTime=0.0)
    return fmu, {v.name: v.valueReference for v in md.modelVariables}


@pytest.mark.parametrize("model", sorted(build.SLAVES))
def test_model_description_declares_how_initial_values_are_computed(quad_fmus, model):
    md = read_model_description(str(quad_fmus[model]))
    outputs = [v for v in md.modelVariables if v.causality == "output"]
    assert all(v.initial == "calculated" and v.start is None for v in outputs)
    unknowns = md.initialUnknowns
    assert [u.variable.name for u in unknowns] == [v.name for v in outputs]
    inputs = {v.name for v in md.modelVariables if v.causality == "input"}
    params = {v.name for v in md.modelVariables if v.causality == "parameter"}
    direct = {u.variable.name: None if u.dependencies is None else {d.name for d in u.dependencies}
              for u in md.outputs}
    for u in unknowns:
        deps = {d.name for d in u.dependencies}
        if model in PER_PATH:           # each output follows its own path's inputs, and the parameters
            assert direct[u.variable.name] and direct[u.variable.name] < inputs
            assert deps == direct[u.variable.name] | params
        elif model in FEEDTHROUGH | AHEAD:   # a controller's outputs follow its inputs and parameters
            assert deps == inputs | params
        else:                           # a plant's or a source's initial outputs: its parameters
            assert deps == params
    # ModelStructure/Outputs: a missing dependencies attribute means every input
    feedthrough = [o.variable.name for o in md.outputs
                   if o.dependencies is None or any(d.name in inputs for d in o.dependencies)]
    assert bool(feedthrough) == (model in FEEDTHROUGH), feedthrough


def test_position_outputs_follow_the_inputs_set_in_initialization_mode(quad_fmus, tmp_path):
    """Probe: set inputs in initialization mode, get the outputs, set others, get again;
    each answer equals the pure model's command for those inputs, computed independently."""
    fmu, vr = _instance(quad_fmus["QuadPositionController"], tmp_path, "position")
    model = SaturatedPositionController()
    rng = np.random.default_rng(3)
    outs = ["T", "q_d_1", "q_d_2", "q_d_3", "q_d_4", "w_d_x", "w_d_y", "w_d_z", "u_sat_x", "k_min", "e_p_z"]
    fmu.enterInitializationMode()
    fmu.setInteger([vr["mode"]], [MODE_ACTIVE])
    answers = []
    for _ in range(3):
        p = tuple(rng.uniform(-1, 1, 3))
        q = qnormalize(tuple(rng.normal(0, 0.1, 3)) + (1.0,))
        p_d = tuple(rng.uniform(-1, 1, 3))
        v_d = tuple(rng.uniform(-0.5, 0.5, 3))
        names = ["p_x", "p_y", "p_z", "q_1", "q_2", "q_3", "q_4", "p_d_x", "p_d_y", "p_d_z",
                 "v_d_x", "v_d_y", "v_d_z"]
        fmu.setReal([vr[n] for n in names], [*p, *q, *p_d, *v_d])
        got = fmu.getReal([vr[n] for n in outs])
        c = model.compute(p, (0.0, 0.0, 0.0), q, (0.0, 0.0, 0.0), p_d, v_d, (0.0, 0.0, 0.0),
                          (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), 0.0, 0.0, 0.0, MODE_ACTIVE)
        want = [c.T, *c.q_d, *c.w_d, c.u_sat[0], c.k_min, c.e_p[2]]
        assert got == want
        answers.append(got)
    assert answers[0] != answers[1] != answers[2]
    fmu.exitInitializationMode()
    # after initialization the outputs are those of the inputs set last
    assert fmu.getReal([vr[n] for n in outs]) == answers[-1]
    fmu.terminate()
    fmu.freeInstance()


def test_attitude_outputs_follow_the_inputs_set_in_initialization_mode(quad_fmus, tmp_path):
    fmu, vr = _instance(quad_fmus["QuadAttitudeController"], tmp_path, "attitude")
    model = BacksteppingAttitudeController()
    fmu.enterInitializationMode()
    fmu.setBoolean([vr["enable"]], [True])
    for angle in (0.3, -1.2, 2.9):
        q = q_axis_angle((0.0, 0.6, 0.8), angle)
        q_d = q_axis_angle((1.0, 0.0, 0.0), 0.2)
        fmu.setReal([vr[n] for n in ("q_1", "q_2", "q_3", "q_4", "q_d_1", "q_d_2", "q_d_3", "q_d_4")],
                    [*q, *q_d])
        got = fmu.getReal([vr[n] for n in ("tau_x", "tau_y", "tau_z", "e_q_4", "sigma")])
        tau, e_q, _ = model.compute(q, (0.0, 0.0, 0.0), q_d, (0.0,) * 3, (0.0,) * 3, (0.0,) * 3,
                                    (0.0,) * 3, (0.0,) * 3, (0.0,) * 3)
        assert got == [*tau, e_q[3], math.copysign(1.0, e_q[3])]
    fmu.exitInitializationMode()
    fmu.terminate()
    fmu.freeInstance()


@pytest.mark.parametrize("scenario,variant,exact", [("step-2-2-2", "ours", True), ("bias-xz", "ours", False),
                                                    ("step-2-2-2", "nested", True)])
def test_every_row_is_one_instant(quad_classes, scenario, variant, exact):
    """Row k holds the plant at t_k and the command applied from t_k: the plant's next row is
    the plant stepped from this row with this row's command. Where the controller's view of
    t_k is exact (a state measured at t_k, or QuadController's prediction of it with no
    unknown bias and a constant reference), its position error is the plant's position minus
    the reference of the same row, bit for bit."""
    run = run_scenario(SCENARIOS / f"{scenario}.toml", resolver=quad_classes, in_process=True,
                       variants=[variant], plots=False).variants[variant]
    assert run.status == "completed", run.message
    s = run.signal
    tau = "controller" if "controller.tau_x" in run.names else "attitude"
    for ax in "xyz":
        e = s(f"controller.e_p_{ax}")
        if exact:
            assert np.array_equal(e, s(f"plant.p_{ax}") - s(f"reference.p_d_{ax}"))
        else:   # under an unknown constant bias the prediction errs by about b h^2/2
            assert np.max(np.abs(e - (s(f"plant.p_{ax}") - s(f"reference.p_d_{ax}")))) < 1e-4
    # physics: the plant's row k + 1 follows from row k and the command recorded in row k;
    # at k = 0 this says the first row holds what was applied at t0 (the controllers are
    # active from t0 here)
    assert s("controller.T")[0] > 0.0
    names = [f"plant.{n}" for n in ("p_x", "p_y", "p_z", "v_x", "v_y", "v_z", "q_1", "q_2", "q_3",
                                    "q_4", "w_x", "w_y", "w_z", "on_ground")]
    params = read_scenario(SCENARIOS / f"{scenario}.toml").fmus["plant"].parameters
    bias = tuple(float(params.get(f"b_{a}", 0.0)) for a in "xyz")
    plant = QuadrotorPlant(ground=False)
    h = run.step_size
    for k in (0, 1, 2, 50, 400, len(run.time) - 2):
        plant.set_state([float(s(n)[k]) for n in names])
        plant.step(h, float(s("controller.T")[k]), tuple(float(s(f"{tau}.tau_{a}")[k]) for a in "xyz"), bias)
        assert plant.state()[:13] == [float(s(n)[k + 1]) for n in names[:13]], k


@pytest.mark.parametrize("scenario", ["lemniscate-split", "lemniscate-jacobi"])
def test_rows_are_one_instant_in_both_algorithms(quad_classes, scenario):
    """The two controller FMUs with direct feedthrough, Gauss-Seidel and Jacobi: the position
    controller's error is the plant's position minus the reference of the same row."""
    run = run_scenario(SCENARIOS / f"{scenario}.toml", resolver=quad_classes, in_process=True, plots=False)
    assert run.status == "completed", run.message
    for ax in "xyz":
        e = run.signal(f"controller.e_p_{ax}")
        assert np.array_equal(e, run.signal(f"plant.p_{ax}") - run.signal(f"reference.p_d_{ax}"))
    # the last row (t = stop_time) is complete: the controllers took one more step from it
    assert np.isfinite(run.values[-1]).all()


@pytest.mark.parametrize("algorithm", ["gauss-seidel", "jacobi"])
def test_a_controller_that_computes_ahead_records_the_command_of_its_row(quad_classes, algorithm):
    """QuadController's outputs at t_k are the command for t_k, computed in the step that ends
    there: the plant's row k + 1 is its row k stepped with row k's command, take-off and ground
    contact included; the last row is complete with no extra step."""
    run = run_scenario(SCENARIOS / "lemniscate.toml", resolver=quad_classes, in_process=True, plots=False,
                       algorithm=algorithm)
    assert run.status == "completed", run.message
    s = run.signal
    names = [f"plant.{n}" for n in ("p_x", "p_y", "p_z", "v_x", "v_y", "v_z", "q_1", "q_2", "q_3",
                                    "q_4", "w_x", "w_y", "w_z", "on_ground")]
    plant = QuadrotorPlant(ground=True)
    for k in (0, 449, 450, 451, 599, 600, 1200, 1210, len(run.time) - 2):
        plant.set_state([float(s(n)[k]) for n in names])
        plant.step(run.step_size, float(s("controller.T")[k]), tuple(float(s(f"controller.tau_{a}")[k]) for a in "xyz"))
        assert plant.state()[:14] == [float(s(n)[k + 1]) for n in names], k
    assert np.isfinite(run.values[-1]).all()


def test_armed_start_at_yaw_200_deg_takes_the_short_way(quad_fmus):
    """The sign latch (65) is taken at the first sample, from the q_d the position controller
    sends then: a start at yaw 201 deg with psi_d = 200 deg does not spin."""
    run = run_scenario(SCENARIOS / "armed-yaw-200.toml", resolver=quad_fmus, plots=False)
    assert run.status == "completed", run.message
    assert run.passed, [(c.name, c.value) for c in run.criteria if not c.passed]
    assert np.max(np.abs(run.signal("plant.w_z"))) < 1.0
    assert np.all(run.signal("controller.sigma") == 1.0)
