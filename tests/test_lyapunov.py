"""Theorem 4 along closed loops stepped finely in-process: V3 (71), with V_s1 (A8), never
increases, and its derivative is (74).

V3 and (74) are evaluated from their definitions (quadfmu.report.lyapunov, numpy and scipy,
from the paper and docs/ERRATA.md), with the controllers supplying only their states and the
signals they exchange. Two derivatives are compared with (74):

* along the sampled flight, (V3_{k+1} - V3_k) / h against the mean of (74) at both ends
  (commands held over [t_k, t_k + h), so they agree to O(h));
* along the continuous-time closed-loop vector field at the states the flight visits, by
  central differences (commands recomputed at the displaced states): an identity, to
  rounding, when the law is the one Theorem 4 analyses.

The position law's w_d_dot needs the vehicle's angular acceleration, which the torque it leads
to determines; the loops here solve that algebraic loop exactly (ClosedLoop.exact_w_dot), as
Theorem 4 assumes. K_Delta must be the gradient of V_s1 with respect to x_v (coupling =
"full"); with (67) as printed (coupling = "paper") V3_dot differs from (74) by
-k1 k_v (M (a s1 - b x_v))^T R Delta (docs/ERRATA.md on (67)), and the test shows the difference.
"""
import math

import numpy as np
import pytest

from quadfmu.controllers.attitude import BacksteppingAttitudeController
from quadfmu.controllers.position import SaturatedPositionController
from quadfmu.plant.dynamics import QuadrotorPlant
from quadfmu.plant.kinematics import matTvec, q_axis_angle, qmul, rotation
from quadfmu.report import lyapunov as L

AXIS_A = (0.6, 0.8, 0.0)
AXIS_B = (0.0, 0.0, 1.0)


def moving_q_d(t):
    """q_d(t) = q_a(theta1(t)) (x) q_b(theta2(t)) with its exact body rate and acceleration:
    w_d = R_b^T a theta1_dot + b theta2_dot,
    w_d_dot = -(b theta2_dot) x (R_b^T a theta1_dot) + R_b^T a theta1_ddot + b theta2_ddot."""
    th1, th1d, th1dd = 0.4 * math.sin(1.3 * t), 0.52 * math.cos(1.3 * t), -0.676 * math.sin(1.3 * t)
    th2, th2d, th2dd = 0.5 * t + 0.2 * math.sin(2.0 * t), 0.5 + 0.4 * math.cos(2.0 * t), -0.8 * math.sin(2.0 * t)
    qb = q_axis_angle(AXIS_B, th2)
    Rb_a = np.array(matTvec(rotation(qb), AXIS_A))
    b = np.array(AXIS_B)
    w_d = Rb_a * th1d + b * th2d
    w_d_dot = -np.cross(b * th2d, Rb_a * th1d) + Rb_a * th1dd + b * th2dd
    return qmul(q_axis_angle(AXIS_A, th1), qb), tuple(w_d), tuple(w_d_dot)


def test_the_moving_q_d_path_has_the_rates_it_claims():
    """Its w_d and w_d_dot against central differences (the test's own oracle is checked)."""
    for t in (0.1, 0.7, 1.9):
        h = 1e-5
        qm, qp = moving_q_d(t - h)[0], moving_q_d(t + h)[0]
        q, w_d, w_d_dot = moving_q_d(t)
        dq = qmul((-q[0], -q[1], -q[2], q[3]), qp)
        dqm = qmul((-q[0], -q[1], -q[2], q[3]), qm)
        w_fd = (np.array(dq[:3]) - np.array(dqm[:3])) / (2 * h) * 2.0
        assert np.allclose(w_fd, w_d, atol=1e-8)
        wd_fd = (np.array(moving_q_d(t + h)[1]) - np.array(moving_q_d(t - h)[1])) / (2 * h)
        assert np.allclose(wd_fd, w_d_dot, atol=1e-7)


def attitude_flight(use_integral, duration=1.5, h=1e-4):
    """The attitude law alone, 70 degrees from a moving q_d, hover thrust (no K_Delta)."""
    att = BacksteppingAttitudeController(use_integral=use_integral)
    q_d0 = moving_q_d(0.0)[0]
    q0 = qmul(q_d0, q_axis_angle((0.0, 0.6, 0.8), math.radians(70.0)))
    plant = QuadrotorPlant(ground=False, p0=(0.0, 0.0, -10.0), q0=q0, w0=(0.5, -0.3, 0.2), substeps=1)
    loop = L.ClosedLoop(plant, None, att, L.hover((0.0, 0.0, -10.0)), q_d_path=moving_q_d)
    return L.fly(loop, L.Lyapunov(None, att), duration, h, rate_every=100)


@pytest.mark.parametrize("use_integral", [True, False], ids=["integral", "no-integral"])
def test_attitude_alone_V3_decreases_and_its_derivative_is_74(use_integral):
    f = attitude_flight(use_integral)
    scale = np.abs(f.Y74).max()
    # V3 never increases beyond the O(h^2) of one sampled step
    assert np.diff(f.V3).max() <= 1e-9 * f.V3[0]
    assert f.V3[-1] < 0.05 * f.V3[0]
    # along the sampled flight: (74) to O(h), h times the fastest rate (116 1/s) being 1.2e-2
    step_gap = np.abs(f.step_rate - f.step_rate_74)
    # along the vector field: (74) to rounding
    flow_gap = np.abs(f.rate - f.rate_74)
    print(f"\nV3 {f.V3[0]:.4g} -> {f.V3[-1]:.3g}, max |(74)| {scale:.4g}; sampled derivative - (74): "
          f"max {step_gap.max():.3g}; vector-field derivative - (74): max {flow_gap.max():.3g}")
    assert step_gap.max() <= 1e-2 * scale
    assert flow_gap.max() <= 1e-7 * scale


def entry_flight(coupling, duration=2.5, h=1e-3, use_integral=True):
    """The whole loop through the saturated entry: level hover at rest, 1.45 m from the
    reference (||u1|| = 9.9 against eps1 k_min = 1.6), every Table 1 value."""
    pos = SaturatedPositionController(coupling=coupling, use_integral=use_integral)
    att = BacksteppingAttitudeController(use_integral=use_integral)
    plant = QuadrotorPlant(ground=False, p0=(0.0, 0.0, -0.5), substeps=1)
    loop = L.ClosedLoop(plant, pos, att, L.hover((-1.0, -1.0, -0.8)), exact_w_dot=True)
    return L.fly(loop, L.Lyapunov(pos, att), duration, h, rate_every=10)


@pytest.fixture(scope="module")
def entries():
    return {c: entry_flight(c) for c in ("full", "paper")}


@pytest.mark.parametrize("use_integral", [True, False], ids=["integrals", "no-integrals"])
def test_saturated_entry_with_the_full_K_Delta_satisfies_theorem_4(entries, use_integral):
    """Without the integrals (as the step scenarios fly) V_s1 has no u2 term and V3 no q_i terms."""
    f = entries["full"] if use_integral else entry_flight("full", use_integral=False)
    scale = np.abs(f.rate_74).max()
    gap = np.abs(f.rate - f.rate_74)
    print(f"\nfull K_Delta: V3 {f.V3[0]:.4g} -> {f.V3[-1]:.3g}; max |(74)| {scale:.4g}; "
          f"max |V3_dot - (74)| {gap.max():.3g}")
    assert np.diff(f.V3).max() <= 0.0
    assert f.V3[-1] < 0.01 * f.V3[0]
    assert gap.max() <= 1e-7 * scale
    assert np.abs(f.leftover).max() <= 1e-12 * scale          # G - K_Delta = 0


def test_the_printed_K_Delta_67_leaves_the_predicted_term_in_V3_dot(entries):
    """With (67) as printed V3_dot - (74) = -k1 k_v (M (a s1 - b x_v))^T R Delta, and the gap is
    far above the one of the full gradient: the test tells the two forms apart."""
    full, paper = entries["full"], entries["paper"]
    scale = np.abs(paper.rate_74).max()
    gap_full = np.abs(full.rate - full.rate_74).max()
    gap = paper.rate - paper.rate_74
    ratio = np.abs(gap).max() / gap_full
    print(f"\nmax |V3_dot - (74)|: paper {np.abs(gap).max():.3g}, full {gap_full:.3g} (ratio {ratio:.3g}); "
          f"max |predicted leftover| {np.abs(paper.leftover).max():.3g}")
    assert np.abs(paper.leftover).max() > 1e-3
    assert np.abs(gap - paper.leftover).max() <= 1e-7 * scale
    assert ratio > 100.0


def circling(t):
    """p_d on a tilted circle (radius 1 m, 0.8 rad/s) and psi_d = 0.3 t, with exact derivatives
    up to the 4th: a reference whose jerk and yaw rate are not zero."""
    w = 0.8
    c, s = math.cos(w * t), math.sin(w * t)
    p = (math.sin(w * t), 1.0 - c, -1.0 - 0.3 * s)
    v = (w * c, w * s, -0.3 * w * c)
    a = (-w * w * s, w * w * c, 0.3 * w * w * s)
    j = (-w ** 3 * c, -w ** 3 * s, 0.3 * w ** 3 * c)
    sn = (w ** 4 * s, -w ** 4 * c, -0.3 * w ** 4 * s)
    return p, v, a, j, sn, 0.3 * t, 0.3, 0.0


def tracking_flight(coupling, duration=2.0, h=1e-3):
    """The whole loop on a moving reference: on it in position and velocity, 12 degrees off
    in attitude; the position law stays in its linear region, where k_min(t) moves V_s1 by a
    negligible amount, so V3_dot = (74) is again an identity."""
    pos = SaturatedPositionController(coupling=coupling)
    att = BacksteppingAttitudeController()
    p0, v0 = circling(0.0)[0], circling(0.0)[1]
    q0 = q_axis_angle((0.8, 0.6, 0.0), math.radians(12.0))
    plant = QuadrotorPlant(ground=False, p0=p0, v0=matTvec(rotation(q0), v0), q0=q0, substeps=1)
    loop = L.ClosedLoop(plant, pos, att, circling, exact_w_dot=True)
    return L.fly(loop, L.Lyapunov(pos, att), duration, h, rate_every=10)


def test_tracking_a_moving_reference_theorem_4_holds_with_the_full_K_Delta_only():
    """A moving reference makes theta_dot (29) carry R^T p_d_dddot and the yaw terms active:
    with the full K_Delta V3_dot = (74); with (67) as printed the gap is the predicted term."""
    full, paper = tracking_flight("full"), tracking_flight("paper")
    scale = np.abs(full.rate_74).max()
    gap_full = np.abs(full.rate - full.rate_74).max()
    gap_paper = paper.rate - paper.rate_74
    print(f"\nmoving reference: max |(74)| {scale:.4g}; max |V3_dot - (74)|: full {gap_full:.3g}, "
          f"paper {np.abs(gap_paper).max():.3g} (predicted {np.abs(paper.leftover).max():.3g})")
    assert np.diff(full.V3).max() <= 0.0
    assert gap_full <= 1e-8 * scale
    assert np.abs(gap_paper - paper.leftover).max() <= 1e-8 * scale
    assert np.abs(gap_paper).max() > 100 * gap_full
