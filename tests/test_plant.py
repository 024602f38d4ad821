"""Physical properties of the rigid-body plant of eqs. (2) and (5)."""
import math

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st
from scipy.integrate import solve_ivp

from quadfmu.plant import kinematics as kin
from quadfmu.plant.dynamics import QuadrotorPlant
from quadfmu.plant.validation import ParameterError

M = 0.55
G = 9.81
# A full-rank, non-spherical inertia with products of inertia (kg m^2).
J_FULL = ((2.2e-3, 1.5e-4, -8e-5), (1.5e-4, 2.9e-3, 1.2e-4), (-8e-5, 1.2e-4, 5.3e-3))


def R_np(q):
    """Rotation matrix body -> inertial from a scalar-last quaternion (numpy, independent
    of the code under test)."""
    x, y, z, w = np.asarray(q) / np.linalg.norm(q)
    qv = np.array([x, y, z])
    S = np.array([[0, -z, y], [z, 0, -x], [-y, x, 0]])
    return (w * w - qv @ qv) * np.eye(3) + 2 * np.outer(qv, qv) + 2 * w * S


def tilted_q():
    return kin.qnormalize(kin.qmul(kin.q_axis_angle((0.0, 0.0, 1.0), 0.7),
                                   kin.qmul(kin.q_axis_angle((0.0, 1.0, 0.0), 0.4),
                                            kin.q_axis_angle((1.0, 0.0, 0.0), -0.3))))


def run(plant, h, n, T, tau=(0.0, 0.0, 0.0), b=(0.0, 0.0, 0.0)):
    for _ in range(n):
        plant.step(h, T, tau, b)


# --------------------------------------------------------------------- hover / fall
def test_hover_stays_put():
    plant = QuadrotorPlant(p0=(0.0, 0.0, -1.0), ground=False)
    run(plant, 0.01, 6000, M * G)
    assert np.max(np.abs(np.subtract(plant.p, (0.0, 0.0, -1.0)))) < 1e-9
    assert np.max(np.abs(plant.v)) < 1e-10
    assert plant.q == (0.0, 0.0, 0.0, 1.0) and plant.w == (0.0, 0.0, 0.0)


@pytest.mark.parametrize("b", [(0.0, 0.0, 0.0), (0.55, -0.3, -0.65)])
@pytest.mark.parametrize("q0", [(0.0, 0.0, 0.0, 1.0), "tilted"])
def test_free_fall(b, q0):
    """T = 0: the inertial acceleration is g e3 + b whatever the attitude, so
    p(t) = p0 + 1/2 (g e3 + b) t^2 (RK4 integrates a quadratic exactly)."""
    q0 = tilted_q() if q0 == "tilted" else q0
    p0 = np.array([0.3, -0.2, -50.0])
    plant = QuadrotorPlant(p0=tuple(p0), q0=q0, ground=False)
    acc = np.array([0.0, 0.0, G]) + np.array(b)
    for k in range(1, 301):
        plant.step(0.01, 0.0, (0.0, 0.0, 0.0), b)
        if k % 50 == 0:
            t = 0.01 * k
            expected = p0 + 0.5 * acc * t * t
            assert np.allclose(plant.p, expected, rtol=0.0, atol=1e-11)
            assert np.allclose(R_np(plant.q) @ np.array(plant.v), acc * t, rtol=0, atol=1e-11)


def test_negative_thrust_is_clipped_and_counted():
    a = QuadrotorPlant(p0=(0.0, 0.0, -5.0), ground=False)
    b = QuadrotorPlant(p0=(0.0, 0.0, -5.0), ground=False)
    run(a, 0.01, 50, -3.0)
    run(b, 0.01, 50, 0.0)
    assert a.state()[:14] == b.state()[:14]
    assert (a.clipped_T, a.clipped_tau, b.clipped_T) == (50, 0, 0)


# ------------------------------------------------------------------ actuator limits
def _commands(n, seed):
    rng = np.random.default_rng(seed)
    return [(float(rng.uniform(0.0, 2.5 * M * G)), tuple(rng.uniform(-0.02, 0.02, 3)),
             (0.0, 0.0, 0.0)) for _ in range(n)]


def test_limits_that_are_never_reached_change_nothing():
    """The default (no limits) and limits above every command give bit-identical runs
    and count no clipped step."""
    cmds = _commands(300, 1)
    kw = dict(J=J_FULL, p0=(0.0, 0.0, -20.0), q0=tilted_q(), ground=False)
    a, b = QuadrotorPlant(**kw), QuadrotorPlant(**kw, T_max=1e3, tau_max=(1.0, 1.0, 1.0))
    for u in cmds:
        a.step(0.01, *u)
        b.step(0.01, *u)
    assert a.state() == b.state()
    assert (b.clipped_T, b.clipped_tau) == (0, 0)


def test_commands_beyond_the_limits_are_applied_at_the_limits_and_counted():
    """A limited plant fed any commands flies exactly as an unlimited plant fed the
    clipped commands min(T, T_max) and sign(tau_i) min(|tau_i|, tau_max_i); each step with
    a clipped thrust (torque) adds one to clipped_T (clipped_tau)."""
    T_max, tau_max = 1.6 * M * G, (0.01, 0.015, 0.005)
    cmds = _commands(400, 2)
    kw = dict(J=J_FULL, p0=(0.0, 0.0, -20.0), q0=tilted_q(), ground=False)
    lim = QuadrotorPlant(**kw, T_max=T_max, tau_max=tau_max)
    free = QuadrotorPlant(**kw)
    n_T = n_tau = 0
    for T, tau, b in cmds:
        clipped = tuple(max(-m, min(m, x)) for x, m in zip(tau, tau_max))
        n_T += T > T_max
        n_tau += clipped != tau
        assert lim.derivative(lim.p, lim.v, lim.q, lim.w, T, tau) == \
            free.derivative(lim.p, lim.v, lim.q, lim.w, min(T, T_max), clipped)
        lim.step(0.01, T, tau, b)
        free.step(0.01, min(T, T_max), clipped, b)
        assert lim.state()[:14] == free.state()[:14]
    assert 50 < n_T < 400 and 50 < n_tau < 400
    assert (lim.clipped_T, lim.clipped_tau) == (n_T, n_tau)
    lim.reset()
    assert (lim.clipped_T, lim.clipped_tau) == (0, 0)


def test_a_thrust_limit_bounds_the_climb():
    """With T clipped to T_max the vertical acceleration of a level vehicle is at most
    T_max/m - g, whatever the command: z(t) = z0 - (T_max/m - g) t^2/2 exactly (RK4
    integrates a quadratic exactly)."""
    plant = QuadrotorPlant(p0=(0.0, 0.0, -1.0), ground=False, T_max=6.5)
    run(plant, 0.01, 100, 50.0)
    a = 6.5 / M - G
    assert plant.p[2] == pytest.approx(-1.0 - 0.5 * a * 1.0, abs=1e-9)
    assert plant.clipped_T == 100


# ---------------------------------------------------------------- conservation laws
def invariants(plant):
    J = np.array(plant.J)
    w = np.array(plant.w)
    return R_np(plant.q) @ J @ w, 0.5 * w @ J @ w


def spin_drift(h, duration=4.0):
    plant = QuadrotorPlant(J=J_FULL, q0=tilted_q(), w0=(3.0, -2.0, 5.0), ground=False,
                           p0=(0.0, 0.0, -10.0))
    L0, E0 = invariants(plant)
    dL = dE = 0.0
    for _ in range(int(round(duration / h))):
        plant.step(h, 0.0)
        L, E = invariants(plant)
        dL = max(dL, np.linalg.norm(L - L0) / np.linalg.norm(L0))
        dE = max(dE, abs(E - E0) / E0)
    return dL, dE


def test_torque_free_spin_conserves_momentum_and_energy():
    """Torque-free rigid body: the inertial angular momentum R J w and the kinetic
    energy 1/2 w.J w are constant. RK4 does not conserve them exactly: its relative
    local error per substep is about (|w| h_s)^5 / 120, with |w| h_s = 6.2 * 0.0025
    ~ 0.016, so over 1600 substeps (4 s) the drift is at most ~ 1600 * 0.016^5 / 120
    ~ 1.4e-8. Tolerance: relative 1e-8. That the drift is the integrator's is
    confirmed by halving the step: it must shrink by at least 8 (RK4: about 16)."""
    dL1, dE1 = spin_drift(0.01)
    dL2, dE2 = spin_drift(0.005)
    assert dL1 < 1e-8 and dE1 < 1e-8
    assert dL2 < dL1 / 8 and dE2 < dE1 / 8


# ------------------------------------------------------------------ order of RK4
def test_rk4_convergence_order():
    """Error at t = 1 s against solve_ivp (DOP853, rtol = atol = 1e-13) on the same
    equations: halving the substep divides it by 2^4, i.e. observed order ~ 4."""
    J = J_FULL
    T, tau, b = 7.0, (2e-3, -1.5e-3, 1e-3), (0.3, -0.2, 0.4)
    p0, v0, q0, w0 = (0.1, 0.2, -3.0), (1.0, -0.5, 0.3), tilted_q(), (3.0, -2.0, 5.0)
    plant = QuadrotorPlant(J=J, ground=False, p0=p0, v0=v0, q0=q0, w0=w0, substeps=1)

    def rhs(_t, y):
        d = plant.derivative(y[0:3], y[3:6], y[6:10], y[10:13], T, tau, b)
        return np.concatenate(d)

    y0 = np.concatenate([p0, v0, q0, w0])
    ref = solve_ivp(rhs, (0.0, 1.0), y0, method="DOP853", rtol=1e-13, atol=1e-13).y[:, -1]

    def error(h):
        plant.reset()
        run(plant, h, int(round(1.0 / h)), T, tau, b)
        return np.max(np.abs(np.array(plant.state()[:13]) - ref))

    e1, e2 = error(0.02), error(0.01)
    order = math.log2(e1 / e2)
    assert 3.5 < order < 4.5, (e1, e2, order)
    assert e2 > 1e-10                 # well above the reference's own error


# ------------------------------------------------------------------------ ground
@pytest.mark.parametrize("q0", [(0.0, 0.0, 0.0, 1.0), "tilted"])
@pytest.mark.parametrize("thrust", [0.0, 0.5 * M * G, 0.999 * M * G, M * G])
def test_resting_on_ground_stays_exactly_at_rest(q0, thrust):
    q0 = tilted_q() if q0 == "tilted" else q0
    plant = QuadrotorPlant(p0=(0.4, -0.3, 0.0), q0=q0)
    assert plant.landed
    before = plant.state()
    run(plant, 0.01, 500, thrust, (1e-3, -2e-3, 3e-3))
    assert plant.state() == before and plant.landed


def test_lift_off_with_thrust_above_weight():
    """T = 1.1 m g on level ground: net upward acceleration 0.1 g, i.e. p_z = -0.05 g t^2."""
    plant = QuadrotorPlant(p0=(0.0, 0.0, 0.0))
    run(plant, 0.01, 100, 0.5 * M * G)           # rest first
    assert plant.landed
    for k in range(1, 101):
        plant.step(0.01, 1.1 * M * G)
        t = 0.01 * k
        assert not plant.landed
        assert abs(plant.p[2] - (-0.5 * 0.1 * G * t * t)) < 1e-12
        assert abs(plant.v[2] - (-0.1 * G * t)) < 1e-12


def test_touchdown_is_inelastic_and_then_rests():
    plant = QuadrotorPlant(p0=(1.0, 2.0, -1.0), w0=(0.5, 0.0, 0.0))
    run(plant, 0.01, 100, 0.0)                   # falls 1 m in ~0.45 s
    assert plant.landed
    assert plant.p[2] == 0.0 and plant.v == (0.0, 0.0, 0.0) and plant.w == (0.0, 0.0, 0.0)
    before = plant.state()
    run(plant, 0.01, 100, 0.0)
    assert plant.state() == before


# ---------------------------------------------------------------- body frame check
def test_inertial_acceleration_matches_newton():
    """p_ddot (central second differences of p) = -(T/m) R e3 + g e3 + b, for a tilted,
    spinning, translating vehicle. Difference error h^2/12 max|p''''|: p'''' ~
    (T/m) |w|^2 ~ 13 * 40 = 500 m/s^4, so with h = 1e-3 it is ~ 5e-5 m/s^2; tolerance 2e-4."""
    T, b = 7.0, (0.2, -0.1, 0.3)
    tau = (1e-3, 2e-3, -1e-3)
    h = 1e-3
    plant = QuadrotorPlant(J=J_FULL, ground=False, p0=(0.0, 0.0, -5.0), v0=(1.0, -2.0, 0.5),
                           q0=tilted_q(), w0=(3.0, -2.0, 5.0))
    ps, qs = [], []
    for _ in range(400):
        ps.append(np.array(plant.p))
        qs.append(plant.q)
        plant.step(h, T, tau, b)
    ps = np.array(ps)
    worst = 0.0
    for i in range(1, len(ps) - 1):
        acc_fd = (ps[i + 1] - 2 * ps[i] + ps[i - 1]) / h**2
        newton = -(T / M) * R_np(qs[i])[:, 2] + np.array([0.0, 0.0, G]) + np.array(b)
        worst = max(worst, np.max(np.abs(acc_fd - newton)))
    assert worst < 2e-4


@settings(max_examples=50, deadline=None)
@given(st.lists(st.floats(-3, 3), min_size=13, max_size=13), st.floats(0, 10))
def test_derivative_matches_independent_formulas(x, T):
    plant = QuadrotorPlant(J=J_FULL, ground=False)
    v, q, w = np.array(x[0:3]), np.array(x[3:7]), np.array(x[7:10])
    if np.linalg.norm(q) < 0.1:
        q = np.array([0.0, 0.0, 0.0, 1.0])
    q = q / np.linalg.norm(q)
    tau, b = np.array(x[10:13]) * 1e-2, np.array([0.1, -0.2, 0.3])
    pd, vd, qd, wd = plant.derivative((0, 0, 0), tuple(v), tuple(q), tuple(w), T, tuple(tau),
                                      tuple(b))
    R = R_np(q)
    J = np.array(J_FULL)
    e3 = np.array([0.0, 0.0, 1.0])
    assert np.allclose(pd, R @ v, atol=1e-12)
    assert np.allclose(vd, -np.cross(w, v) - T / M * e3 + R.T @ (G * e3 + b), atol=1e-10)
    Xi = np.vstack([q[3] * np.eye(3) + np.array([[0, -q[2], q[1]], [q[2], 0, -q[0]],
                                                 [-q[1], q[0], 0]]), -q[:3]])
    assert np.allclose(qd, 0.5 * Xi @ w, atol=1e-12)
    assert np.allclose(wd, np.linalg.solve(J, tau - np.cross(w, J @ w)), rtol=1e-9, atol=1e-9)
    # R_dot = R [w x] (docs/ERRATA.md): check through the quaternion rate
    eps = 1e-7
    Rdot = (R_np(q + eps * np.array(qd)) - R_np(q - eps * np.array(qd))) / (2 * eps)
    assert np.allclose(Rdot, R @ np.array([[0, -w[2], w[1]], [w[2], 0, -w[0]],
                                           [-w[1], w[0], 0]]), atol=1e-6)


# --------------------------------------------------------------------- parameters
@pytest.mark.parametrize("kwargs,name", [
    (dict(m=0.0), "m"), (dict(m=-1.0), "m"), (dict(m=float("nan")), "m"),
    (dict(J=((1e-3, 1e-4, 0), (0, 1e-3, 0), (0, 0, 1e-3))), "J"),                # asymmetric
    (dict(J=((1e-3, 2e-3, 0), (2e-3, 1e-3, 0), (0, 0, 1e-3))), "J"),             # indefinite
    (dict(J=((1e-3, 0, 0), (0, -1e-3, 0), (0, 0, 1e-3))), "J"),
    (dict(J=((1e-3, 0, 0), (0, 0.0, 0), (0, 0, 1e-3))), "J"),                    # singular
    (dict(J=((1e-3, 0, 0), (0, float("inf"), 0), (0, 0, 1e-3))), "J"),
    (dict(g=0.0), "g"), (dict(substeps=0), "substeps"), (dict(substeps=2.5), "substeps"),
    (dict(q0=(0, 0, 0, 0)), "q0"), (dict(p0=(0, 0, 0.1)), "p0"), (dict(v0=(0, 0)), "v0"),
    (dict(T_max=-1.0), "T_max"), (dict(T_max=float("nan")), "T_max"),
    (dict(tau_max=(0.1, -0.1, 0.1)), "tau_max"), (dict(tau_max=(0.1, 0.1)), "tau_max"),
])
def test_parameter_errors_name_the_parameter(kwargs, name):
    with pytest.raises(ParameterError) as info:
        QuadrotorPlant(**kwargs)
    assert info.value.name == name
    assert f"'{name}'" in str(info.value)


def test_inertia_inverse_and_diagonal_shorthand():
    plant = QuadrotorPlant(J=J_FULL)
    assert np.allclose(np.array(plant.Jinv) @ np.array(J_FULL), np.eye(3), atol=1e-12)
    assert QuadrotorPlant(J=(2.2e-3, 2.9e-3, 5.3e-3)).J == QuadrotorPlant().J
    assert QuadrotorPlant(q0=(0, 0, 0, 2.0)).q == (0.0, 0.0, 0.0, 1.0)


# -------------------------------------------------------------------- state I/O
def test_state_round_trip_is_bit_identical():
    kw = dict(J=J_FULL, p0=(0.0, 0.0, -0.5), q0=tilted_q(), w0=(0.3, -0.2, 0.5))
    a = QuadrotorPlant(**kw)
    inputs = [(M * G * (0.8 + 0.4 * math.sin(0.1 * k)), (1e-4 * math.cos(k), 0.0, 1e-4),
               (0.1, 0.0, 0.0)) for k in range(600)]
    for u in inputs[:200]:
        a.step(0.01, *u)
    snap = a.state()
    assert len(snap) == 16
    for u in inputs[200:]:
        a.step(0.01, *u)
    b = QuadrotorPlant(**kw)
    b.set_state(snap)
    assert b.state() == snap
    for u in inputs[200:]:
        b.step(0.01, *u)
    assert b.state() == a.state()
    b.reset()
    assert b.state() == QuadrotorPlant(**kw).state()
