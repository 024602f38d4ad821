"""The paper's Lyapunov functions evaluated along a flight, from their definitions.

Everything here is written from the paper (equation numbers in the comments) and
docs/ERRATA.md, with numpy and scipy, independently of the controllers' own code: the
controllers provide only their parameters, their states (eta, q_i, the sign sigma)
and the signals they exchange (K_Delta, e_q, e_w, k_min). It serves the Lyapunov
test (tests/test_lyapunov.py) and the fidelity tables (quadfmu.report.fidelity).

With x_p = e_p, x_v = R e_v (A5), u1 = k_p x_p + k_v x_v, u2 = k_eta eta_s,
s1 = s(u1, eps1 k_min) (44) and x_s = [s1; x_v]:

* V_s1 (A8) = 1/2 x_s^T P_s x_s + (1/k_c) int_0^|u1| mu kappa + (1/k_eta) int_0^|u2| mu kappa,
  k_c = k_p / c (Appendix B);
* W = -x_s^T Q_m x_s with Q_m of (A11), M of (47) at u1;
* G = dV_s1/dx_v = k_v M (a s1 - b x_v) + (c k_v / k_p - b) s1 + c x_v (docs/ERRATA.md on (67));
* Delta (29) = 2 ([q_ve x] + q4e I) [q_ve x] theta, theta = R^T (g e3 - p_d_ddot);
* x3 (70) = sigma e_w + 2 k1 [theta x]([q_ve x] - q4e I) K_Delta^T + K_q q_ve + K_i q_i;
* V3 (71) = k1 V_s1 + x2^T x2 + 1/2 q_i^T K_i q_i + 1/2 x3^T x3 (66), x2 = [q_ve; 1 - |q4e|];
* (74): V3_dot = k1 W - q_ve^T K_q q_ve - x3^T K_w x3.

Along the true dynamics x_v_dot = u_sl - R Delta, V3_dot - (74) = -k1 (G - K_Delta_i)^T R Delta,
where K_Delta_i = R K_Delta^T is the K_Delta the controller used (inertial): zero when
K_Delta is the gradient G, -k1 k_v (M (a s1 - b x_v))^T R Delta with (67) as printed.
Without the attitude integral (use_integral = False) the terms in q_i are absent. Without
a position law (attitude alone) V_s1, W and K_Delta are absent.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import integrate

E3 = np.array([0.0, 0.0, 1.0])


def skew(a) -> np.ndarray:
    return np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])


def rotation(q) -> np.ndarray:
    """R(q) body to inertial, scalar last (docs/ERRATA.md conventions)."""
    qv, q4 = np.asarray(q[:3], float), float(q[3])
    return (q4 * q4 - qv @ qv) * np.eye(3) + 2.0 * np.outer(qv, qv) + 2.0 * q4 * skew(qv)


def kappa(r: float, k: float, p: float) -> float:
    """kappa of (44) for ||x|| = r: (r^p / k^p + 1)^(-1/p)."""
    if r <= k:
        return (1.0 + (r / k) ** p) ** (-1.0 / p)
    return (k / r) * (1.0 + (k / r) ** p) ** (-1.0 / p)


def sat(x, k: float, p: float) -> np.ndarray:
    """s(x, k) of (44)."""
    x = np.asarray(x, float)
    return x * kappa(float(np.linalg.norm(x)), k, p)


def jacobian(x, k: float, p: float) -> np.ndarray:
    """M = ds/dx of (47): kappa (I - ||x||^(p-2) / (||x||^p + k^p) x x^T)."""
    x = np.asarray(x, float)
    r = float(np.linalg.norm(x))
    if r == 0.0:
        return np.eye(3)
    beta = 1.0 / (1.0 + (k / r) ** p) if r > k else (r / k) ** p / (1.0 + (r / k) ** p)
    return kappa(r, k, p) * (np.eye(3) - beta / (r * r) * np.outer(x, x))


def radial(r: float, k: float, p: float) -> float:
    """int_0^r mu kappa(mu) d mu, the radial terms of (A8)."""
    if r <= 0.0:
        return 0.0
    f = lambda mu: mu * kappa(mu, k, p)    # noqa: E731
    if not 0.0 < k < r:
        return integrate.quad(f, 0.0, r, epsabs=0.0, epsrel=1e-13, limit=200)[0]
    # the knee of kappa at mu = k: integrate on both sides of it
    return (integrate.quad(f, 0.0, k, epsabs=0.0, epsrel=1e-13, limit=200)[0]
            + integrate.quad(f, k, r, epsabs=0.0, epsrel=1e-13, limit=200)[0])


@dataclass
class Sample:
    """What the Lyapunov functions need at one instant t_k."""
    t: float
    p: tuple
    v: tuple
    q: tuple
    w: tuple
    p_d: tuple
    v_d: tuple
    a_d: tuple
    eta: tuple            # eta_s of the position law at t_k
    k_min: float
    K_delta: tuple        # body frame, as the attitude controller received it
    e_q: tuple
    e_w: tuple
    q_i: tuple
    sigma: float


@dataclass
class Terms:
    V_s1: float
    V3: float
    Y74: float            # V3_dot by (74)
    leftover: float       # -k1 (G - K_Delta_i)^T R Delta: V3_dot - (74) along the true dynamics
    G: np.ndarray         # dV_s1 / dx_v, inertial
    W: float              # -x_s^T Q_m x_s of (A11)


class Lyapunov:
    """V3 (71) and its derivative (74) for a position law with the parameters of ``position``
    (SaturatedPositionController or None for the attitude loop alone) and an attitude law
    with the parameters of ``attitude`` (BacksteppingAttitudeController)."""

    def __init__(self, position, attitude):
        self.pos = position
        G = attitude.gains
        self.k_w, self.k_q, self.k_i = (np.array(x, float) for x in (G.k_w, G.k_q, G.k_i))
        self.k1 = attitude.k1 if position is not None else 0.0
        self.g = attitude.g
        self.att_integral = attitude.use_integral

    def position_terms(self, s: Sample):
        """(V_s1, W, G, x_v) of (A8), (A11) and the gradient G."""
        P = self.pos
        Gn = P.gains
        k_p, k_v, k_eta, a, b, c = Gn.k_p, Gn.k_v, Gn.k_eta, Gn.a, Gn.b, Gn.c
        R = rotation(s.q)
        x_p = np.subtract(s.p, s.p_d)
        x_v = R @ np.asarray(s.v) - np.asarray(s.v_d)
        u1 = k_p * x_p + k_v * x_v
        k1 = P.eps1 * s.k_min
        s1 = sat(u1, k1, P.p)
        xs = np.concatenate([s1, x_v])
        I3 = np.eye(3)
        Ps = np.block([[a * I3, -b * I3], [-b * I3, c * I3]])
        k_c = k_p / c
        V = 0.5 * xs @ Ps @ xs + radial(float(np.linalg.norm(u1)), k1, P.p) / k_c
        if P.use_integral:
            u2 = k_eta * np.asarray(s.eta)
            V += radial(float(np.linalg.norm(u2)), P.eps2 * s.k_min, P.p) / k_eta
        M = jacobian(u1, k1, P.p)
        off = -0.5 * (a * k_p + k_v * b)
        Qm = (np.block([[M, 0 * I3], [0 * I3, M]]) @ np.block([[a * k_v * I3, off * I3], [off * I3, b * k_p * I3]])
              + np.block([[(c * k_v / k_p - b) * I3, 0 * I3], [0 * I3, 0 * I3]]))          # (A11)
        W = -xs @ Qm @ xs
        grad = k_v * M @ (a * s1 - b * x_v) + (c * k_v / k_p - b) * s1 + c * x_v
        return V, W, grad, R

    def coupling_leftover(self, s: Sample) -> float:
        """-k1 (G - K_Delta_i)^T R Delta alone (no quadrature): V3_dot - (74) along the true
        dynamics when the angular acceleration in w_d_dot is exact."""
        Gn = self.pos.gains
        R = rotation(s.q)
        x_v = R @ np.asarray(s.v) - np.asarray(s.v_d)
        u1 = Gn.k_p * np.subtract(s.p, s.p_d) + Gn.k_v * x_v
        k1 = self.pos.eps1 * s.k_min
        s1 = sat(u1, k1, self.pos.p)
        grad = (Gn.k_v * jacobian(u1, k1, self.pos.p) @ (Gn.a * s1 - Gn.b * x_v)
                + (Gn.c * Gn.k_v / Gn.k_p - Gn.b) * s1 + Gn.c * x_v)
        q_ve, q4e = np.asarray(s.e_q[:3], float), float(s.e_q[3])
        theta = R.T @ (self.g * E3 - np.asarray(s.a_d))
        Delta = 2.0 * (skew(q_ve) + q4e * np.eye(3)) @ skew(q_ve) @ theta
        return float(-self.k1 * (grad - R @ np.asarray(s.K_delta, float)) @ (R @ Delta))

    def terms(self, s: Sample) -> Terms:
        q_ve, q4e = np.asarray(s.e_q[:3], float), float(s.e_q[3])
        sigma = s.sigma
        e_w = np.asarray(s.e_w, float)
        q_i = np.asarray(s.q_i, float) if self.att_integral else np.zeros(3)
        k_i = self.k_i if self.att_integral else np.zeros(3)
        V2 = q_ve @ q_ve + (1.0 - abs(q4e)) ** 2 + 0.5 * q_i @ (k_i * q_i)                 # (66)
        x3 = sigma * e_w + self.k_q * q_ve + k_i * q_i                                         # (70)
        V_s1 = W = leftover = 0.0
        grad = np.zeros(3)
        if self.pos is not None:
            V_s1, W, grad, R = self.position_terms(s)
            theta = R.T @ (self.g * E3 - np.asarray(s.a_d))                                   # (29)
            K = np.asarray(s.K_delta, float)
            x3 = x3 + 2.0 * self.k1 * skew(theta) @ (skew(q_ve) - q4e * np.eye(3)) @ K
            Delta = 2.0 * (skew(q_ve) + q4e * np.eye(3)) @ skew(q_ve) @ theta               # (29)
            leftover = -self.k1 * (grad - R @ K) @ (R @ Delta)
            V2 += self.k1 * V_s1
        V3 = V2 + 0.5 * x3 @ x3                                                                # (71)
        Y74 = self.k1 * W - q_ve @ (self.k_q * q_ve) - x3 @ (self.k_w * x3)                   # (74)
        return Terms(V_s1=V_s1, V3=V3, Y74=Y74, leftover=leftover, G=grad, W=W)


def hover(p_d):
    """A constant reference at p_d (zero derivatives, psi_d = 0)."""
    z = (0.0, 0.0, 0.0)
    out = (tuple(p_d), z, z, z, z, 0.0, 0.0, 0.0)
    return lambda t: out


@dataclass
class Controls:
    """The commands at one instant and the signals V3 needs."""
    T: float
    tau: tuple
    q_d: tuple
    w_d: tuple
    w_d_dot: tuple
    K_delta: tuple
    K_delta_dot: tuple
    e_q: tuple
    e_w: tuple
    k_min: float
    ref: tuple


class ClosedLoop:
    """Plant, position law and attitude law stepped in-process (commands sampled at t_k and
    held over [t_k, t_k + h)), with what the Lyapunov analysis needs: the Samples, and the
    derivative of V3 along the continuous-time closed loop by central differences.

    ``reference(t)`` -> (p_d, v_d, a_d, j_d, s_d, psi, psi_dot, psi_ddot). With
    ``position=None`` the attitude law alone tracks ``q_d_path(t)`` -> (q_d, w_d, w_d_dot)
    with hover thrust m g and K_Delta = 0.

    ``exact_w_dot``: the position law's w_d_dot needs the vehicle's angular acceleration,
    which the torque it leads to determines. True: that algebraic loop is solved exactly
    (w_d_dot is affine in the angular acceleration the law assumes, so four evaluations
    give it), which is what Theorem 4 assumes. False: the law's own stand-in, as flown."""

    def __init__(self, plant, position, attitude, reference, q_d_path=None, exact_w_dot=True):
        self.plant, self.pos, self.att = plant, position, attitude
        self.reference, self.q_d_path = reference, q_d_path
        self.exact = exact_w_dot

    # -- commands -------------------------------------------------------------
    def _attitude(self, q_d, w_d, w_d_dot, K, Kd, a_d, j_d):
        pl = self.plant
        return self.att.compute(pl.q, pl.w, q_d, w_d, w_d_dot, K, Kd, a_d, j_d)

    def _w_dot(self, T, tau):
        pl = self.plant
        return np.array(pl.derivative(pl.p, pl.v, pl.q, pl.w, T, tau)[3])

    def controls(self, t: float) -> Controls:
        pl = self.plant
        r = self.reference(t)
        p_d, v_d, a_d, j_d, s_d, psi, psi_dot, psi_ddot = r
        if self.pos is None:
            q_d, w_d, w_d_dot = self.q_d_path(t)
            z = (0.0, 0.0, 0.0)
            tau, e_q, e_w = self._attitude(q_d, w_d, w_d_dot, z, z, a_d, j_d)
            return Controls(pl.m * pl.g, tau, q_d, w_d, w_d_dot, z, z, e_q, e_w, 0.0, r)

        def at(w_dot):
            c = self.pos.compute(pl.p, pl.v, pl.q, pl.w, p_d, v_d, a_d, j_d, s_d, psi, psi_dot, psi_ddot,
                                 w_dot=w_dot)
            out = self._attitude(c.q_d, c.w_d, c.w_d_dot, c.K_delta, c.K_delta_dot, a_d, j_d)
            return c, out

        if self.exact:
            F = []
            for w in ((0.0, 0.0, 0.0), (1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0)):
                c, (tau, _, _) = at(w)
                F.append(self._w_dot(c.T, tau))
            B = np.column_stack([F[j + 1] - F[0] for j in range(3)])
            w_dot = tuple(float(x) for x in np.linalg.solve(np.eye(3) - B, F[0]))
            c, (tau, e_q, e_w) = at(w_dot)
        else:
            c, (tau, e_q, e_w) = at(None)
        return Controls(c.T, tau, c.q_d, c.w_d, c.w_d_dot, c.K_delta, c.K_delta_dot, e_q, e_w, c.k_min, r)

    def sample(self, t: float, c: Controls) -> Sample:
        pl = self.plant
        z = (0.0, 0.0, 0.0)
        return Sample(t=t, p=pl.p, v=pl.v, q=pl.q, w=pl.w, p_d=c.ref[0], v_d=c.ref[1], a_d=c.ref[2],
                      eta=self.pos.eta if self.pos is not None else z, k_min=c.k_min, K_delta=c.K_delta,
                      e_q=c.e_q, e_w=c.e_w, q_i=self.att.q_i, sigma=self.att.sign())

    def step(self, c: Controls, h: float):
        if self.pos is not None:
            self.pos.advance(h)
        self.att.advance(h)
        self.plant.step(h, c.T, c.tau)

    # -- V3 along the continuous-time loop ----------------------------------------
    def v3_rate(self, t: float, c: Controls, lyap: "Lyapunov", delta: float = 1e-6):
        """(V3_dot by central differences along the closed-loop vector field at the present
        state, (74) there, the predicted leftover). The vector field uses the commands c;
        V3 at the displaced states uses the commands recomputed there."""
        pl, pos, att = self.plant, self.pos, self.att
        dp, dv, dq, dw = pl.derivative(pl.p, pl.v, pl.q, pl.w, c.T, c.tau)
        deta = pos._eta_dot if pos is not None else (0.0, 0.0, 0.0)
        dqi = att._q_ve if att.use_integral else (0.0, 0.0, 0.0)
        saved = (pl.p, pl.v, pl.q, pl.w, pos.eta if pos is not None else None, att.q_i)
        here = lyap.terms(self.sample(t, c))
        vals = []
        for sgn in (1.0, -1.0):
            d = sgn * delta
            pl.p = tuple(saved[0][i] + d * dp[i] for i in range(3))
            pl.v = tuple(saved[1][i] + d * dv[i] for i in range(3))
            q = [saved[2][i] + d * dq[i] for i in range(4)]
            nq = math.sqrt(sum(x * x for x in q))
            pl.q = tuple(x / nq for x in q)
            pl.w = tuple(saved[3][i] + d * dw[i] for i in range(3))
            if pos is not None:
                pos.eta = tuple(saved[4][i] + d * deta[i] for i in range(3))
            att.q_i = tuple(saved[5][i] + d * dqi[i] for i in range(3))
            cc = self.controls(t + d)
            vals.append(lyap.terms(self.sample(t + d, cc)).V3)
        pl.p, pl.v, pl.q, pl.w = saved[0:4]
        if pos is not None:
            pos.eta = saved[4]
        att.q_i = saved[5]
        self.controls(t)      # leave the models' caches as they were for c
        return (vals[0] - vals[1]) / (2.0 * delta), here.Y74, here.leftover


@dataclass
class Flight:
    """A closed loop flown by :func:`fly`."""
    h: float
    t: np.ndarray          # t_k
    V3: np.ndarray         # V3 (71) at t_k
    Y74: np.ndarray        # (74) at t_k
    rate_t: np.ndarray     # instants where the derivative along the vector field was taken
    rate: np.ndarray       # V3_dot there, by central differences along the closed-loop vector field
    rate_74: np.ndarray    # (74) there
    leftover: np.ndarray   # -k1 (G - K_Delta_i)^T R Delta there

    @property
    def step_rate(self) -> np.ndarray:
        """(V3_{k+1} - V3_k) / h along the sampled flight."""
        return np.diff(self.V3) / self.h

    @property
    def step_rate_74(self) -> np.ndarray:
        """The mean of (74) at t_k and t_{k+1}."""
        return 0.5 * (self.Y74[1:] + self.Y74[:-1])


def fly(loop: ClosedLoop, lyap: Lyapunov, duration: float, h: float, rate_every: int = 0) -> Flight:
    """Fly ``loop`` for ``duration`` with commands sampled every ``h`` and evaluate V3 and (74)
    at every sample; every ``rate_every`` samples (0: never) also take V3_dot along the
    continuous-time closed-loop vector field (:meth:`ClosedLoop.v3_rate`)."""
    n = int(round(duration / h))
    t, V3, Y = [], [], []
    rt, rate, r74, left = [], [], [], []
    for k in range(n + 1):
        tk = k * h
        c = loop.controls(tk)
        terms = lyap.terms(loop.sample(tk, c))
        t.append(tk)
        V3.append(terms.V3)
        Y.append(terms.Y74)
        if rate_every and k % rate_every == 0:
            d, y, lo = loop.v3_rate(tk, c, lyap)
            rt.append(tk)
            rate.append(d)
            r74.append(y)
            left.append(lo)
        if k < n:
            loop.step(c, h)
    a = np.asarray
    return Flight(h, a(t), a(V3), a(Y), a(rt), a(rate), a(r74), a(left))
