"""Attitude controller of Section 3.3 and its gains (Section 4)."""
import copy
import math
import random

import numpy as np
import pytest
import scipy.linalg

from quadfmu.controllers.attitude import BacksteppingAttitudeController
from quadfmu.controllers.gains import (attitude_gains, attitude_lqr, closed_loop_79, closed_loop_79_as_printed,
                                       closed_loop_eigenvalues, convert_paper, sampled_loop, spectral_radius)
from quadfmu.plant.dynamics import QuadrotorPlant
from quadfmu.plant.kinematics import (matmul, matvec, q_axis_angle, qconj, qdot, qmul, qnormalize, rotation,
                                      transpose)
from quadfmu.plant.validation import ParameterError

TABLE1 = dict(Q_q=(1e-2,) * 3, Q_w=(5.5,) * 3, Q_qi=(1.0,) * 3, R_q=(1e-4, 1e-4, 8e-4))


def test_lqr_on_78_gives_the_checked_gains():
    K1, K2, K3 = attitude_lqr(**TABLE1)
    assert K1 == pytest.approx((306.87, 306.87, 108.77), abs=0.01)
    assert K2 == pytest.approx((235.17, 235.17, 83.569), abs=0.01)
    assert K3 == pytest.approx((100.0, 100.0, 35.355), abs=0.001)


def _lqr_closed_loop(axis):
    K1, K2, K3 = attitude_lqr(**TABLE1)
    A = np.array([[0.0, 0.5, 0.0], [0.0, 0.0, 0.0], [1.0, 0.0, 0.0]])
    B = np.array([[0.0], [1.0], [0.0]])
    K = np.array([[K1[axis], K2[axis], K3[axis]]])
    return A - B @ K, (K1[axis], K2[axis], K3[axis])


# ---- the implemented loop, linearised numerically -----------------------------------------
# States, per axis: q_ve (vector part of e_q), e_w, q_i; the 9-vector is
# (q_ve_x, q_ve_y, q_ve_z, e_w_x, e_w_y, e_w_z, q_i_x, q_i_y, q_i_z). The desired attitude is the
# identity with w_d = w_d_dot = 0, so e_q = q and e_w = w; k1 = 0 switches the coupling off.
# Only the controller's public calls are used: the integrator q_i is loaded by one sample at an
# attitude whose error vector part is q_i, committed over h = 1 s (forward Euler (64) from 0).

_Z3 = (0.0, 0.0, 0.0)
_IDENTITY = (0.0, 0.0, 0.0, 1.0)


def _quat_with_vector(v):
    return (v[0], v[1], v[2], math.sqrt(1.0 - (v[0] ** 2 + v[1] ** 2 + v[2] ** 2)))


def _torque(ctrl, q, w):
    return ctrl.compute(q, w, _IDENTITY, _Z3, _Z3, _Z3, _Z3, _Z3, _Z3)


def _controller(conversion, q_i=_Z3):
    ctrl = BacksteppingAttitudeController(k1=0.0, conversion=conversion)
    if any(q_i):
        _torque(ctrl, _quat_with_vector(q_i), _Z3)
        ctrl.advance(1.0)
    return ctrl


def _closed_loop_rhs(conversion, x):
    """d/dt (q_ve, e_w, q_i): the controller's torque (61) applied to the rigid body (5):
    q_dot = 1/2 Xi(q) w, J w_dot = tau - w x J w; q_i_dot = q_ve (64)."""
    ctrl = _controller(conversion, tuple(x[6:9]))
    q, w = _quat_with_vector(x[0:3]), tuple(x[3:6])
    tau, _, _ = _torque(ctrl, q, w)
    J = np.array(ctrl.J)
    w_dot = np.linalg.solve(J, np.array(tau) - np.cross(w, J @ np.array(w)))
    return np.concatenate([np.array(qdot(q, w))[:3], w_dot, x[0:3]])


def _jacobian(f, n, eps):
    cols = []
    for j in range(n):
        e = np.zeros(n)
        e[j] = eps
        cols.append((f(e) - f(-e)) / (2.0 * eps))
    return np.array(cols).T


def _axis_blocks(M):
    """The 3x3 block of each axis (states q_ve_i, e_w_i, q_i_i) and the largest coupling entry."""
    blocks, off = [], 0.0
    for i in range(3):
        idx = [i, 3 + i, 6 + i]
        blocks.append(M[np.ix_(idx, idx)])
        other = [j for j in range(9) if j not in idx]
        off = max(off, np.abs(M[np.ix_(idx, other)]).max())
    return blocks, off


def _match(eig, ref):
    """Largest |eig - ref| / |ref| over ref, each matched to its nearest eig."""
    eig = list(eig)
    worst = 0.0
    for z in ref:
        j = int(np.argmin([abs(z - w) for w in eig]))
        worst = max(worst, abs(z - eig.pop(j)) / abs(z))
    return worst


@pytest.mark.parametrize("conversion", ["paper", "exact"])
def test_implemented_loop_is_79_with_K2_kw_plus_kq_over_2(conversion):
    """The Jacobian of controller plus rigid body is closed_loop_79 (K2 = k_w + k_q/2) per axis,
    with no coupling between axes, and not the printed (79) (K2 = k_w + k_q)."""
    G = attitude_gains(**TABLE1, conversion=conversion)
    M = _jacobian(lambda x: _closed_loop_rhs(conversion, x), 9, 1e-6)
    blocks, off = _axis_blocks(M)
    assert off <= 1e-9
    for axis in range(3):
        k = (G.k_w[axis], G.k_q[axis], G.k_i[axis])
        model = np.array(closed_loop_79(*k))
        assert np.abs(blocks[axis] - model).max() <= 1e-9 * np.abs(model).max()
        printed = np.array(closed_loop_79_as_printed(*k))
        assert abs(blocks[axis][1, 1] - printed[1, 1]) == pytest.approx(k[1] / 2.0, rel=1e-9)


@pytest.mark.parametrize("axis", [0, 1, 2])
def test_exact_conversion_reproduces_the_lqr_closed_loop(axis):
    """The eigenvalues of the implemented controller plus rigid body, linearised numerically
    (central differences, k1 = 0, small attitude error), equal those of the LQR loop A - B K
    of (78) to 1e-9 with conversion = "exact"; with the (80) gains and with the cubic of the
    printed (79) they do not."""
    Acl, K = _lqr_closed_loop(axis)
    lqr = np.linalg.eigvals(Acl)
    found = {}
    for conversion in ("exact", "paper"):
        M = _jacobian(lambda x: _closed_loop_rhs(conversion, x), 9, 1e-6)
        found[conversion] = np.linalg.eigvals(_axis_blocks(M)[0][axis])
    print(f"\naxis {axis}: LQR {np.sort_complex(lqr)}; implemented, exact {np.sort_complex(found['exact'])}; "
          f"paper {np.sort_complex(found['paper'])}; exact vs LQR: {_match(found['exact'], lqr):.2g} relative")
    assert _match(found["exact"], lqr) <= 1e-9
    assert _match(found["paper"], lqr) > 1e-2
    # the previous conversion, the cubic of the printed (79): k_w^3 - K2 k_w^2 + (K1 - 1) k_w - K3
    k_w = max(r.real for r in np.roots([1.0, -K[1], K[0] - 1.0, -K[2]]) if abs(r.imag) < 1e-9)
    printed = (k_w, K[1] - k_w, K[2] / k_w)
    assert _match(np.linalg.eigvals(np.array(closed_loop_79(*printed))), lqr) > 1e-3
    # the pure-Python eigenvalues of gains.py agree with numpy's of the linearisation
    G = attitude_gains(**TABLE1, conversion="exact")
    assert _match(closed_loop_eigenvalues(G.k_w[axis], G.k_q[axis], G.k_i[axis]), found["exact"]) <= 1e-9


def test_paper_gains_80_as_implemented_have_the_errata_eigenvalues():
    """docs/ERRATA.md (79): the (80) gains, as implemented, give -116.64, -1.099, -0.390 (roll)."""
    M = _jacobian(lambda x: _closed_loop_rhs("paper", x), 9, 1e-6)
    eig = np.sort(np.linalg.eigvals(_axis_blocks(M)[0][0]).real)
    for got, want, tol in zip(eig, (-116.64, -1.099, -0.390), (0.005, 0.0005, 0.0005)):
        assert got == pytest.approx(want, abs=tol)


def _sampled_map(conversion, h):
    """The one-sample map of the loop as the FMUs run it: the controller samples at t_k and
    commits (advance(h)), the plant (RK4 substeps, hover thrust) integrates over [t_k, t_k + h)
    with the torque held. Linearised by central differences in (q_ve, e_w, q_i).

    q_i after the step is read through the torque at zero attitude and rate error, which is
    linear in q_i: y = C q_i, with C found by the same probe on controllers loaded with known
    q_i. Everything uses only public calls."""
    def probe(ctrl):
        return np.array(_torque(copy.deepcopy(ctrl), _IDENTITY, _Z3)[0])

    eps = 1e-6
    C = np.array([(probe(_controller(conversion, tuple(eps * e))) - probe(_controller(conversion, tuple(-eps * e))))
                  / (2 * eps) for e in np.eye(3)]).T
    m, g = 0.55, 9.81

    def step(x):
        ctrl = _controller(conversion, tuple(x[6:9]))
        plant = QuadrotorPlant(m=m, g=g, ground=False, p0=(0.0, 0.0, -10.0), q0=_quat_with_vector(x[0:3]),
                               w0=tuple(x[3:6]))
        tau, _, _ = _torque(ctrl, plant.q, plant.w)
        ctrl.advance(h)
        plant.step(h, m * g, tau)
        return np.concatenate([plant.q[:3], plant.w, np.linalg.solve(C, probe(ctrl))])

    return _jacobian(step, 9, eps)


@pytest.mark.parametrize("conversion, h, stable", [("paper", 0.01, True), ("exact", 0.01, False),
                                                    ("exact", 0.005, True)])
def test_sampled_loop_spectral_radius(conversion, h, stable):
    """docs/ERRATA.md: sampled at 100 Hz the (80) loop is stable (spectral radius 0.996), the
    LQR-reproducing gains are not (1.35); at 200 Hz they are (0.998). The numerically linearised
    one-step map of controller plus plant agrees with gains.sampled_loop, per axis, to 1e-9."""
    G = attitude_gains(**TABLE1, conversion=conversion)
    blocks, off = _axis_blocks(_sampled_map(conversion, h))
    assert off <= 1e-9
    rho = []
    for axis in range(3):
        k = (G.k_w[axis], G.k_q[axis], G.k_i[axis])
        model = np.array(sampled_loop(*k, h))
        assert np.abs(blocks[axis] - model).max() <= 1e-9 * np.abs(model).max()
        rho.append(max(abs(np.linalg.eigvals(blocks[axis]))))
        assert spectral_radius(model.tolist()) == pytest.approx(rho[-1], rel=1e-9)
    print(f"\n{conversion} at {1 / h:g} Hz: spectral radius per axis {[f'{r:.4f}' for r in rho]}")
    assert (max(rho) < 1.0) == stable


@pytest.mark.parametrize("axis", [0, 1, 2])
def test_paper_conversion_80_matches_K2_K3_but_not_K1(axis):
    """(80) as printed reproduces K2 and K3 of the printed (79), not K1 (docs/ERRATA.md); both
    closed loops are stable (continuous time)."""
    Acl, K = _lqr_closed_loop(axis)
    k_w, k_q, k_i = convert_paper(*K)
    A80 = np.array(closed_loop_79_as_printed(k_w, k_q, k_i))
    assert A80[1, 1] == pytest.approx(Acl[1, 1], rel=1e-12)
    assert A80[1, 2] == pytest.approx(Acl[1, 2], rel=1e-12)
    assert abs(A80[1, 0] - Acl[1, 0]) > 1.0
    assert np.linalg.eigvals(A80).real.max() < 0
    assert np.linalg.eigvals(np.array(closed_loop_79(k_w, k_q, k_i))).real.max() < 0
    assert np.linalg.eigvals(Acl).real.max() < 0


def test_table1_attitude_gains_paper_and_exact():
    paper = attitude_gains(**TABLE1, conversion="paper")
    exact = attitude_gains(**TABLE1, conversion="exact")
    assert (paper.k_w[0], paper.k_q[0], paper.k_i[0]) == pytest.approx((1.092, 234.08, 91.56), abs=0.01)
    assert (exact.k_w[0], exact.k_q[0], exact.k_i[0]) == pytest.approx((234.52, 1.302, 0.4264), abs=0.005)


def _random_unit(rng):
    q = [rng.gauss(0, 1) for _ in range(4)]
    n = math.sqrt(sum(x * x for x in q))
    return tuple(x / n for x in q)


def test_error_quaternion_57_and_matrix_28():
    """e_q = q_d^-1 (x) q gives R(e_q) = R_d^T R, i.e. R~ = R^T R_d = R(e_q)^T."""
    rng = random.Random(0)
    ctrl = BacksteppingAttitudeController()
    for _ in range(1000):
        q, q_d = _random_unit(rng), _random_unit(rng)
        e_q = ctrl.error(q, q_d)
        lhs = np.array(rotation(e_q))
        rhs = np.array(matmul(transpose(rotation(q_d)), rotation(q)))
        assert np.abs(lhs - rhs).max() < 1e-12


def test_error_kinematics_59_against_finite_differences():
    """d/dt e_q = 1/2 Xi(e_q) e_w with e_w = w - R~ w_d, along random rotations."""
    rng = random.Random(1)
    ctrl = BacksteppingAttitudeController()
    for _ in range(200):
        q, q_d = _random_unit(rng), _random_unit(rng)
        w = tuple(rng.uniform(-3, 3) for _ in range(3))
        w_d = tuple(rng.uniform(-3, 3) for _ in range(3))
        h = 1e-6

        def at(s):
            # exact propagation for constant body rates: q(s) = q (x) exp(w s / 2)
            def advance(qq, ww):
                n = math.sqrt(sum(x * x for x in ww))
                return qmul(qq, q_axis_angle(tuple(x / n for x in ww), n * s))
            return ctrl.error(advance(q, w), advance(q_d, w_d))

        fd = (np.array(at(h)) - np.array(at(-h))) / (2 * h)
        e_q = ctrl.error(q, q_d)
        R_tilde = transpose(rotation(e_q))
        Rwd = matvec(R_tilde, w_d)
        e_w = tuple(w[i] - Rwd[i] for i in range(3))
        assert np.allclose(fd, qdot(e_q, e_w), atol=1e-8)


def _attitude_step(angle, conversion="paper", duration=20.0, h=0.01):
    ctrl = BacksteppingAttitudeController(k1=0.0, conversion=conversion)
    plant = QuadrotorPlant(ground=False, p0=(0.0, 0.0, -10.0))
    q_d = q_axis_angle((0.6, 0.8, 0.0), angle)
    q4e, angles = [], []
    for k in range(int(duration / h)):
        tau, e_q, e_w = ctrl.compute(plant.q, plant.w, q_d, (0, 0, 0), (0, 0, 0), (0, 0, 0), (0, 0, 0),
                                     (0, 0, 0), (0, 0, 0))
        q4e.append(e_q[3])
        angles.append(2.0 * math.atan2(math.sqrt(sum(x * x for x in e_q[:3])), abs(e_q[3])))
        ctrl.advance(h)
        plant.step(h, plant.m * plant.g, tau)
    return np.array(q4e), np.array(angles)


def test_90_degree_step_converges_without_unwinding():
    q4e, angle = _attitude_step(math.pi / 2)
    assert np.all(q4e > 0)                       # never crosses to the other hemisphere
    assert angle[-1] < math.radians(0.5)
    # no unwinding: the error angle never grows past its initial 90 degrees
    assert angle.max() <= math.radians(90.0) + 1e-9


def test_latch_picks_the_near_equilibrium_for_q_and_minus_q():
    """The same attitude as -q: the latch (65) flips sigma, so no full turn is made."""
    ctrl = BacksteppingAttitudeController(k1=0.0)
    q_d = q_axis_angle((1.0, 0.0, 0.0), 0.3)
    q = tuple(-x for x in (0.0, 0.0, 0.0, 1.0))
    first = ctrl.compute(q, (0, 0, 0), q_d, (0, 0, 0), (0, 0, 0), (0, 0, 0), (0, 0, 0), (0, 0, 0), (0, 0, 0))
    assert ctrl.sign() == -1.0 and ctrl.sigma == 0.0      # computed, not latched: compute is pure
    again = ctrl.compute(q, (0, 0, 0), q_d, (0, 0, 0), (0, 0, 0), (0, 0, 0), (0, 0, 0), (0, 0, 0), (0, 0, 0))
    assert again == first
    ctrl.advance(0.0)
    assert ctrl.sigma == -1.0                              # latched at the first active sample
    q4e, angle = [], []
    plant = QuadrotorPlant(ground=False, p0=(0.0, 0.0, -10.0), q0=q)
    for _ in range(1500):
        tau, e_q, _ = ctrl.compute(plant.q, plant.w, q_d, (0, 0, 0), (0, 0, 0), (0, 0, 0), (0, 0, 0),
                                   (0, 0, 0), (0, 0, 0))
        q4e.append(e_q[3])
        ctrl.advance(0.01)
        plant.step(0.01, plant.m * plant.g, tau)
    assert max(q4e) < 0                          # stays near e_q = [0, -1]
    assert abs(q4e[-1] + 1.0) < 1e-4


def test_invalid_inertia_is_refused():
    with pytest.raises(ParameterError) as err:
        BacksteppingAttitudeController(J=((1e-3, 1e-4, 0), (0, 1e-3, 0), (0, 0, 1e-3)))
    assert err.value.name == "J"
    with pytest.raises(ParameterError) as err:
        BacksteppingAttitudeController(conversion="other")
    assert err.value.name == "conversion"


# --------------------------------------------------------------------------- (61), (62) in closed loop

def _rigid_body_and_q_d(q, w, q_d, w_d, w_d_dot, tau, J, s):
    """q, w of the rigid body (5) under the constant torque tau, and q_d turning at
    w_d + s' w_d_dot, integrated from 0 to s (scipy)."""
    from scipy.integrate import solve_ivp
    Jm = np.array(J)
    Ji = np.linalg.inv(Jm)

    def qprod(a, b):     # Hamilton product, scalar last (37)
        av, a4, bv, b4 = a[:3], a[3], b[:3], b[3]
        return np.concatenate([a4 * bv + b4 * av + np.cross(av, bv), [a4 * b4 - av @ bv]])

    def f(t, y):
        qq, ww, qd = y[0:4], y[4:7], y[7:11]
        wd = np.asarray(w_d) + t * np.asarray(w_d_dot)
        return np.concatenate([0.5 * qprod(qq, np.append(ww, 0.0)),
                               Ji @ (np.asarray(tau) - np.cross(ww, Jm @ ww)),
                               0.5 * qprod(qd, np.append(wd, 0.0))])

    y0 = np.concatenate([q, w, q_d])
    y = solve_ivp(f, (0.0, s), y0, method="DOP853", rtol=1e-13, atol=1e-15).y[:, -1]
    return y[0:4], y[4:7], y[7:11], np.asarray(w_d) + s * np.asarray(w_d_dot)


def _e_w(q, w, q_d, w_d):
    """(58): e_w = w - R~ w_d with R~ = R^T R_d (27)."""
    from quadfmu.report.lyapunov import rotation as R
    return np.asarray(w) - R(q / np.linalg.norm(q)).T @ R(q_d / np.linalg.norm(q_d)) @ np.asarray(w_d)


def test_torque_61_gives_e_w_dot_equal_to_tau_n_62_in_the_closed_loop():
    """Along the whole loop (saturated entry, then a lemniscate, k1 = 0.02 and the full K_Delta,
    so the backstepping coupling is active and w_d, w_d_dot are not zero): the torque (61),
    applied to the rigid body (5), makes e_w (58) change at tau_n (62). e_w_dot is taken by
    central differences of the rigid body and q_d integrated with scipy, w_d moving at w_d_dot."""
    from tests.closed_loop import fly
    from quadfmu.controllers.position import SaturatedPositionController
    from quadfmu.controllers.reference import ReferenceGenerator
    att = BacksteppingAttitudeController(k1=0.02)
    samples = []

    def record(t, plant, r, cmd, tau):
        if round(t / 0.01) % 7 == 0:
            samples.append((t, plant.q, plant.w, cmd, tau, att.tau_n))

    ref = ReferenceGenerator(kind="lemniscate", p0=(-1.0, -1.0, -0.8), t_start=2.0, laps=0.25)
    fly(6.0, reference=ref, plant=QuadrotorPlant(ground=False, p0=(0.0, 0.0, -0.5)),
        position=SaturatedPositionController(coupling="full"), attitude=att, record=record)
    J = att.J
    d = 1e-5
    worst = 0.0
    coupling = max(np.abs(np.array(c.K_delta)).max() for _, _, _, c, _, _ in samples)
    assert coupling > 0.1                   # K_Delta matters along this flight
    for t, q, w, c, tau, tau_n in samples:
        plus = _rigid_body_and_q_d(q, w, c.q_d, c.w_d, c.w_d_dot, tau, J, d)
        minus = _rigid_body_and_q_d(q, w, c.q_d, c.w_d, c.w_d_dot, tau, J, -d)
        fd = (_e_w(*plus) - _e_w(*minus)) / (2 * d)
        err = np.abs(fd - np.array(tau_n)).max()
        worst = max(worst, err / (1.0 + np.abs(tau_n).max()))
        assert err <= 1e-6 * (1.0 + np.abs(tau_n).max()), (t, fd, tau_n)
    print(f"\n{len(samples)} samples: largest |e_w_dot - tau_n| / (1 + |tau_n|) = {worst:.2e}")
