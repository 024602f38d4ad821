"""Position controller of Sections 3.1-3.2: gains, saturation, extraction, rates, Lyapunov."""
import math
import random

import numpy as np
import pytest
import scipy.linalg
from hypothesis import given, settings, strategies as st

from quadfmu.controllers import saturation as S
from quadfmu.controllers.gains import (lemma1_holds, lqr_position_gains, position_gains, riccati_a_ls,
                                       theorem3_abc)
from quadfmu.controllers.position import SaturatedPositionController, thrust_and_attitude
from quadfmu.controllers.reference import ReferenceGenerator
from quadfmu.plant.kinematics import matTvec, norm, q_yaw, qconj, qmul, rotation
from quadfmu.plant.validation import ParameterError
from quadfmu.report import lyapunov as L

from tests.closed_loop import fly

weights = st.floats(min_value=1e-3, max_value=1e3)


@given(weights, weights, weights)
@settings(max_examples=200, deadline=None)
def test_A18_gains_solve_the_riccati_equation_A17(q1, q2, q3):
    """(A18) are the entries P2, P4, P5 of the stabilizing solution of (A17), R = 1/2."""
    k_p, k_v, k_eta = lqr_position_gains(q1, q2, q3)
    A = np.array(riccati_a_ls(k_p, k_v))
    B = np.array([[0.0], [1.0], [0.0]])
    Q = np.diag([q1, q2, q3])
    P = scipy.linalg.solve_continuous_are(A, B, Q, np.array([[0.5]]))
    scale = max(1.0, abs(P).max())
    assert abs(P[0, 1] - k_p) < 1e-7 * scale
    assert abs(P[1, 1] - k_v) < 1e-7 * scale
    assert abs(P[1, 2] - k_eta) < 1e-7 * scale
    residual = P @ A + A.T @ P - 2.0 * P @ B @ B.T @ P + Q
    assert abs(residual).max() < 1e-7 * max(1.0, abs(Q).max(), scale ** 2)


def test_table1_gains_match_the_checked_values():
    g = position_gains(93.0, 20.0, 0.1)
    assert g.k_p == pytest.approx(6.8191, abs=5e-5)
    assert g.k_v == pytest.approx(4.2144, abs=5e-5)
    assert g.k_eta == pytest.approx(0.22361, abs=5e-6)
    assert (g.a, g.b, g.c) == pytest.approx((0.14682, 0.23757, 1.00121), abs=5e-6)
    assert g.s == pytest.approx(2.6047, abs=5e-5)


@given(weights, weights, weights)
@settings(max_examples=200, deadline=None)
def test_theorem3_abc_give_w1_kp_and_w2_kv(q1, q2, q3):
    """With a (53) and c (52), the corrected w1 and w2 of (49) equal k_p and k_v."""
    k_p, k_v, _ = lqr_position_gains(q1, q2, q3)
    a, b, c = theorem3_abc(k_p, k_v)
    w1 = a * (k_p * k_v - k_p ** 2 / k_v) + c * k_v
    w2 = a * (k_v ** 2 - 2.0 * k_p) + c * (k_v ** 2 / k_p + 1.0)
    assert w1 == pytest.approx(k_p, rel=1e-9)
    assert w2 == pytest.approx(k_v, rel=1e-9)
    assert b == pytest.approx(a * k_p / k_v, rel=1e-12)
    # Theorem 2's condition and Lemma 1 hold for every (A18) gain set: s >= 1 + q2 / (2 k_p)
    assert a > 0 and c > a * k_p ** 2 / k_v ** 2
    assert lemma1_holds(k_p, k_v)


def test_gains_outside_lemma1_are_refused():
    with pytest.raises(ParameterError) as err:
        SaturatedPositionController(k_p=4.0, k_v=1.0, k_eta=0.2)
    assert err.value.name == "k_v"
    assert "Lemma 1" in str(err.value)


@pytest.mark.parametrize("kwargs, name", [({"m": 0.0}, "m"), ({"T_max": 5.0}, "T_max"),
                                          ({"eps1": 1.0}, "eps1"), ({"q1": -1.0}, "q1"),
                                          ({"q3": 0.0}, "q3")])
def test_invalid_parameters_name_themselves(kwargs, name):
    with pytest.raises(ParameterError) as err:
        SaturatedPositionController(**kwargs)
    assert err.value.name == name


vec = st.tuples(*[st.floats(-5, 5)] * 3)


@given(vec, st.floats(0.05, 5.0), st.sampled_from([2.0, 4.0, 30.0]))
@settings(max_examples=300, deadline=None)
def test_saturation_jacobian_47_matches_finite_differences(x, k, p):
    M = np.array(S.jacobian(x, k, p))
    eps = 1e-6
    fd = np.zeros((3, 3))
    for j in range(3):
        dx = [0.0, 0.0, 0.0]
        dx[j] = eps
        xp = tuple(a + b for a, b in zip(x, dx))
        xm = tuple(a - b for a, b in zip(x, dx))
        fd[:, j] = (np.array(S.sat(xp, k, p)) - np.array(S.sat(xm, k, p))) / (2 * eps)
    assert np.allclose(M, fd, atol=2e-5 * max(1.0, p / 10))
    # 0 < eig(M) <= 1 (deep in saturation the radial eigenvalue kappa (1 - beta) underflows to 0)
    eig = np.linalg.eigvalsh(M)
    assert eig.min() >= -1e-15 and eig.max() <= 1.0 + 1e-12
    # the bound ||s(x, k)|| < k
    assert norm(S.sat(x, k, p)) <= k * (1 + 1e-12)


def _random_saturation_point(rng):
    """x, k, p over the linear region, the knee and deep saturation (||x|| / k in 1e-3 .. 100)."""
    k = rng.uniform(0.2, 3.0)
    d = [rng.gauss(0, 1) for _ in range(3)]
    n = math.sqrt(sum(c * c for c in d))
    r = k * 10 ** rng.uniform(-3, 2)
    return tuple(r * c / n for c in d), k, rng.choice([2.0, 4.0, 30.0])


def test_mul_jacobian_is_the_directional_derivative_of_44():
    """saturation.mul_jacobian, the product M y with M of (47) that the law (46) and the full
    K_Delta use, against central differences of s(x, k) (44) along y."""
    rng = random.Random(21)
    eps = 1e-6
    for _ in range(3000):
        x, k, p = _random_saturation_point(rng)
        y = tuple(rng.uniform(-1, 1) for _ in range(3))
        kap, beta, _ = S.kappa_beta(x, k, p)
        got = np.array(S.mul_jacobian(x, kap, beta, y))
        xp = tuple(x[i] + eps * y[i] for i in range(3))
        xm = tuple(x[i] - eps * y[i] for i in range(3))
        fd = (np.array(S.sat(xp, k, p)) - np.array(S.sat(xm, k, p))) / (2 * eps)
        # truncation eps^2 times the third derivative (~ p^2 / k^2 at the knee), rounding 1e-16 k / eps
        assert np.allclose(got, fd, rtol=0, atol=1e-8 * (1 + p * p / (k * k)))


def test_mul_jacobian_dot_is_the_time_derivative_of_the_directional_derivative():
    """saturation.mul_jacobian_dot = d/dt (M y) along x(t), k(t), y(t), against central
    differences in t of central differences of s (44) along y (mul_jacobian not used)."""
    rng = random.Random(22)
    eps, h = 1e-4, 1e-4
    for _ in range(400):
        x0, k0, p = _random_saturation_point(rng)
        xd = tuple(rng.uniform(-2, 2) for _ in range(3))
        kd = rng.uniform(-0.3, 0.3) * k0
        y0 = tuple(rng.uniform(-1, 1) for _ in range(3))
        yd = tuple(rng.uniform(-1, 1) for _ in range(3))

        def D(t):
            x = tuple(x0[i] + xd[i] * t for i in range(3))
            y = tuple(y0[i] + yd[i] * t for i in range(3))
            k = k0 + kd * t
            xp = tuple(x[i] + eps * y[i] for i in range(3))
            xm = tuple(x[i] - eps * y[i] for i in range(3))
            return (np.array(S.sat(xp, k, p)) - np.array(S.sat(xm, k, p))) / (2 * eps)

        kap, beta, _ = S.kappa_beta(x0, k0, p)
        got = np.array(S.mul_jacobian_dot(x0, xd, kap, beta, k0, kd, p, y0, yd))
        fd = (D(h) - D(-h)) / (2 * h)
        # truncation O(eps^2 + h^2) and rounding 1e-16 / (eps h): 1e-5 of the value at most here
        assert np.allclose(got, fd, rtol=1e-4, atol=1e-5), (x0, k0, p, got, fd)


def test_saturation_time_derivatives_match_finite_differences():
    rng = random.Random(1)
    for _ in range(200):
        c = [rng.uniform(-3, 3) for _ in range(9)]
        kk = [rng.uniform(0.5, 3), rng.uniform(-0.5, 0.5), rng.uniform(-0.5, 0.5)]
        p = rng.choice([4.0, 30.0])

        def x(t):
            return tuple(c[i] + c[3 + i] * t + 0.5 * c[6 + i] * t * t for i in range(3))

        def k(t):
            return kk[0] + kk[1] * t + 0.5 * kk[2] * t * t

        t0, h = 0.3, 1e-4
        xd = tuple(c[3 + i] + c[6 + i] * t0 for i in range(3))
        xdd = tuple(c[6:9])
        s, sd, sdd, _, _ = S.sat_jet(x(t0), xd, xdd, k(t0), kk[1] + kk[2] * t0, kk[2], p)
        sp, sm = np.array(S.sat(x(t0 + h), k(t0 + h), p)), np.array(S.sat(x(t0 - h), k(t0 - h), p))
        fd1 = (sp - sm) / (2 * h)
        fd2 = (sp - 2 * np.array(s) + sm) / h ** 2
        assert np.allclose(sd, fd1, atol=1e-5 * p)
        assert np.allclose(sdd, fd2, atol=2e-3 * p)
        y = tuple(rng.uniform(-1, 1) for _ in range(3))
        yd = tuple(rng.uniform(-1, 1) for _ in range(3))
        kap, beta, _ = S.kappa_beta(x(t0), k(t0), p)
        got = S.mul_jacobian_dot(x(t0), xd, kap, beta, k(t0), kk[1] + kk[2] * t0, p, y, yd)

        def My(t):
            kp, bp, _ = S.kappa_beta(x(t), k(t), p)
            return np.array(S.mul_jacobian(x(t), kp, bp, tuple(y[i] + yd[i] * (t - t0) for i in range(3))))

        assert np.allclose(got, (My(t0 + h) - My(t0 - h)) / (2 * h), atol=1e-5 * p)


def _random_admissible(rng):
    """p_d_ddot, psi and a body-frame u_sat with ||u_sat|| <= k_min (48)."""
    ctrl = SaturatedPositionController()
    a_d = tuple(rng.uniform(-2, 2) for _ in range(3))
    psi = rng.uniform(-math.pi, math.pi)
    a = (-a_d[0], -a_d[1], 9.81 - a_d[2])
    k_min = ctrl.k_min_jet(a, (0, 0, 0), (0, 0, 0), psi, 0.0, 0.0)[0]
    d = [rng.gauss(0, 1) for _ in range(3)]
    n = math.sqrt(sum(x * x for x in d))
    r = k_min * rng.random()
    u_sat = tuple(r * x / n for x in d)
    return a_d, a, psi, u_sat, k_min


def test_thrust_32_and_attitude_33_36_identities():
    """R(q_theta_phi_d)^T t = u_t and -T/m e3 + R_d^T (g e3 - p_d_ddot) = u_sat, to 1e-12."""
    rng = random.Random(7)
    m = 0.55
    for _ in range(10000):
        a_d, a, psi, u_sat, k_min = _random_admissible(rng)
        t = matTvec(rotation(q_yaw(psi)), a)
        T, q_tp, u_t = thrust_and_attitude(u_sat, t, m)
        assert T >= 0.0
        lhs = matTvec(rotation(q_tp), t)
        assert max(abs(lhs[i] - u_t[i]) for i in range(3)) < 1e-12
        q_d = qmul(q_yaw(psi), q_tp)
        Rd_t = matTvec(rotation(q_d), a)
        res = (Rd_t[0] - u_sat[0], Rd_t[1] - u_sat[1], Rd_t[2] - T / m - u_sat[2])
        assert max(abs(x) for x in res) < 1e-12


def test_usat_norm_never_exceeds_k_min_and_the_demanded_thrust_fits():
    """(41), (48): ||u_sat|| <= k_min keeps the thrust (32) the law demands within [0, T_max]
    whenever k_min > 0. The command T is that demand clamped at T_max, so the bound is
    checked on the demand."""
    rng = random.Random(3)
    ctrl = SaturatedPositionController()
    saturated = 0
    for _ in range(2000):
        p = tuple(rng.uniform(-50, 50) for _ in range(3))
        v = tuple(rng.uniform(-20, 20) for _ in range(3))
        ctrl.set_state([0.0] * 3 + [rng.uniform(-100, 100) for _ in range(3)] + [0.0] * 3)
        q = tuple(rng.gauss(0, 1) for _ in range(4))
        nq = math.sqrt(sum(x * x for x in q))
        q = tuple(x / nq for x in q)
        a_d = tuple(rng.uniform(-2, 2) for _ in range(3))
        cmd = ctrl.compute(p, v, q, (0, 0, 0), (0, 0, 0), (0, 0, 0), a_d, (0, 0, 0), (0, 0, 0), 0.0, 0.0, 0.0)
        assert norm(cmd.u_sat) <= cmd.k_min * (1 + 1e-12)
        assert cmd.T == min(cmd.T_demand, ctrl.T_max)
        if cmd.k_min > 0.0:
            assert 0.0 <= cmd.T_demand <= ctrl.T_max * (1 + 1e-12)
            saturated += norm(cmd.u_sat) > 0.5 * cmd.k_min
    assert saturated > 1000                       # the bound is exercised where it binds


def test_an_infeasible_reference_clamps_the_thrust_at_T_max():
    """When g e3 - p_d_ddot itself asks for more than T_max, k_min (48) is 0, u_sat = 0 and the
    demand T = m ||g e3 - p_d_ddot|| is clamped."""
    ctrl = SaturatedPositionController()
    a_d = (0.0, 0.0, -3.0)                        # climb at 3 m/s2: m (g + 3) = 7.05 N > 6.5 N
    cmd = ctrl.compute((1.0, 0.0, 0.0), (0, 0, 0), (0, 0, 0, 1), (0, 0, 0), (0, 0, 0), (0, 0, 0), a_d,
                       (0, 0, 0), (0, 0, 0), 0.0, 0.0, 0.0)
    assert cmd.k_min == 0.0 and norm(cmd.u_sat) == 0.0
    assert cmd.T_demand == pytest.approx(ctrl.m * (ctrl.g + 3.0), rel=1e-12)
    assert cmd.T == ctrl.T_max


def _body_rate_fd(q0, q1, h):
    """Body rate from two unit quaternions h apart: 2 vec(q0^-1 (x) q1) / h."""
    dq = qmul(qconj(q0), q1)
    if dq[3] < 0:
        dq = tuple(-x for x in dq)
    return np.array(dq[:3]) * 2.0 / h


def test_desired_rates_39_agree_with_finite_differences_of_q_d_in_closed_loop():
    """w_d and w_d_dot along a lemniscate flight, against central differences of q_d and w_d."""
    h = 0.01
    rec = {"t": [], "q_d": [], "w_d": [], "w_d_dot": [], "k_min": []}

    def record(t, plant, r, cmd, tau):
        rec["t"].append(t)
        rec["k_min"].append(cmd.k_min)
        rec["q_d"].append(cmd.q_d)
        rec["w_d"].append(np.array(cmd.w_d))
        rec["w_d_dot"].append(np.array(cmd.w_d_dot))

    from quadfmu.plant.dynamics import QuadrotorPlant
    ref = ReferenceGenerator(kind="lemniscate", p0=(-1.0, -1.0, -0.8), t_start=3.0, laps=0.5)
    fly(14.0, h=h, reference=ref, plant=QuadrotorPlant(ground=False, p0=(-1.0, -1.0, -0.8)), record=record)
    q_d, w_d, w_dd = rec["q_d"], np.array(rec["w_d"]), np.array(rec["w_d_dot"])
    # Where the filtered jump onto the curve asks for nearly all the thrust, k_min (48)
    # drops towards 0 and the command is not differentiable; compare where k_min > 0.2.
    k_min = np.array(rec["k_min"])
    feasible = [k for k in range(1, len(q_d) - 1) if k_min[k - 1:k + 2].min() > 0.2]
    assert len(feasible) > 0.9 * len(q_d)
    err_w, err_wd = [], []
    for k in feasible:
        fd = 0.5 * (_body_rate_fd(q_d[k], q_d[k + 1], h) - _body_rate_fd(q_d[k], q_d[k - 1], h))
        err_w.append(np.abs(fd - w_d[k]).max())
        err_wd.append(np.abs((w_d[k + 1] - w_d[k - 1]) / (2 * h) - w_dd[k]).max())
    scale_w = np.abs(w_d).max()
    scale_wd = np.abs(w_dd).max()
    print(f"w_d: max |w_d - fd| = {max(err_w):.3e} rad/s, median {np.median(err_w):.3e} "
          f"(max |w_d| = {scale_w:.3f}); w_d_dot: max error {max(err_wd):.3e} rad/s2, median "
          f"{np.median(err_wd):.3e} (max |w_d_dot| = {scale_wd:.3f})")
    # The largest differences sit at the jump onto the curve, where w_d changes by
    # ~100 rad/s2 within a few samples and the O(h^2) truncation of the central
    # difference dominates; elsewhere they agree to the difference's own accuracy.
    print("w_d error percentiles 90/95/99:", np.percentile(err_w, [90, 95, 99]), "w_d_dot:", np.percentile(err_wd, [90, 95, 99]))
    assert max(err_w) < 0.05 * scale_w
    assert np.percentile(err_w, 95) < 1e-3 * scale_w
    assert np.percentile(err_wd, 95) < 1e-3 * scale_wd


def test_lyapunov_Vs1_never_increases_with_ideal_attitude():
    """u_sat as the acceleration of a double integrator (Delta = 0), far initial error (A6)-(A11)."""
    ctrl = SaturatedPositionController()
    k_min = ctrl.T_max / ctrl.m - ctrl.g
    e_p = np.array([8.0, -6.0, 5.0])
    x_v = np.array([-1.0, 2.0, 0.5])
    dt = 1e-3
    values = []
    for k in range(int(25.0 / dt)):
        cmd = ctrl.compute(tuple(e_p), tuple(x_v), (0, 0, 0, 1), (0, 0, 0), (0, 0, 0), (0, 0, 0), (0, 0, 0),
                           (0, 0, 0), (0, 0, 0), 0.0, 0.0, 0.0)
        assert norm(cmd.u_sat) <= k_min * (1 + 1e-12)
        if k % 50 == 0:
            values.append(ctrl.lyapunov_vs1(tuple(e_p), tuple(x_v), ctrl.eta, k_min))
        u = np.array(cmd.u_sat)          # R = I: body = inertial
        ctrl.advance(dt)
        e_p = e_p + dt * x_v + 0.5 * dt * dt * u
        x_v = x_v + dt * u
    values = np.array(values)
    increases = np.diff(values)
    print(f"V_s1: {values[0]:.3f} -> {values[-1]:.3e}; largest increase {increases.max():.3e}")
    assert increases.max() <= 1e-6 * values[0]
    assert values[-1] < 0.1 * values[0]


# --------------------------------------------------------------------------- K_Delta (67)

def _poly_reference(rng):
    """p_d(t) quartic per axis and psi_d(t) quadratic, with their exact derivatives."""
    c = [[rng.uniform(-1, 1) * s for s in (1.0, 1.0, 0.5, 0.3, 0.1)] for _ in range(3)]
    cpsi = [rng.uniform(-3, 3), rng.uniform(-0.5, 0.5), rng.uniform(-0.2, 0.2)]

    def ref(t):
        def d(cc, n):
            out = 0.0
            for i in range(n, len(cc)):
                out += math.factorial(i) / math.factorial(i - n) * cc[i] * t ** (i - n)
            return out
        jets = [tuple(d(c[a], n) for a in range(3)) for n in range(5)]
        return (*jets, d(cpsi, 0), d(cpsi, 1), d(cpsi, 2))
    return ref


def _random_state(rng, scale):
    p = tuple(rng.uniform(-1, 1) * scale for _ in range(3))
    v = tuple(rng.uniform(-1, 1) * scale for _ in range(3))
    q = [rng.gauss(0, 0.3) for _ in range(3)] + [1.0]
    nq = math.sqrt(sum(x * x for x in q))
    w = tuple(rng.uniform(-1, 1) for _ in range(3))
    eta = tuple(rng.uniform(-3, 3) for _ in range(3))
    return p, v, tuple(x / nq for x in q), w, eta


def _vs1(ctrl, e_p, x_v, eta, k_min):
    """V_s1 of (A8), from quadfmu.report.lyapunov's (44) and radial integral."""
    G = ctrl.gains
    u1 = G.k_p * np.asarray(e_p) + G.k_v * np.asarray(x_v)
    s1 = L.sat(u1, ctrl.eps1 * k_min, ctrl.p)
    x_v = np.asarray(x_v)
    V = 0.5 * (G.a * s1 @ s1 - 2 * G.b * s1 @ x_v + G.c * x_v @ x_v)
    V += L.radial(float(np.linalg.norm(u1)), ctrl.eps1 * k_min, ctrl.p) * G.c / G.k_p
    u2 = G.k_eta * np.asarray(eta)
    return V + L.radial(float(np.linalg.norm(u2)), ctrl.eps2 * k_min, ctrl.p) / G.k_eta


@pytest.mark.parametrize("scale", [0.05, 0.3, 3.0], ids=["linear", "knee", "saturated"])
def test_K_delta_paper_is_67_full_is_the_gradient_of_A8_off_is_zero(scale):
    """coupling = "paper": (67), x_s^T P_s [0 I]^T + (1/k_c) s(u1)^T K_v with k_c = k_p / c
    (Appendix B). coupling = "full": dV_s1/dx_v of (A8), by central differences of V_s1.
    coupling = "off": 0. All inertial: K_Delta_i = R K_Delta (the output is body frame)."""
    rng = random.Random(int(scale * 100))
    forms = {f: SaturatedPositionController(coupling=f) for f in ("paper", "full", "off")}
    G = forms["paper"].gains
    for _ in range(40):
        ref = _poly_reference(rng)
        p, v, q, w, eta = _random_state(rng, scale)
        r = ref(0.3)
        R = np.array(rotation(q))
        out = {}
        for f, ctrl in forms.items():
            ctrl.set_law_state([*eta, 0.0, 0.0, 0.0])
            cmd = ctrl.compute(p, v, q, w, *r)
            out[f] = R @ np.array(cmd.K_delta)
        k_min = cmd.k_min
        e_p = np.subtract(p, r[0])
        x_v = R @ np.array(v) - np.array(r[1])
        s1 = L.sat(G.k_p * e_p + G.k_v * x_v, forms["paper"].eps1 * k_min, forms["paper"].p)
        x_s = np.concatenate([s1, x_v])
        I3 = np.eye(3)
        P_s = np.block([[G.a * I3, -G.b * I3], [-G.b * I3, G.c * I3]])
        k_c = G.k_p / G.c
        printed = x_s @ P_s @ np.vstack([0 * I3, I3]) + s1 @ (G.k_v * I3) / k_c           # (67)
        assert np.allclose(out["paper"], printed, rtol=1e-12, atol=1e-12)
        ctrl = forms["full"]
        d = 1e-6
        grad = np.array([(_vs1(ctrl, e_p, x_v + d * e, eta, k_min) - _vs1(ctrl, e_p, x_v - d * e, eta, k_min))
                         / (2 * d) for e in I3])
        assert np.allclose(out["full"], grad, rtol=1e-6, atol=1e-7 * (1 + np.abs(grad).max()))
        assert np.array_equal(out["off"], np.zeros(3))


@pytest.mark.parametrize("form", ["paper", "full"])
@pytest.mark.parametrize("scale", [0.05, 0.3, 3.0], ids=["linear", "knee", "saturated"])
def test_K_delta_dot_is_the_derivative_along_the_closed_loop(form, scale):
    """K_delta_dot (body frame) against central differences of K_delta at the states the
    plant (2), (5) reaches under the commanded thrust, with eta moving by (46) and the
    reference by its own derivatives."""
    from quadfmu.plant.dynamics import QuadrotorPlant
    rng = random.Random(int(scale * 1000) + len(form))
    ctrl = SaturatedPositionController(coupling=form)
    plant = QuadrotorPlant(ground=False)
    d = 1e-6
    for _ in range(40):
        ref = _poly_reference(rng)
        p, v, q, w, eta = _random_state(rng, scale)
        t0 = rng.uniform(0, 1)
        ctrl.set_law_state([*eta, 0.0, 0.0, 0.0])
        cmd = ctrl.compute(p, v, q, w, *ref(t0))
        eta_dot = ctrl._eta_dot
        tau = tuple(rng.uniform(-0.01, 0.01) for _ in range(3))
        dp, dv, dq, dw = plant.derivative(p, v, q, w, cmd.T, tau)
        K = []
        for s in (d, -d):
            qq = [q[i] + s * dq[i] for i in range(4)]
            nq = math.sqrt(sum(x * x for x in qq))
            ctrl.set_law_state([eta[i] + s * eta_dot[i] for i in range(3)] + [0.0] * 3)
            c = ctrl.compute(tuple(p[i] + s * dp[i] for i in range(3)), tuple(v[i] + s * dv[i] for i in range(3)),
                             tuple(x / nq for x in qq), tuple(w[i] + s * dw[i] for i in range(3)), *ref(t0 + s))
            K.append(np.array(c.K_delta))
        fd = (K[0] - K[1]) / (2 * d)
        assert np.allclose(cmd.K_delta_dot, fd, rtol=1e-5, atol=1e-6 * (1 + np.abs(fd).max()))


def test_w_dot_estimates_previous_is_the_default_and_feedforward_is_its_fixed_point():
    """'previous' uses the last committed w_d_dot for the angular acceleration in d2/dt2 R^T;
    'feedforward' returns the w_d_dot whose own angular acceleration R~ w_d_dot - e_w x R~ w_d
    ((60)-(61) with tau_n = 0) is the one it assumed."""
    rng = random.Random(31)
    prev = SaturatedPositionController()
    ff = SaturatedPositionController(w_dot_estimate="feedforward")
    for scale in (0.05, 0.3, 3.0):
        for _ in range(30):
            ref = _poly_reference(rng)
            p, v, q, w, eta = _random_state(rng, scale)
            w_prev = tuple(rng.uniform(-5, 5) for _ in range(3))
            for c in (prev, ff):
                c.set_state([*w_prev, *eta, 0.0, 0.0, 0.0])
            r = ref(0.2)
            a = prev.compute(p, v, q, w, *r)
            assert a == prev.compute(p, v, q, w, *r, w_dot=w_prev)
            b = ff.compute(p, v, q, w, *r)
            Rt = np.array(rotation(q)).T @ np.array(rotation(b.q_d))
            e_w = np.array(w) - Rt @ np.array(b.w_d)
            w_star = Rt @ np.array(b.w_d_dot) - np.cross(e_w, Rt @ np.array(b.w_d))
            again = prev.compute(p, v, q, w, *r, w_dot=tuple(w_star))
            assert np.allclose(again.w_d_dot, b.w_d_dot, rtol=1e-9, atol=1e-9)
            assert again.w_d == b.w_d and again.q_d == b.q_d and again.T == b.T
    with pytest.raises(ParameterError) as err:
        SaturatedPositionController(w_dot_estimate="measured")
    assert err.value.name == "w_dot_estimate"
    with pytest.raises(ParameterError) as err:
        SaturatedPositionController(coupling="half")
    assert err.value.name == "coupling"


@pytest.mark.parametrize("scale", [0.05, 0.3, 3.0], ids=["linear", "knee", "saturated"])
def test_w_d_and_w_d_dot_39_are_the_derivatives_along_the_closed_loop(scale):
    """w_d is the body rate of q_d (36) and w_d_dot its derivative (39), along the plant's
    vector field (2), (5) under the commanded thrust and a torque, with eta moving by (46), the
    reference (yaw included) by its own derivatives, and the angular acceleration in d2/dt2 R^T
    the plant's own (compute(..., w_dot=)): central differences of q_d and w_d."""
    from quadfmu.plant.dynamics import QuadrotorPlant
    rng = random.Random(int(scale * 1000) + 7)
    ctrl = SaturatedPositionController()
    plant = QuadrotorPlant(ground=False)
    d = 1e-6
    for _ in range(40):
        ref = _poly_reference(rng)
        p, v, q, w, eta = _random_state(rng, scale)
        t0 = rng.uniform(0, 1)
        ctrl.set_law_state([*eta, 0.0, 0.0, 0.0])
        tau = tuple(rng.uniform(-0.01, 0.01) for _ in range(3))
        T0 = ctrl.compute(p, v, q, w, *ref(t0)).T
        dp, dv, dq, dw = plant.derivative(p, v, q, w, T0, tau)
        cmd = ctrl.compute(p, v, q, w, *ref(t0), w_dot=dw)
        eta_dot = ctrl._eta_dot
        out = []
        for s in (d, -d):
            qq = [q[i] + s * dq[i] for i in range(4)]
            nq = math.sqrt(sum(x * x for x in qq))
            ctrl.set_law_state([eta[i] + s * eta_dot[i] for i in range(3)] + [0.0] * 3)
            out.append(ctrl.compute(tuple(p[i] + s * dp[i] for i in range(3)), tuple(v[i] + s * dv[i] for i in range(3)),
                                    tuple(x / nq for x in qq), tuple(w[i] + s * dw[i] for i in range(3)),
                                    *ref(t0 + s), w_dot=dw))
        w_fd = 0.5 * (_body_rate_fd(cmd.q_d, out[0].q_d, d) - _body_rate_fd(cmd.q_d, out[1].q_d, d))
        wd_fd = (np.array(out[0].w_d) - np.array(out[1].w_d)) / (2 * d)
        assert np.allclose(cmd.w_d, w_fd, rtol=1e-5, atol=1e-6 * (1 + np.abs(w_fd).max()))
        assert np.allclose(cmd.w_d_dot, wd_fd, rtol=1e-5, atol=1e-6 * (1 + np.abs(wd_fd).max()))
