"""Quaternion backstepping attitude controller with integral action (Section 3.3).

With the conventions of docs/ERRATA.md:

* error quaternion e_q = q_d^-1 (x) q (57, corrected), so that
  R(e_q) = R_d^T R and R~ = R^T R_d = R(e_q)^T (28);
* angular velocity error e_w = w - R~ w_d (58);
* sign latch sigma = sgn(q4e(t0)) (65), t0 being the first active sample: compute()
  uses it without changing the controller's state, advance() latches it;
* integrator q_i_dot = q_ve (64);
* x3 = sigma e_w + 2 k1 [theta x]([q_ve x] - q4e I) K_Delta^T + K_q q_ve + K_i q_i (70),
  with theta = R^T (g e3 - p_d_ddot) (29);
* tau_n derived from V3_dot (71) (docs/ERRATA.md on (73)):
  tau_n = sigma (-d/dt{2 k1 [theta x]([q_ve x] - q4e I) K_Delta^T} - (I + K_i) q_ve
                 - K_q q_ve_dot - K_w x3),
  with theta_dot = -[w x] theta - R^T p_d_dddot and q_ve_dot from (59);
* torque (61): tau = w x J w + J (tau_n - e_w x (R~ w_d) + R~ w_d_dot), which
  turns the error dynamics (59)-(60) into e_w_dot = tau_n (62).

Without the integral (``use_integral = False``) q_i is not integrated, and the
Lyapunov function that applies is V3 = k1 V_s1 + x2^T x2 + 1/2 x3^T x3, with
x3 = sigma e_w + c + K_q q_ve (no K_i q_i term, no 1/2 q_i^T K_i q_i in V2). Its
derivative is k1 V_s1_dot - q_ve^T K_q q_ve + x3^T (q_ve + sigma tau_n + c_dot
+ K_q q_ve_dot), so tau_n = sigma (-c_dot - q_ve - K_q q_ve_dot - K_w x3): the
K_i q_ve of the integral case would leave the indefinite term -x3^T K_i q_ve.

K_Delta^T (body frame) and its derivative come from the position controller.
Gains K_w, K_q, K_i are diagonal, from LQR on (78) converted by (80) (default)
or by the exact solution of (79) (see controllers/gains.py).
"""
from __future__ import annotations

from typing import Iterator

from quadfmu import paper
from quadfmu.plant.kinematics import (Mat3, Quat, Vec3, cross, matTvec, matvec, qconj, qmul, rotation,
                                      transpose)
from quadfmu.plant.validation import ParameterError, inertia, nonnegative, positive, one_of
from .gains import ATTITUDE_CONVERSIONS, attitude_gains


class AttitudeCommand:
    """One sample of the attitude law: the torque (61) and what it was computed from.
    It unpacks, indexes and compares as the triple ``(tau, e_q, e_w)``; the integrator and
    the sign are attributes."""

    def __init__(self, tau: Vec3, e_q: Quat, e_w: Vec3, q_i: Vec3, sigma: float) -> None:
        self.tau = tau            # torque (61), body frame, N m
        self.e_q = e_q            # error quaternion q_d^-1 (x) q (57), scalar last
        self.e_w = e_w            # rate error w - R~ w_d (58), body frame, rad/s
        self.q_i = q_i            # the integrator (64) at the sample
        self.sigma = sigma        # the sign (65) in effect (0 while disabled before t0)

    def _triple(self) -> tuple[Vec3, Quat, Vec3]:
        return (self.tau, self.e_q, self.e_w)

    def __iter__(self) -> Iterator[tuple[float, ...]]:
        return iter(self._triple())

    def __getitem__(self, i: int) -> tuple[float, ...]:
        return self._triple()[i]

    def __len__(self) -> int:
        return 3

    def __eq__(self, other: object) -> bool:
        if isinstance(other, AttitudeCommand):
            return self._triple() == other._triple()
        return isinstance(other, tuple) and self._triple() == other

    def __repr__(self) -> str:
        return f"AttitudeCommand(tau={self.tau!r}, e_q={self.e_q!r}, e_w={self.e_w!r}, q_i={self.q_i!r}, sigma={self.sigma!r})"


class BacksteppingAttitudeController:
    q_i: Vec3
    tau_n: Vec3
    sigma: float
    _q_ve: Vec3
    _sigma_next: float

    def __init__(self, J: object = paper.J, g: float = paper.G, Q_q: object = paper.Q_Q,
                 Q_w: object = paper.Q_W, Q_qi: object = paper.Q_QI, R_q: object = paper.R_Q,
                 k1: float = paper.K1, conversion: str = "paper", use_integral: bool = True) -> None:
        self.J: Mat3 = inertia(J)[0]
        self.g = positive("g", g)
        self.k1 = nonnegative("k1", k1)
        one_of("conversion", conversion, ATTITUDE_CONVERSIONS)
        G = self.gains = attitude_gains(Q_q, Q_w, Q_qi, R_q, conversion)
        # K_w, K_q, K_i as plain float 3-vectors, for the 100 Hz path
        self._k_w: Vec3 = (float(G.k_w[0]), float(G.k_w[1]), float(G.k_w[2]))
        self._k_q: Vec3 = (float(G.k_q[0]), float(G.k_q[1]), float(G.k_q[2]))
        self._k_i: Vec3 = (float(G.k_i[0]), float(G.k_i[1]), float(G.k_i[2]))
        self.use_integral = bool(use_integral)
        self.reset()

    def reset(self) -> None:
        self.q_i = (0.0, 0.0, 0.0)
        self.tau_n = (0.0, 0.0, 0.0)   # tau_n of the last computed sample: the e_w_dot (62) it asks for
        self.sigma = 0.0          # 0: not latched yet; else sgn(q4e(t0)), latched by advance
        self._q_ve = (0.0, 0.0, 0.0)
        self._sigma_next = 0.0    # the sign the last computed sample used (0 while disabled)

    def state(self) -> list[float]:
        return [*self.q_i, self.sigma, *self._q_ve, self._sigma_next]

    def set_state(self, state: object) -> None:
        s = [float(x) for x in state]  # type: ignore[attr-defined]
        self.q_i = (s[0], s[1], s[2])
        self.sigma = s[3]
        self._q_ve = (s[4], s[5], s[6])
        self._sigma_next = s[7] if len(s) > 7 else self.sigma

    def error(self, q: Quat, q_d: Quat) -> Quat:
        """e_q = q_d^-1 (x) q (57, corrected in docs/ERRATA.md)."""
        return qmul(qconj(q_d), q)

    def compute(self, q: Quat, w: Vec3, q_d: Quat, w_d: Vec3, w_d_dot: Vec3, K_delta: Vec3,
                K_delta_dot: Vec3, a_d: Vec3, j_d: Vec3, enable: bool = True) -> AttitudeCommand:
        """One sample for the inputs at t (the controller's state is not changed): the
        torque tau (61), body frame, N m, as an :class:`AttitudeCommand` (which unpacks as
        ``tau, e_q, e_w``)."""
        e_q = self.error(q, q_d)
        q_ve = (e_q[0], e_q[1], e_q[2])
        q4e = e_q[3]
        Rt_tilde = rotation(e_q)                  # R~^T = R_d^T R
        R_tilde = transpose(Rt_tilde)             # R~ = R^T R_d
        Rwd = matvec(R_tilde, w_d)
        e_w = (w[0] - Rwd[0], w[1] - Rwd[1], w[2] - Rwd[2])     # (58)
        if not enable:
            self._q_ve = (0.0, 0.0, 0.0)
            self._sigma_next = 0.0
            self.tau_n = (0.0, 0.0, 0.0)
            return AttitudeCommand((0.0, 0.0, 0.0), e_q, e_w, self.q_i, self.sigma)
        sigma = self.sigma
        if sigma == 0.0:          # (65): t0 is the first active sample, latched by advance
            sigma = 1.0 if q4e >= 0.0 else -1.0
        self._sigma_next = sigma
        k_w, k_q, k_i = self._k_w, self._k_q, self._k_i
        q_i = self.q_i

        # (59): q_ve_dot = 1/2 (q4e I + [q_ve x]) e_w, q4e_dot = -1/2 q_ve . e_w
        qxe = cross(q_ve, e_w)
        q_ve_d = (0.5 * (q4e * e_w[0] + qxe[0]), 0.5 * (q4e * e_w[1] + qxe[1]), 0.5 * (q4e * e_w[2] + qxe[2]))
        q4e_d = -0.5 * (q_ve[0] * e_w[0] + q_ve[1] * e_w[1] + q_ve[2] * e_w[2])

        # coupling term c = 2 k1 [theta x]([q_ve x] - q4e I) K_Delta^T and its derivative
        k1 = self.k1
        if k1 != 0.0:
            R = rotation(q)
            g = self.g
            theta = matTvec(R, (-a_d[0], -a_d[1], g - a_d[2]))                 # (29)
            Rtj = matTvec(R, j_d)
            wxt = cross(w, theta)
            theta_d = (-wxt[0] - Rtj[0], -wxt[1] - Rtj[1], -wxt[2] - Rtj[2])
            K, Kd = K_delta, K_delta_dot
            qxK = cross(q_ve, K)
            mv = (qxK[0] - q4e * K[0], qxK[1] - q4e * K[1], qxK[2] - q4e * K[2])
            qdxK = cross(q_ve_d, K)
            qxKd = cross(q_ve, Kd)
            mvd = (qdxK[0] - q4e_d * K[0] + qxKd[0] - q4e * Kd[0],
                   qdxK[1] - q4e_d * K[1] + qxKd[1] - q4e * Kd[1],
                   qdxK[2] - q4e_d * K[2] + qxKd[2] - q4e * Kd[2])
            c0 = cross(theta, mv)
            c = (2 * k1 * c0[0], 2 * k1 * c0[1], 2 * k1 * c0[2])
            a1 = cross(theta_d, mv)
            a2 = cross(theta, mvd)
            c_d = (2.0 * k1 * (a1[0] + a2[0]), 2.0 * k1 * (a1[1] + a2[1]), 2.0 * k1 * (a1[2] + a2[2]))
        else:
            c = c_d = (0.0, 0.0, 0.0)

        x3: Vec3
        tau_n: Vec3

        if self.use_integral:
            x3 = (sigma * e_w[0] + c[0] + k_q[0] * q_ve[0] + k_i[0] * q_i[0],                       # (70)
                  sigma * e_w[1] + c[1] + k_q[1] * q_ve[1] + k_i[1] * q_i[1],
                  sigma * e_w[2] + c[2] + k_q[2] * q_ve[2] + k_i[2] * q_i[2])
            tau_n = (sigma * (-c_d[0] - (1.0 + k_i[0]) * q_ve[0] - k_q[0] * q_ve_d[0] - k_w[0] * x3[0]),  # (73)
                     sigma * (-c_d[1] - (1.0 + k_i[1]) * q_ve[1] - k_q[1] * q_ve_d[1] - k_w[1] * x3[1]),
                     sigma * (-c_d[2] - (1.0 + k_i[2]) * q_ve[2] - k_q[2] * q_ve_d[2] - k_w[2] * x3[2]))
        else:     # no q_i: x3 without K_i q_i, and no K_i q_ve in tau_n (module docstring)
            x3 = (sigma * e_w[0] + c[0] + k_q[0] * q_ve[0],
                  sigma * e_w[1] + c[1] + k_q[1] * q_ve[1],
                  sigma * e_w[2] + c[2] + k_q[2] * q_ve[2])
            tau_n = (sigma * (-c_d[0] - q_ve[0] - k_q[0] * q_ve_d[0] - k_w[0] * x3[0]),
                     sigma * (-c_d[1] - q_ve[1] - k_q[1] * q_ve_d[1] - k_w[1] * x3[1]),
                     sigma * (-c_d[2] - q_ve[2] - k_q[2] * q_ve_d[2] - k_w[2] * x3[2]))
        self.tau_n = tau_n
        J = self.J
        Jw = matvec(J, w)
        wJw = cross(w, Jw)
        ewxRwd = cross(e_w, Rwd)
        Rwdd = matvec(R_tilde, w_d_dot)
        inner = (tau_n[0] - ewxRwd[0] + Rwdd[0], tau_n[1] - ewxRwd[1] + Rwdd[1], tau_n[2] - ewxRwd[2] + Rwdd[2])
        Ji = matvec(J, inner)
        tau = (wJw[0] + Ji[0], wJw[1] + Ji[1], wJw[2] + Ji[2])                                   # (61)
        self._q_ve = q_ve
        return AttitudeCommand(tau, e_q, e_w, q_i, sigma)

    def sign(self) -> float:
        """The sign sigma (65) in effect for the last computed sample: the latched one, or
        the one the first active sample will latch (0 while the controller never ran)."""
        return self.sigma if self.sigma != 0.0 else self._sigma_next

    def advance(self, h: float) -> None:
        """Commit the last computed sample: latch sigma (65) at the first active one and
        integrate (64) over the sample interval [t, t+h) (forward Euler)."""
        if self.sigma == 0.0:
            self.sigma = self._sigma_next
        if self.use_integral:
            qv = self._q_ve
            qi = self.q_i
            self.q_i = (qi[0] + h * qv[0], qi[1] + h * qv[1], qi[2] + h * qv[2])
