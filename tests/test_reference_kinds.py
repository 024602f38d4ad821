"""The reference kinds beyond the paper's (circle, helix, yaw step and ramp, waypoints,
table) and the governor: the raw references are the curves they name, their analytic
derivatives agree with finite differences, the filter keeps them C^4, and the governor's
retimed curve keeps the acceleration bound it promises."""
import math

import numpy as np
import pytest

from quadfmu.controllers.reference import (GOVERNED_KINDS, ReferenceGenerator, TimeLaw,
                                           load_table, parse_waypoints)
from quadfmu.plant.validation import ParameterError
from tests.test_reference import higher_derivatives, run

G = 9.81
A_PAPER = 6.5 / 0.55            # T_max / m of the paper's vehicle, m/s^2

CIRCLE = dict(kind="circle", p0=(2.0, 0.0, -1.0), centre=(0.0, 0.0, -1.0), radius=2.0,
              omega=1.9, turns=3.0, t_start=1.0)


def fd_errors(gen, times, h=1e-4):
    """For each derivative k of p_d (1..4) and of psi_d (1..2): the largest |central
    difference of derivative k-1 - derivative k| over ``times``, relative to the largest
    |derivative k| there."""
    out = {}
    rows = [(np.array(gen.raw(t - h)), np.array(gen.raw(t)), np.array(gen.raw(t + h))) for t in times]
    for k in range(1, 5):
        scale = max(np.max(np.abs(m[3 * k:3 * k + 3])) for _, m, _ in rows) + 1e-300
        err = max(np.max(np.abs((hi[3 * (k - 1):3 * k] - lo[3 * (k - 1):3 * k]) / (2 * h)
                                - m[3 * k:3 * k + 3])) for lo, m, hi in rows)
        out[("p", k)] = err / scale
    for k in (1, 2):
        scale = max(abs(m[15 + k]) for _, m, _ in rows) + 1e-300
        err = max(abs((hi[14 + k] - lo[14 + k]) / (2 * h) - m[15 + k]) for lo, m, hi in rows)
        out[("psi", k)] = err / scale
    return out


def interior(t0, t1, breaks, n=400, margin=1e-3, seed=0):
    """Random times in (t0, t1) at least ``margin`` away from every break."""
    rng = np.random.default_rng(seed)
    ts = rng.uniform(t0, t1, 4 * n)
    keep = [t for t in ts if all(abs(t - b) > margin for b in breaks)]
    return keep[:n]


# ------------------------------------------------------ raw analytic derivatives
RAW_CASES = {
    "circle, fixed yaw": dict(CIRCLE, omega=0.8),
    "circle, heading, clockwise": dict(CIRCLE, omega=-1.3, yaw_mode="heading", psi0=2.0),
    "helix, heading": dict(kind="helix", p0=(1.0, 0.0, -1.0), radius=1.0, omega=0.6,
                           climb_rate=0.2, turns=2.0, yaw_mode="heading", t_start=0.5),
    "yaw ramp": dict(kind="yaw_ramp", psi0=0.3, psi1=-5.0, yaw_rate=0.7, t_start=0.5),
    "governed circle (ramps and hold)": dict(CIRCLE, governor=True, yaw_mode="heading"),
    "governed helix": dict(kind="helix", p0=(1.0, 0.0, -1.0), radius=1.0, omega=3.0,
                           climb_rate=0.5, turns=2.0, t_start=0.5, governor=True,
                           yaw_mode="heading"),
    "governed lemniscate": dict(kind="lemniscate", p0=(-0.7, -1.2, -1.0833333333333333),
                                t_start=1.0, laps=1.0, governor=True, governor_ramp=2.0),
}


@pytest.mark.parametrize("case", RAW_CASES)
def test_raw_derivatives_are_exact(case):
    """Each analytic derivative (p_d up to the 4th, psi_d up to the 2nd) equals the central
    difference of the one below it, to the O(h^2) truncation error of the difference
    (h = 1e-4 s: relative 1e-6 is far below any missing chain-rule term, which would be of
    relative size s'/s ~ 0.1 or more on the governor's ramps)."""
    gen = ReferenceGenerator(**RAW_CASES[case], filtered=False)
    t1 = gen.t_end if hasattr(gen, "t_end") else gen._breaks[-1]
    breaks = list(gen._breaks)
    if gen.governor:
        law = gen._funs[1].law
        breaks += [gen.t_start + law.ramp, gen.t_start + law.ramp + law.hold]
        assert law.ramp > 0 and law.hold > 0
    errors = fd_errors(gen, interior(gen._breaks[0], t1, breaks))
    for key, rel in errors.items():
        if key == ("psi", 2) and case in ("yaw ramp",):
            continue                  # psi'' = 0 on a ramp: nothing to compare
        assert rel < 1e-6, (key, rel)


def test_raw_circle_is_the_circle():
    gen = ReferenceGenerator(**dict(CIRCLE, omega=0.8, yaw_mode="heading", psi0=0.0), filtered=False)
    period = 2 * math.pi / 0.8
    assert gen.t_end == pytest.approx(1.0 + 3 * period)
    for t in np.linspace(1.0, gen.t_end, 200, endpoint=False):
        r = gen.raw(t)
        assert math.hypot(r[0], r[1]) == pytest.approx(2.0, abs=1e-12) and r[2] == -1.0
        # omega > 0 turns from x towards y; the heading is the direction of the velocity
        assert (r[0] * r[4] - r[1] * r[3]) > 0
        assert math.cos(r[15] - math.atan2(r[4], r[3])) == pytest.approx(1.0, abs=1e-12)
    assert gen.raw(1.0)[15] == pytest.approx(math.pi / 2)     # within pi of psi0 = 0
    end = np.array(gen.raw(gen.t_end + 1.0))
    assert np.allclose(end[:3], (2.0, 0.0, -1.0), atol=1e-12) and np.all(end[3:15] == 0.0)
    assert end[15] == pytest.approx(math.pi / 2 + 3 * 2 * math.pi)
    assert gen.raw(0.999)[:3] == (2.0, 0.0, -1.0)


def test_heading_yaw_starts_on_the_branch_of_psi0():
    for psi0 in (-7.0, 0.0, 3.0, 20.0):
        gen = ReferenceGenerator(**dict(CIRCLE, yaw_mode="heading", psi0=psi0), filtered=False)
        assert abs(gen.raw(1.0)[15] - psi0) <= math.pi


def test_helix_climbs_and_a_circle_does_not():
    gen = ReferenceGenerator(kind="helix", p0=(1.0, 0.0, -1.0), radius=1.0, omega=0.6,
                             climb_rate=0.2, turns=2.0, t_start=0.5, filtered=False)
    for t in np.linspace(0.5, gen.t_end, 50, endpoint=False):
        assert gen.raw(t)[2] == pytest.approx(-1.0 - 0.2 * (t - 0.5), abs=1e-12)
        assert gen.raw(t)[5] == -0.2
    with pytest.raises(ParameterError) as info:
        ReferenceGenerator(kind="circle", climb_rate=0.1)
    assert info.value.name == "climb_rate"


def test_yaw_step_goes_through_the_same_filter_as_a_position_step():
    """The filter is linear and the same on every axis: a yaw step psi0 -> psi1 gives, on the
    yaw, exactly what a position step p0_x = psi0 -> p1_x = psi1 gives on x; the position
    stays at p0 with zero derivatives."""
    yaw = ReferenceGenerator(kind="yaw_step", p0=(0.5, -1.0, -2.0), psi0=0.2, psi1=3.3, t_step=0.3)
    pos = ReferenceGenerator(kind="step", p0=(0.2, 0.0, 0.0), p1=(3.3, 0.0, 0.0), t_step=0.3)
    _, oy, _ = run(yaw, 0.01, 3.0)
    _, op, _ = run(pos, 0.01, 3.0)
    assert np.array_equal(oy[:, 15:18], op[:, 0:9:3])
    assert np.all(oy[:, :3] == (0.5, -1.0, -2.0)) and np.all(oy[:, 3:15] == 0.0)
    assert oy[-1, 15] == pytest.approx(3.3, abs=1e-6)


def test_yaw_ramp_turns_at_its_rate_to_psi1_and_holds():
    gen = ReferenceGenerator(kind="yaw_ramp", p0=(0.0, 0.0, -1.0), psi0=1.0, psi1=-2.5,
                             yaw_rate=0.7, t_start=2.0, filtered=False)
    t_end = 2.0 + 3.5 / 0.7
    for t in np.linspace(2.0, t_end - 1e-9, 30):
        r = gen.raw(t)
        assert r[15] == pytest.approx(1.0 - 0.7 * (t - 2.0), abs=1e-12) and r[16] == -0.7
        assert r[:3] == (0.0, 0.0, -1.0)
    assert gen.raw(t_end + 0.1)[15:] == (-2.5, 0.0, 0.0)
    assert gen.raw(1.9)[15:] == (1.0, 0.0, 0.0)


# ----------------------------------------------------------------- waypoints
def test_waypoints_are_reached_at_their_times_along_straight_legs():
    wps = [(2.0, 0.0, -1.0, 0.0), (2.0, 2.0, -1.5, 1.5), (0.0, 0.0, -1.0, -1.0)]
    text = "; ".join(" ".join(map(str, w)) for w in wps)
    gen = ReferenceGenerator(kind="waypoints", p0=(0.0, 0.0, -1.0), psi0=0.0, waypoints=text,
                             waypoint_times="3, 5.5, 9", t_start=1.0, filtered=False)
    for t, w in zip((3.0, 5.5, 9.0), wps):
        r = gen.raw(t)
        assert np.allclose(r[:3], w[:3], atol=1e-12) and r[15] == pytest.approx(w[3], abs=1e-12)
    r = gen.raw(4.25)            # half way along leg 2, at its constant velocity
    assert np.allclose(r[:3], (2.0, 1.0, -1.25)) and np.allclose(r[3:6], (0.0, 0.8, -0.2))
    assert r[15] == pytest.approx(0.75) and r[16] == pytest.approx(0.6)
    assert np.all(np.array(r[6:15]) == 0.0)
    assert gen.raw(0.5)[:3] == (0.0, 0.0, -1.0) and gen.raw(12.0)[:3] == (0.0, 0.0, -1.0)


def test_waypoint_legs_without_times_take_distance_over_speed_or_yaw_over_yaw_rate():
    gen = ReferenceGenerator(kind="waypoints", p0=(0.0, 0.0, -1.0), psi0=0.0,
                             waypoints="3 4 -1 0; 3 4 -1 2", speed=2.0, yaw_rate=0.5,
                             t_start=1.0, filtered=False)
    assert gen._breaks == (1.0, 1.0 + 5.0 / 2.0, 1.0 + 2.5 + 2.0 / 0.5)
    assert math.hypot(*gen.raw(2.0)[3:6]) == pytest.approx(2.0)
    gen3 = ReferenceGenerator(kind="waypoints", psi0=0.4, waypoints="0 0 -2", filtered=False,
                              p0=(0.0, 0.0, -1.0), speed=0.5, t_start=0.0)
    assert gen3.raw(2.0)[:3] == (0.0, 0.0, -2.0) and gen3.raw(1.0)[15] == 0.4


@pytest.mark.parametrize("kwargs, name, text", [
    (dict(waypoints=""), "waypoints", "needs at least one point"),
    (dict(waypoints="1 2"), "waypoints", "point 1 has 2 numbers"),
    (dict(waypoints="1 2 3; 1 2 3 4"), "waypoints", "give psi for every point or for none"),
    (dict(waypoints="1 2 x"), "waypoints", "'x' is not a number"),
    (dict(waypoints="1 2 nan"), "waypoints", "not finite"),
    (dict(waypoints="1 2 3; 4 5 6", waypoint_times="2"), "waypoint_times", "1 times for 2"),
    (dict(waypoints="1 2 3; 4 5 6", waypoint_times="3 3"), "waypoint_times", "is not after"),
    (dict(waypoints="1 2 3", waypoint_times="0.5"), "waypoint_times", "is not after t_start"),
    (dict(waypoints="1 2 3", speed=0.0), "speed", "> 0"),
])
def test_waypoint_errors_name_the_parameter(kwargs, name, text):
    with pytest.raises(ParameterError) as info:
        ReferenceGenerator(kind="waypoints", t_start=1.0, **kwargs)
    assert info.value.name == name and text in str(info.value)
    assert "\n" not in str(info.value)


# ---------------------------------------------------------------------- table
def write(tmp_path, text, name="traj.csv"):
    p = tmp_path / name
    p.write_text(text)
    return p


def test_table_is_interpolated_linearly_between_its_rows(tmp_path):
    p = write(tmp_path, "# comment\n\npsi, z ,t,x,y\n0.5,-1,1,0,0\n1.5,-2,3,2,4\n-0.5,-2,4,2,4\n")
    gen = ReferenceGenerator(kind="table", table_file=str(p), p0=(9.0, 9.0, -9.0), psi0=7.0,
                             filtered=False)
    assert gen.raw(0.5)[:3] == (9.0, 9.0, -9.0) and gen.raw(0.5)[15] == 7.0   # p0 before
    assert np.allclose(gen.raw(1.0)[:3], (0, 0, -1)) and gen.raw(1.0)[15] == 0.5
    r = gen.raw(2.5)
    assert np.allclose(r[:3], (1.5, 3.0, -1.75)) and np.allclose(r[3:6], (1.0, 2.0, -0.5))
    assert r[15] == pytest.approx(1.25) and r[16] == pytest.approx(0.5)
    assert gen.raw(3.5)[15] == pytest.approx(0.5) and gen.raw(3.5)[16] == pytest.approx(-2.0)
    assert gen.raw(10.0)[:3] == (2.0, 4.0, -2.0) and gen.raw(10.0)[15:] == (-0.5, 0.0, 0.0)
    # without a psi column the yaw stays psi0; a file: URI is a path
    q = write(tmp_path, "t,x,y,z\n0,0,0,-1\n2,2,0,-1\n", "noyaw.csv")
    gen = ReferenceGenerator(kind="table", table_file=q.as_uri(), psi0=0.3, filtered=False)
    assert gen.raw(1.0)[0] == pytest.approx(1.0) and gen.raw(1.0)[15] == 0.3


@pytest.mark.parametrize("text, where", [
    ("t,x,y\n0,0,0\n", "line 1: no column 'z'"),
    ("t,x,y,z,yaw\n0,0,0,0,0\n", "line 1: unknown column 'yaw'"),
    ("t,x,y,z,x\n0,0,0,0,0\n", "line 1: column 'x' appears twice"),
    ("t,x,y,z\n0,0,0,0\n1,0,0\n", "line 3: 3 values for the 4 columns"),
    ("t,x,y,z\n0,0,0,0\n1,0,abc,0\n", "line 3: y = 'abc' is not a number"),
    ("t,x,y,z\n0,0,0,0\n1,0,inf,0\n", "line 3: y = 'inf' is not finite"),
    ("t,x,y,z\n0,0,0,0\n\n# c\n0,1,0,0\n", "line 5: time 0 s does not increase (line 2 has 0 s)"),
    ("t,x,y,z\n", "no data rows after the header (line 1)"),
    ("# only a comment\n", "no header line"),
])
def test_table_errors_name_the_file_and_the_line(tmp_path, text, where):
    p = write(tmp_path, text)
    with pytest.raises(ParameterError) as info:
        load_table(str(p))
    assert info.value.name == "table_file"
    assert str(info.value).startswith(f"parameter 'table_file': {p}: {where}")
    assert "\n" not in str(info.value)


def test_missing_table_and_table_without_a_file(tmp_path):
    for path, text in ((tmp_path / "nope.csv", "file not found"), (tmp_path, "is a folder"),
                       ("", "needs the CSV file")):
        with pytest.raises(ParameterError) as info:
            ReferenceGenerator(kind="table", table_file=str(path))
        assert info.value.name == "table_file" and text in str(info.value)


# ------------------------------------------------------ filtered: C^4 for every kind
def filtered_consistency(gen, h, t_end, jumps=()):
    """The filtered outputs on the grid: derivative k equals the central difference of
    derivative k-1 within h^2/6 sup|f'''| (the sup from the filter's own y^(5), y^(6) via
    its ODE, factor 1.5 for the variation between grid points) plus the RK4 and rounding
    allowances (see test_reference.filtered_fd_errors). Where the raw reference jumps
    (``jumps``) y^(6) has an impulse and the bound for the snap does not apply next to it."""
    ts, outs, states = run(gen, h, t_end)
    n = gen.order
    hd = higher_derivatives(gen, ts, states)
    near = np.zeros(len(ts), dtype=bool)
    for tj in jumps:
        near |= np.abs(ts - tj) <= 1.5 * h

    def deriv(ax, k):
        return states[:, 1 + ax * n + k] if k < 5 else hd[:, ax, k - 5]

    for ax in range(4):
        for k in range(1, (4 if ax < 3 else 2) + 1):
            f, df = deriv(ax, k - 1), deriv(ax, k)
            fd = (f[2:] - f[:-2]) / (2 * h)
            d3 = np.abs(deriv(ax, k + 2))
            sup = np.maximum(np.maximum(d3[2:], d3[:-2]), d3[1:-1])
            rk4 = (gen.w_n * h / gen.substeps) ** 4 / 120 * np.max(np.abs(df))
            bound = 1.5 * h * h / 6.0 * sup + rk4 + 1e-14 * np.max(np.abs(f)) / h + 1e-12
            ok = np.abs(fd - df[1:-1]) <= bound
            if k == 4:
                ok |= near[1:-1]
            assert ok.all(), (ax, k)
    return ts, outs


# (kwargs, end of the run): each run covers the start, a stretch of the kind and its end
FILTERED_CASES = {
    "circle": (dict(CIRCLE, omega=2.5, turns=1.0, yaw_mode="heading", psi0=1.5), 5.0, ()),
    "helix": (dict(kind="helix", p0=(1.0, 0.0, -1.0), radius=1.0, omega=3.0, climb_rate=0.5,
                   turns=0.5, t_start=0.5), 3.0, ()),
    "yaw ramp": (dict(kind="yaw_ramp", psi1=2.0, yaw_rate=1.0, t_start=0.5), 3.5, ()),
    "yaw step": (dict(kind="yaw_step", psi1=2.0, t_step=0.5005), 2.0, (0.5005,)),
    "waypoints": (dict(kind="waypoints", p0=(0.0, 0.0, -1.0), waypoints="1 0 -1 0; 1 1 -1.5 1",
                       speed=1.0, t_start=0.5), 4.0, ()),
    "governed circle": (dict(CIRCLE, omega=3.0, turns=1.0, governor=True, governor_ramp=1.0),
                        6.0, ()),
}


@pytest.mark.parametrize("case", FILTERED_CASES)
def test_filtered_reference_is_C4_for_every_kind(case):
    """At h = 1 ms the RK4 error of the filter states, relative (w_n h_s)^4 ~ 1e-10, is far
    below the O(h^2) truncation error of the differences that the bound allows for."""
    kwargs, t_end, jumps = FILTERED_CASES[case]
    filtered_consistency(ReferenceGenerator(**kwargs), 1e-3, t_end, jumps)


def test_filtered_table_is_C4(tmp_path):
    rows = "\n".join(f"{t},{math.sin(t)},{0.5 * t},-1,{0.1 * t}" for t in np.arange(0.0, 4.01, 0.5))
    p = write(tmp_path, "t,x,y,z,psi\n" + rows + "\n")
    gen = ReferenceGenerator(kind="table", table_file=str(p), p0=(0.0, 0.0, -1.0), psi0=0.0)
    ts, outs = filtered_consistency(gen, 1e-3, 5.0)
    assert outs[0, 0] == 0.0


# ------------------------------------------------------------------- governor
def test_governor_off_ignores_its_parameters():
    """governor = false: the reference does not depend on m, T_max, g, k_margin or
    governor_ramp (bit for bit), for the lemniscate of the paper and for a circle."""
    for base in (dict(), dict(CIRCLE)):
        a = ReferenceGenerator(**base)
        b = ReferenceGenerator(**base, governor=False, m=2.0, T_max=40.0, g=3.7, k_margin=0.2,
                               governor_ramp=0.7)
        _, oa, sa = run(a, 0.01, 20.0)
        _, ob, sb = run(b, 0.01, 20.0)
        assert np.array_equal(oa, ob) and np.array_equal(sa, sb)
        assert a.time_scale == 1.0 and not a.warnings


def test_governor_scales_an_infeasible_circle_to_the_bound():
    """For a circle |c''| = R omega^2 is constant, so the largest rate with
    ||g e3 - s^2 c''|| <= A = T_max/m - k_margin is s^2 = sqrt(A^2 - g^2) / (R omega^2); the
    ramps (3 s) do not bind here. The governed circle keeps its radius and its turns and
    takes sigma_end / s + ramp."""
    gen = ReferenceGenerator(**CIRCLE, governor=True, filtered=False)
    A = A_PAPER - 1.0
    s = math.sqrt(math.sqrt(A * A - G * G) / (2.0 * 1.9 ** 2))
    assert gen.time_scale == pytest.approx(s, rel=1e-12)
    law = gen._funs[1].law
    assert law.duration == pytest.approx(3 * 2 * math.pi / 1.9 / s + 3.0)
    worst = 0.0
    for t in np.linspace(1.0, gen.t_end, 20001):
        r = gen.raw(t)
        assert math.hypot(r[0], r[1]) == pytest.approx(2.0, abs=1e-12)
        worst = max(worst, math.sqrt(r[6] ** 2 + r[7] ** 2 + (G - r[8]) ** 2))
    assert worst <= A * (1 + 1e-12) and worst > A * (1 - 1e-6)
    assert np.allclose(gen.raw(gen.t_end + 1)[:3], (2.0, 0.0, -1.0), atol=1e-9)
    assert "flown at 0.7948 of its speed" in gen.warnings[0] and len(gen.warnings) == 1


def test_governed_filtered_reference_keeps_the_bound():
    """With p0 at the start of the curve the raw governed reference is C^1, so the filtered
    acceleration is a weighted mean (impulse response >= 0, unit integral) of raw ones,
    all in the ball ||g e3 - a|| <= A: so is the filtered one (to RK4 accuracy). Without
    the governor the same circle leaves the ball (k_min of (48) would be 0)."""
    for governor, inside in ((True, True), (False, False)):
        gen = ReferenceGenerator(**CIRCLE, governor=governor)
        _, outs, _ = run(gen, 0.01, 20.0)
        need = np.sqrt(outs[:, 6] ** 2 + outs[:, 7] ** 2 + (G - outs[:, 8]) ** 2)
        assert (np.max(need) <= (A_PAPER - 1.0) + 1e-6) == inside
        if not inside:
            assert np.max(need) > A_PAPER


def test_a_feasible_curve_keeps_its_speed_and_only_gains_the_ramps():
    gen = ReferenceGenerator(**dict(CIRCLE, omega=0.5), governor=True, filtered=False)
    assert gen.time_scale == 1.0 and gen.warnings == []
    mid = gen._funs[1].law.ramp + 1.0 + 1.0
    assert gen.raw(mid)[:3] == pytest.approx(
        ReferenceGenerator(**dict(CIRCLE, omega=0.5), filtered=False).raw(mid - 1.5)[:3], abs=1e-12)


def test_time_law_is_C3_in_its_rate_and_reaches_the_end():
    law = TimeLaw(0.8, 2.0, 10.0)
    assert law.duration == pytest.approx(10.0 / 0.8 + 2.0)
    assert law.jet(law.duration + 1.0) == (10.0, 0.0, 0.0, 0.0, 0.0)
    for tj in (2.0, law.duration - 2.0):                   # the ramps meet the hold smoothly
        lo, hi = law.jet(tj - 1e-9), law.jet(tj + 1e-9)
        assert np.allclose(lo, hi, atol=1e-6)
    for tj in (0.0, law.duration):
        assert np.allclose(law.jet(tj + 1e-9)[1:], 0.0, atol=1e-6)
        assert np.allclose(law.jet(tj - 1e-9)[1:], 0.0, atol=1e-6)
    short = TimeLaw(1.0, 5.0, 2.0)                          # too short for two 5 s ramps
    assert short.hold == 0.0 and short.jet(short.duration)[0] == 2.0


def test_governor_warns_about_an_ungoverned_jump_and_refuses_what_it_cannot_do():
    gen = ReferenceGenerator(**dict(CIRCLE, p0=(0.0, 0.0, -1.0), omega=0.5), governor=True)
    assert any("p0 is 2 m from the start of the circle" in w for w in gen.warnings)
    for kind in ("step", "waypoints", "table", "hover", "yaw_step", "yaw_ramp"):
        assert kind not in GOVERNED_KINDS
        with pytest.raises(ParameterError) as info:
            ReferenceGenerator(kind=kind, governor=True, waypoints="0 0 -1")
        assert info.value.name == "governor"
    with pytest.raises(ParameterError) as info:
        ReferenceGenerator(**CIRCLE, governor=True, k_margin=2.1)    # T_max/m - 2.1 < g
    assert info.value.name == "k_margin"


def test_parse_waypoints_separators():
    assert parse_waypoints("1,2,3;4 5 6\n7, 8, 9") == [(1, 2, 3), (4, 5, 6), (7, 8, 9)]
