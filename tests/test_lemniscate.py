"""End to end: the paper's lemniscate through its FMUs, and the FMU interface contract."""
import json
import subprocess
import textwrap
import sys
from pathlib import Path

import numpy as np
import pytest

from quadfmu.fmus import build, interface
from quadfmu.orchestrator import run_scenario

pytestmark = pytest.mark.slow

ROOT = Path(__file__).resolve().parent.parent
LEMNISCATE = ROOT / "scenarios" / "lemniscate.toml"


@pytest.fixture(scope="session")
def fresh_fmus(tmp_path_factory):
    """The FMUs built from scratch into an empty cache: the build is part of what is tested."""
    return build.ensure_built(tmp_path_factory.mktemp("fmu-cache"))


@pytest.fixture(scope="session")
def fmi_run(fresh_fmus):
    return run_scenario(LEMNISCATE, resolver=fresh_fmus, plots=False)


@pytest.fixture(scope="session")
def inproc_run():
    """The same run with the slave classes called in-process: bit-identical to the FMI run
    (test below), and quick to repeat (the mutation check, tests/mutation.py, uses it)."""
    return run_scenario(LEMNISCATE, resolver=build.slave_classes(), in_process=True, plots=False)


@pytest.mark.parametrize("run_fixture", ["fmi_run", "inproc_run"], ids=["fmi", "in-process"])
def test_lemniscate_meets_every_criterion(run_fixture, request):
    run = request.getfixturevalue(run_fixture)
    assert run.status == "completed", run.message
    failed = [f"{c.name} ({c.value:.3g})" for c in run.criteria if not c.passed]
    assert not failed
    rmse = run.metrics["rmse_m"].value
    print("RMSE per axis [m]:", rmse, "settle after take-over [s]:", run.metrics["settle_takeoff_s"].value)


def test_fmi_and_in_process_runs_are_bit_identical(fmi_run, inproc_run):
    """The FMI layer moves values without changing them: same code, same numbers."""
    assert inproc_run.names == fmi_run.names
    assert np.array_equal(inproc_run.values, fmi_run.values)


def test_thrust_and_usat_bounds_hold_at_every_step(inproc_run):
    """(41), (48): ||u_sat|| <= k_min, so the thrust (32) the law demands stays in [0, T_max]
    wherever k_min > 0; only where the reference itself asks for more than T_max (k_min = 0,
    the filtered jump onto the curve at 12 s) does the command saturate at T_max."""
    run = inproc_run
    assert run.status == "completed", run.message
    T = run.signal("controller.T")
    demand = run.signal("controller.T_demand")
    u = run.signal("controller.u_sat_norm")
    k = run.signal("controller.k_min")
    t = run.time
    assert np.all(u <= k * (1 + 1e-12))
    feasible = k > 0.0
    assert demand.min() >= 0.0
    assert demand[feasible].max() <= 6.5
    assert np.array_equal(T, np.minimum(demand, 6.5))
    clamped = t[demand > 6.5]
    print(f"thrust clamped at {len(clamped)} samples, {clamped.min():.2f} s to {clamped.max():.2f} s")
    assert not feasible[demand > 6.5].any()
    assert 12.0 <= clamped.min() and clamped.max() < 12.5


def test_tracking_error_decays_as_an_exact_model_implies(inproc_run):
    """Theorem 4 with an exact model and no noise: the error decays. The second lap is flown
    at least ten times more precisely than the first (RMSE per axis), and the error at the end
    is below 0.1 mm."""
    run = inproc_run
    assert run.status == "completed", run.message
    t = run.time
    e = np.column_stack([run.signal(f"plant.p_{a}") - run.signal(f"reference.p_d_{a}") for a in "xyz"])
    lap = 64.0 / 3.0
    first = (t >= 12.0) & (t < 12.0 + lap)
    second = (t >= 12.0 + lap) & (t <= 12.0 + 2 * lap + 1e-9)
    rmse1 = np.sqrt((e[first] ** 2).mean(axis=0))
    rmse2 = np.sqrt((e[second] ** 2).mean(axis=0))
    final = np.linalg.norm(e[-1])
    print(f"RMSE per axis, lap 1: {rmse1}, lap 2: {rmse2} (ratio {rmse2 / rmse1}); final ||e_p|| {final:.3g} m")
    assert np.all(rmse2 <= 0.1 * rmse1)
    assert final < 1e-4


def test_vehicle_rests_on_the_ground_until_take_off(fmi_run):
    t = fmi_run.time
    z = fmi_run.signal("plant.p_z")
    on_ground = fmi_run.signal("plant.on_ground")
    before = t < 4.5 - 1e-9
    assert np.all(z[before] == 0.0) and np.all(on_ground[before] == 1.0)
    assert z[-1] < -0.5


def test_interface_doc_is_current():
    assert (ROOT / "docs" / "interface.md").read_text() == interface.markdown()


def test_every_variable_documents_its_unit():
    for name, cls in build.slave_classes().items():
        _, rows = interface.rows(cls)
        missing = [r[0] for r in rows if not r[5]]
        assert not missing, f"{name}: no [unit] in the description of {missing}"


def _cli(*args, cwd=ROOT):
    return subprocess.run([sys.executable, "-m", "quadfmu", *args], cwd=cwd,
                          capture_output=True, text=True, timeout=300)


def _extending(tmp_path, text: str):
    """A scenario file that flies the lemniscate with the changes in ``text``."""
    scenario = tmp_path / "changed.toml"
    scenario.write_text(f"extends = {str(LEMNISCATE)!r}\n" + text)
    return scenario


@pytest.mark.parametrize("fmu, parameters, name", [
    ("controller", "m = -0.55", "'m'"),
    ("controller", "J_xx = -2.2e-3", "'J' (J_xx, J_yy, J_zz, J_xy, J_xz, J_yz)"),
    ("controller", "q1 = -93.0", "'q1'"),
    ("controller", "eps1 = 1.5", "'eps1'"),
    ("controller", "T_max = 5.0", "'T_max'"),
    ("controller", "horizon = 9", "'horizon'"),
    ("controller", "horizon = -1", "'horizon'"),
    ("controller", "preview = 9", "'preview'"),
    ("controller", "predict_bias = 'measured'", "'predict_bias'"),
    ("controller", "bias_gain = 0.0", "'bias_gain'"),
    ("sequencer", "lead = -1", "'lead'"),
])
def test_physically_invalid_parameters_are_refused_by_name(tmp_path, fmu, parameters, name):
    scenario = _extending(tmp_path, f"[fmus.{fmu}]\nparameters = {{ {parameters} }}\n")
    r = _cli("run", str(scenario), "--out", str(tmp_path / "out"))
    assert r.returncode == 2, r.stdout + r.stderr
    assert "Traceback" not in r.stderr
    assert name in r.stderr
    assert len(r.stderr.strip().splitlines()) == 1


def test_a_diverging_run_stops_says_when_and_keeps_its_results(tmp_path):
    """Without the position controller taking over (no mode switch at 6 s: the sequencer
    keeps only its first switch, to the take-off at 4.5 s), the open-loop climb leaves a
    3 m guard."""
    scenario = _extending(tmp_path, textwrap.dedent("""
        [abort]
        max_abs = 3.0

        [fmus.sequencer]
        parameters = { mode_count = 1, mode_t_2 = 0.0 }
        """))
    r = _cli("run", str(scenario), "--out", str(tmp_path / "out"))
    assert r.returncode == 1
    assert "diverged" in (r.stdout + r.stderr)
    metrics = json.loads((tmp_path / "out" / "metrics.json").read_text())
    assert metrics["status"] == "diverged"
    rows = (tmp_path / "out" / "timeseries.csv").read_text().splitlines()
    assert 100 < len(rows) < 5468
