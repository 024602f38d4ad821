"""quadfmu calibrate (report/calibrate.py): least squares of one parameter on the scenario's
calibration claims, and how sharp the fit is."""
from __future__ import annotations

import math
import textwrap
from pathlib import Path
from types import SimpleNamespace

import pytest

from quadfmu.report import calibrate as cal


def test_golden_section_finds_the_minimiser_of_a_unimodal_function():
    for x0 in (0.137, 0.5, 0.79):
        x = cal.golden_section(lambda x: (x - x0) ** 2 + 3.0, 0.0, 1.0, 1e-6)
        assert abs(x - x0) < 1e-6


def test_the_t_quantiles_are_the_tabulated_ones():
    assert cal.t_quantile_975(1)[0] == pytest.approx(12.7062, abs=1e-4)
    assert cal.t_quantile_975(2)[0] == pytest.approx(4.3027, abs=1e-4)


def linear_fit(tmp_path, a, paper):
    """A scenario with two calibration claims on a vector metric, whose 'run' returns the
    metric a_i theta: the least-squares answer is closed-form."""
    path = tmp_path / "s.toml"
    path.write_text(textwrap.dedent(f"""
        [scenario]
        name = "s"
        step_size = 0.1
        stop_time = 1.0
        [fmus.plant]
        fmu = "P"
        [metrics.rmse]
        kind = "rmse"
        signals = ["plant.x", "plant.y"]
        [[claims]]
        name = "x"
        metric = "rmse"
        component = 0
        paper = {paper[0]}
        role = "calibration"
        [[claims]]
        name = "y"
        metric = "rmse"
        component = 1
        paper = {paper[1]}
        role = "calibration"
        [[claims]]
        name = "not a target"
        metric = "rmse"
        paper = [1.0, 1.0]
    """))

    def run(sc):
        theta = sc.fmus["plant"].parameters["k"]
        m = SimpleNamespace(components=[a[0] * theta, a[1] * theta])
        return SimpleNamespace(status="completed", message="", metrics={"rmse": m})
    return cal.Fit(path, ["plant.k"], run)


def test_the_fit_of_a_linear_model_is_the_closed_form_least_squares(tmp_path, capsys):
    a, paper = (0.14, 0.20), (0.0373, 0.0580)
    fit = linear_fit(tmp_path, a, paper)
    assert [t[0] for t in fit.targets] == ["x", "y"]
    res = cal.calibrate(fit, 0.05, 0.8, 7, 1e-6)
    theta = (a[0] * paper[0] + a[1] * paper[1]) / (a[0] ** 2 + a[1] ** 2)
    assert res["theta"] == pytest.approx(theta, abs=1e-6)
    JtJ = a[0] ** 2 + a[1] ** 2
    assert res["J"] == pytest.approx(list(a), rel=1e-6)
    assert res["curvature"] == pytest.approx(2 * JtJ, rel=1e-6)
    S = sum((ai * theta - p) ** 2 for ai, p in zip(a, paper))
    assert res["S"] == pytest.approx(S, rel=1e-6)
    assert res["se"] == pytest.approx(math.sqrt(S / JtJ), rel=1e-5)
    lo, hi = res["ci"]
    assert (lo + hi) / 2 == pytest.approx(res["theta"], abs=1e-12) and hi - lo == pytest.approx(2 * 12.7062 * res["se"], rel=1e-4)
    # at the ends of the 1 mm band the RMS residual is 1 mm above its minimum
    for end in res["mm_band"]:
        r = [ai * end - p for ai, p in zip(a, paper)]
        assert math.sqrt(sum(x * x for x in r) / 2) == pytest.approx(res["rms"] + 1e-3, rel=1e-6)
    assert not res["on_edge"]
    text = "\n".join(cal.report(fit, res))
    assert f"plant.k = {theta:.4f}" in text


def test_a_minimum_beyond_the_range_is_reported_on_the_edge(tmp_path):
    fit = linear_fit(tmp_path, (0.14, 0.20), (0.5, 0.7))      # theta* = 3.5, range ends at 0.8
    assert cal.calibrate(fit, 0.05, 0.8, 5, 1e-4)["on_edge"]


def test_a_scenario_without_calibration_claims_is_refused(tmp_path):
    path = tmp_path / "s.toml"
    path.write_text('[scenario]\nname = "s"\nstep_size = 0.1\nstop_time = 1.0\n[fmus.plant]\nfmu = "P"\n')
    with pytest.raises(ValueError, match="no \\[\\[claims\\]\\] with role"):
        cal.Fit(path, ["plant.k"], lambda sc: None)


@pytest.mark.slow
def test_the_scenarios_drag_is_the_least_squares_value_on_table_2_xy(quad_classes):
    """ardrone-experiment's drag (calibrated with `quadfmu calibrate`): S(theta) of the
    calibration claims is smallest at the scenario's value among theta -+ 0.03, and the vertex
    of the parabola through the three lies within 0.01 1/s of it (the fit's 1 mm band is
    about +-0.012 wide)."""
    from quadfmu.orchestrator import read_scenario, run_scenario

    path = Path(__file__).resolve().parent.parent / "scenarios" / "ardrone-experiment.toml"
    theta0 = read_scenario(path).fmus["plant"].parameters["drag_x"]
    fit = cal.Fit(path, cal.PARAMETERS,
                  lambda sc: run_scenario(sc, resolver=quad_classes, in_process=True, plots=False))
    assert [t[3] for t in fit.targets] == [0.0373, 0.0580]
    h = 0.03
    s_lo, s_0, s_hi = fit.S(theta0 - h), fit.S(theta0), fit.S(theta0 + h)
    assert s_0 < s_lo and s_0 < s_hi
    vertex = theta0 + h / 2 * (s_lo - s_hi) / (s_lo - 2 * s_0 + s_hi)
    assert abs(vertex - theta0) < 0.01


PROBE = Path(__file__).resolve().parent / "sweep_scenarios" / "probe.toml"


def _probe_fit(tmp_path, paper=1.2):
    """The sweep tests' ramp y = offset + gain t with two calibration claims on y(1) and
    max y, both gain at offset 0: the least-squares gain is ``paper``."""
    path = tmp_path / "fit.toml"
    path.write_text(textwrap.dedent(f"""
        extends = "{PROBE}"
        [[claims]]
        name = "final y"
        metric = "final_y"
        paper = {paper}
        role = "calibration"
        [[claims]]
        name = "largest y"
        metric = "max_y"
        paper = {paper}
        role = "calibration"
    """))
    return path


@pytest.mark.parametrize("extra, code, needle", [
    ([], 0, "calibrated probe.gain = 1.2000 on final y, largest y"),
    (["--range", "0.5:1.0"], 1, "the minimum lies on the edge of the range: widen --range"),
    (["--parameter", "probe.fail_at"], 1, "quadfmu calibrate: the run at theta = "),
    (["--range", "a:b"], 2, "quadfmu calibrate: --range 'a:b': expected LO:HI (numbers)"),
    (["--range", "2:1"], 2, "quadfmu calibrate: needs LO < HI, --grid >= 3 and --tol > 0"),
    (["--grid", "2"], 2, "quadfmu calibrate: needs LO < HI, --grid >= 3 and --tol > 0"),
    (["--parameter", "nope.k"], 2, "quadfmu calibrate: --parameter 'nope.k': the scenario has no FMU 'nope'"),
    (["--no-claims"], 2, "no [[claims]] with role = \"calibration\" to fit on"),
])
def test_the_command_line_exit_codes(sweep_fmu_dir, tmp_path, capsys, extra, code, needle):
    """0 for a fit inside the range, 1 for a minimum on its edge or a run that fails (the
    probe refuses to step after fail_at, here set to the fitted value), 2 for bad input, one
    line on stderr before any run. The fit itself is the closed form: gain = 1.2."""
    from quadfmu import cli

    scenario = str(PROBE) if extra == ["--no-claims"] else str(_probe_fit(tmp_path))
    extra = [] if extra == ["--no-claims"] else extra
    if "--parameter" not in extra:
        extra = ["--parameter", "probe.gain", *extra]
    argv = ["calibrate", scenario, "--fmu-dir", str(sweep_fmu_dir), "--range", "0.5:2", "--tol", "1e-4", *extra]
    assert cli.main(argv) == code
    out, err = capsys.readouterr()
    assert needle in (out if code == 0 or "edge" in needle else err), (out, err)
    if code == 2:
        assert err.count("\n") == 1 and "theta =" not in out, (out, err)
    if code == 0:
        theta = float(out.split("calibrated probe.gain = ")[1].split()[0])
        assert abs(theta - 1.2) < 1e-4
