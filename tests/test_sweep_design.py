"""The sweep's design: the grammar of axes, the draws, the design points, and the checks
against the scenario and the model descriptions (no FMU runs here)."""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from quadfmu.orchestrator import ScenarioError, read_scenario
from quadfmu.orchestrator.sweep.design import (Design, DesignError, ModelVariable, check_design,
                                               merge_designs, parse_cli_design, parse_file_design,
                                               parse_grid_spec, parse_sample_spec,
                                               read_model_variables)

SCENARIOS = Path(__file__).parent / "sweep_scenarios"


# --------------------------------------------------------------------------- grammar


def test_linear_range_is_evenly_spaced_with_exact_ends():
    v = parse_grid_spec("0.44:0.66:12", "w")
    assert len(v) == 12 and v[0] == 0.44 and v[-1] == 0.66
    np.testing.assert_allclose(np.diff(v), (0.66 - 0.44) / 11, rtol=1e-12)


def test_log_range_has_a_constant_ratio():
    v = parse_grid_spec("log:1e-3:1e-1:5", "w")
    assert v[0] == 1e-3 and v[-1] == 1e-1
    np.testing.assert_allclose(np.array(v[1:]) / np.array(v[:-1]), 10 ** 0.5, rtol=1e-12)
    neg = parse_grid_spec("log:-1:-100:3", "w")
    np.testing.assert_allclose(neg, [-1, -10, -100], rtol=1e-12)


def test_lists_and_single_values_keep_their_types():
    assert parse_grid_spec("[0.5, 0.55,0.6]", "w") == (0.5, 0.55, 0.6)
    assert parse_grid_spec("[ours,componentwise]", "w") == ("ours", "componentwise")
    assert parse_grid_spec("[true,false]", "w") == (True, False)
    assert parse_grid_spec("[2, 4, 8]", "w") == (2, 4, 8)
    assert parse_grid_spec("'a:b'", "w") == ("a:b",)
    assert parse_grid_spec("[\"x, y\", z]", "w") == ("x, y", "z")
    assert parse_grid_spec("0.6", "w") == (0.6,)
    assert parse_grid_spec([1, 2], "w") == (1, 2)        # a TOML array


@pytest.mark.parametrize("spec, needle", [
    ("0.44:0.66:0", "empty range"),
    ("0.44:0.66:-3", "empty range"),
    ("1:1:3", "empty range"),
    ("[]", "empty range"),
    ("0.4:0.6:2.5", "whole number"),
    ("0.4:0.6", "expected FROM:TO:N"),
    ("0.4:0.6:1", "one point cannot span"),
    ("log:-1:1:3", "one sign"),
    ("log:0:1:3", "one sign"),
    ("[1, a]", "mixes"),
    ("[1, 1.0]", "appears twice"),
    ("[nan]", "finite"),
    ("a b", "not a number"),
])
def test_bad_grid_specs_name_the_item(spec, needle):
    with pytest.raises(DesignError) as e:
        parse_cli_design(grid=[f"plant.m={spec}"])
    msg = str(e.value)
    assert msg.startswith(f"--grid plant.m={spec}: ") and needle in msg and "\n" not in msg


@pytest.mark.parametrize("spec, needle", [
    ("uniform(1, 0)", "lo < hi"),
    ("uniform(1, 1)", "lo < hi"),
    ("normal(0, -1)", "sigma > 0"),
    ("normal(0, 0)", "sigma > 0"),
    ("normal(0)", "takes 2 arguments"),
    ("loguniform(0, 1)", "one sign"),
    ("uniform(a, 1)", "must be a number"),
    ("gamma(1, 2)", "unknown distribution"),
    ("choice()", "empty range"),
    ("choice(1, 1)", "appears twice"),
    ("1.5", "expected a distribution"),
])
def test_bad_distributions_name_the_item(spec, needle):
    with pytest.raises(DesignError) as e:
        parse_cli_design(sample=[f"plant.b_x={spec}"])
    assert str(e.value).startswith(f"--sample plant.b_x={spec}: ") and needle in str(e.value)


@pytest.mark.parametrize("item", ["plant", "=1", ".m=1", "plant.=1", "plantm"])
def test_bad_names_are_refused(item):
    with pytest.raises(DesignError):
        parse_cli_design(grid=[item])


def test_distributions_parse():
    assert parse_sample_spec("uniform(-1, 1)", "w") == ("uniform", (-1.0, 1.0))
    assert parse_sample_spec("normal(0.55,0.01)", "w") == ("normal", (0.55, 0.01))
    assert parse_sample_spec("choice(ours, componentwise)", "w") == ("choice", ("ours", "componentwise"))


# --------------------------------------------------------------------------- draws and points


def test_draws_are_reproducible_per_axis_and_prefix_stable():
    def draws(samples, seed, extra=()):
        d = parse_cli_design(sample=["a.x=uniform(-1, 1)", *extra], samples=samples, seed=seed)
        return d.draws()

    a = draws(50, 7)
    assert a == draws(50, 7)                                   # same seed, same values
    assert a["a.x"] != draws(50, 8)["a.x"]                     # another seed, other values
    assert draws(20, 7)["a.x"] == a["a.x"][:20]                # more samples keep the first ones
    assert draws(50, 7, ["b.y=normal(0, 1)"])["a.x"] == a["a.x"]   # another axis changes nothing


def test_two_random_axes_draw_independent_streams():
    """Each axis has its own stream, seeded by the seed and its name: two axes of one
    distribution do not draw the same values, their draws are uncorrelated, and an axis's
    values depend on its name (a stream seeded by the seed alone fails all three)."""
    n = 4000
    d = parse_cli_design(sample=["a.x=uniform(0, 1)", "a.y=uniform(0, 1)"], samples=n, seed=7)
    x, y = (np.array(v) for v in d.draws().values())
    assert not np.any(x == y)
    # the correlation of independent draws: about normal(0, 1/sqrt(n)); 4 standard errors
    assert abs(np.corrcoef(x, y)[0, 1]) < 4 / math.sqrt(n)
    # nor shifted copies of one stream (the first lags)
    for lag in range(1, 4):
        assert abs(np.corrcoef(x[lag:], y[:-lag])[0, 1]) < 4 / math.sqrt(n)
        assert abs(np.corrcoef(y[lag:], x[:-lag])[0, 1]) < 4 / math.sqrt(n)
    alone = parse_cli_design(sample=["a.z=uniform(0, 1)"], samples=n, seed=7).draws()["a.z"]
    assert not np.any(np.array(alone) == x) and not np.any(np.array(alone) == y)


def test_the_points_carry_the_designs_draws_and_the_grid_varies_its_first_axis_slowest():
    d = parse_cli_design(grid=["a.m=[1, 2, 3]", "a.k=[p, q]"],
                         sample=["a.b=uniform(0, 1)", "a.c=normal(5, 1)"], samples=3, seed=2)
    draws = d.draws()
    pts = d.points()
    expected = []
    for m in (1, 2, 3):                  # first axis slowest, then the second, then the draws
        for k in ("p", "q"):
            for i in range(3):
                expected.append((m, k, i))
    assert [(p.value("a.m"), p.value("a.k"), p.sample) for p in pts] == expected
    for p in pts:
        assert p.value("a.b") == draws["a.b"][p.sample] and p.value("a.c") == draws["a.c"][p.sample]
    # without random axes: the grid alone, in the same order
    g = parse_cli_design(grid=["a.m=[1, 2, 3]", "a.k=[p, q]", "a.j=[0.5, 0.25]"]).points()
    assert [tuple(v for _, v in p.values) for p in g] == [
        (m, k, j) for m in (1, 2, 3) for k in ("p", "q") for j in (0.5, 0.25)]
    assert all(p.sample is None for p in g)


def test_draws_follow_their_distributions():
    d = parse_cli_design(sample=["a.u=uniform(-1, 3)", "a.n=normal(2, 0.5)",
                                 "a.l=loguniform(1e-3, 1e-1)", "a.c=choice(p, q, r)"],
                         samples=4000, seed=3)
    x = d.draws()
    u, n, lg = np.array(x["a.u"]), np.array(x["a.n"]), np.log10(x["a.l"])
    assert u.min() >= -1 and u.max() < 3
    # means within 4 standard errors of the distributions' means
    assert abs(u.mean() - 1.0) < 4 * (4 / math.sqrt(12)) / math.sqrt(4000)
    assert abs(n.mean() - 2.0) < 4 * 0.5 / math.sqrt(4000)
    assert abs(n.std() - 0.5) < 0.05
    assert lg.min() >= -3 and lg.max() <= -1 and abs(lg.mean() + 2) < 4 * (2 / math.sqrt(12)) / math.sqrt(4000)
    counts = {k: x["a.c"].count(k) for k in "pqr"}
    assert set(x["a.c"]) == {"p", "q", "r"} and all(abs(c - 4000 / 3) < 150 for c in counts.values())


def test_a_loguniform_axis_over_a_negative_range_draws_negative_values_uniform_in_log():
    """loguniform(lo, hi) with lo < hi < 0: every draw in [lo, hi], and log10(-x) uniform
    between log10(-hi) and log10(-lo) (its mean within 4 standard errors)."""
    x = np.array(parse_cli_design(sample=["a.l=loguniform(-0.1, -0.001)"], samples=4000, seed=3).draws()["a.l"])
    assert x.max() < 0 and x.min() >= -0.1 and x.max() <= -0.001
    lg = np.log10(-x)
    assert abs(lg.mean() + 2) < 4 * (2 / math.sqrt(12)) / math.sqrt(4000)


def test_grid_by_samples_crosses_every_grid_point_with_the_same_draws():
    d = parse_cli_design(grid=["a.m=[1,2,3]", "a.k=[true,false]"], sample=["a.b=uniform(0, 1)"],
                         samples=4, seed=5, tie=["c.m=a.m"])
    pts = d.points()
    assert len(pts) == d.n_points == 3 * 2 * 4
    assert len({p.run_id for p in pts}) == len(pts)
    by_sample: dict[int, set] = {}
    for p in pts:
        by_sample.setdefault(p.sample, set()).add(p.value("a.b"))
        assert p.value("c.m") == p.value("a.m")                    # the tie
        assert p.parameters()["c"] == {"m": p.value("a.m")}
    assert all(len(v) == 1 for v in by_sample.values())              # common random numbers
    assert [p.run_id for p in pts] == [p.run_id for p in d.points()]  # stable ids
    # the ids come from the values, not from the position in the design
    other = parse_cli_design(grid=["a.m=[3,1,2]", "a.k=[false,true]"], sample=["a.b=uniform(0, 1)"],
                             samples=4, seed=5, tie=["c.m=a.m"])
    assert {p.run_id for p in other.points()} == {p.run_id for p in pts}


def test_file_design_and_command_line_merge():
    sc = read_scenario(SCENARIOS / "probe.toml")     # its [sweep] table
    import tomllib
    table = tomllib.loads((SCENARIOS / "probe.toml").read_text())["sweep"]
    fd = parse_file_design(table, sc.file)
    assert [a.name for a in fd.grid] == ["probe.gain", "probe.offset"]   # quoted and dotted keys
    assert fd.samples == 3 and fd.seed == 11 and fd.map_axes == ("probe.gain", "probe.offset")
    cli = parse_cli_design(grid=["probe.offset=[1]"], sample=["probe.gain=uniform(0, 1)"], seed=2)
    m = merge_designs(fd, cli)
    assert [a.name for a in m.grid] == ["probe.offset"] and m.grid[0].values == (1,)
    assert [a.name for a in m.random] == ["probe.delay_s", "probe.gain"]
    assert m.seed == 2 and m.samples == 3


@pytest.mark.parametrize("table, key", [
    ({"grid": {"probe": {"gain": "1:2:0"}}}, "sweep.grid.probe.gain"),
    ({"sample": {"probe.gain": "normal(0, -1)"}}, "sweep.sample.probe.gain"),
    ({"samples": 0}, "sweep.samples"),
    ({"seed": "x"}, "sweep.seed"),
    ({"grids": {}}, "sweep.grids"),
    ({"tie": {"probe.offset": 1}}, "sweep.tie.probe.offset"),
    ({"map": ["probe.gain"]}, "sweep.map"),
])
def test_bad_file_designs_name_the_key(table, key):
    with pytest.raises(ScenarioError) as e:
        parse_file_design(table, "x.toml")
    assert str(e.value).startswith(f"x.toml: {key}: ")


# --------------------------------------------------------------------------- checks


@pytest.fixture(scope="module")
def probe_vars(sweep_fmus):
    return read_model_variables(sweep_fmus["SweepFxProbe"])


def test_model_description_reader(probe_vars):
    v = probe_vars
    assert (v["gain"].type, v["gain"].causality, v["gain"].variability) == ("Real", "parameter", "fixed")
    assert v["count"].type == "Integer" and v["flag"].type == "Boolean" and v["label"].type == "String"
    assert v["y"].causality == "output"


def _check(design, probe_vars, scenario="probe.toml"):
    sc = read_scenario(SCENARIOS / scenario)
    return check_design(design, sc, lambda variant, key: probe_vars)


@pytest.mark.parametrize("kwargs, needle", [
    (dict(grid=["prob.gain=1:2:3"]), "unknown FMU 'prob'"),
    (dict(grid=["probe.gian=1:2:3"]), "did you mean 'gain'"),
    (dict(grid=["probe.y=1:2:3"]), "is an output"),
    (dict(grid=["probe.count=1:2:3"]), "Integer: expected whole numbers, got 1.5"),
    (dict(grid=["probe.flag=[1, 2]"]), "Boolean"),
    (dict(grid=["probe.label=[1, 2]"]), "String"),
    (dict(sample=["probe.count=uniform(0, 3)"], samples=3), "use choice"),
    (dict(sample=["probe.gain=uniform(0, 3)"]), "need a number of samples"),
    (dict(grid=["probe.gain=[1]"], samples=3), "samples without a random axis"),
    (dict(grid=["probe.gain=[1]"], tie=["probe.offset=probe.fail_at"]), "not an axis"),
    (dict(grid=["probe.gain=[1]", "probe.offset=[1]"], tie=["probe.offset=probe.gain"]), "cannot also be tied"),
    (dict(grid=["probe.gain=[1, 1.5]"], tie=["probe.count=probe.gain"]), "Integer: expected whole numbers, got 1.5"),
    (dict(grid=["variant=[a]"]), "no [variants]"),
    (dict(grid=["probe.gain=[1]"], map_axes="probe.gain,probe.x"), "not an axis"),
    (dict(grid=["probe.gain=[1]"], color="nope"), "unknown metric"),
])
def test_design_is_checked_against_the_model_description(probe_vars, kwargs, needle):
    with pytest.raises(DesignError) as e:
        _check(parse_cli_design(**kwargs), probe_vars)
    assert needle in str(e.value) and "\n" not in str(e.value)


def test_integral_values_are_accepted_for_integers(probe_vars):
    d = _check(parse_cli_design(grid=["probe.count=1:3:3", "probe.flag=[true,false]",
                                      "probe.label=[a,b]"], sample=["probe.exit_code=choice(0, 2)"],
                                samples=2, tie=["probe.fail_at=probe.count"]), probe_vars)
    assert d.n_points == 3 * 2 * 2 * 2


def test_variants_become_an_axis_unless_the_design_chooses(probe_vars):
    d = _check(parse_cli_design(grid=["probe.gain=[1, 2]"]), probe_vars, "probe-variants.toml")
    assert d.grid[0].name == "variant" and d.grid[0].values == ("plain", "shifted")
    assert d.n_points == 4
    d = _check(parse_cli_design(grid=["variant=[shifted]"]), probe_vars, "probe-variants.toml")
    assert d.n_points == 1
    with pytest.raises(DesignError, match="unknown variant 'other'"):
        _check(parse_cli_design(grid=["variant=[shifted, other]"]), probe_vars, "probe-variants.toml")


# --------------------------------------------------------------------------- progress


def test_progress_prints_one_line_per_tenth_without_a_terminal():
    import io
    from quadfmu.orchestrator.sweep.progress import Progress
    buf = io.StringIO()
    p = Progress(100, stream=buf, tty=False)
    for i in range(100):
        p.update(passed=i % 4 != 0)
    p.close()
    lines = buf.getvalue().splitlines()
    assert len(lines) == 10
    assert lines[0].startswith("sweep: 10/100 runs (10%), 3 not passed, ")
    assert lines[-1].startswith("sweep: 100/100 runs (100%), 25 not passed, ")
    assert all("runs/s" in ln and "ETA" in ln for ln in lines)
    buf = io.StringIO()
    p = Progress(3, stream=buf, tty=False)
    for _ in range(3):
        p.update()
    assert [ln.split(" runs")[0] for ln in buf.getvalue().splitlines()] == \
        ["sweep: 1/3", "sweep: 2/3", "sweep: 3/3"]


def test_progress_draws_a_bar_on_a_terminal():
    import io
    from quadfmu.orchestrator.sweep.progress import Progress
    buf = io.StringIO()
    p = Progress(4, stream=buf, tty=True)
    p.REDRAW_S = 0.0
    for _ in range(4):
        p.update()
    p.note("a note")
    p.close()
    out = buf.getvalue()
    assert out.count("\r") >= 4 and "[########################]" in out and "ETA" in out
    assert "a note\n" in out and out.endswith("\n")
