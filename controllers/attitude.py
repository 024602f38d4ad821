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

from operator import itemgetter

from quadfmu import paper
from quadfmu.plant.kinematics import (cross, matTvec, matvec, qconj, qmul, rotation, transpose)
from quadfmu.plant.validation import ParameterError, inertia, nonnegative, positive
from .gains import ATTITUDE_CONVERSIONS, attitude_gains


class AttitudeCommand(tuple):
    """One sample of the attitude law: the torque (61) and what it was computed from.
    It is the tuple ``(tau, e_q, e_w)``, with the integrator and the sign as attributes."""

    def __new__(cls, tau, e_q, e_w, q_i, sigma):
        self = tuple.__new__(cls, (tau, e_q, e_w))
        self.q_i = q_i            # the integrator (64) at the sample
        self.sigma = sigma        # the sign (65) in effect (0 while disabled before t0)
        return self

    tau = property(itemgetter(0), doc="torque (61), body frame, N m")
    e_q = property(itemgetter(1), doc="error quaternion q_d^-1 (x) q (57), scalar last")
    e_w = property(itemgetter(2), doc="rate error w - R~ w_d (58), body frame, rad/s")


class BacksteppingAttitudeController:
    def __init__(self, J=paper.J, g=paper.G, Q_q=paper.Q_Q, Q_w=paper.Q_W, Q_qi=paper.Q_QI,
                 R_q=paper.R_Q, k1=paper.K1, conversion="paper", use_integral=True):
        self.J = inertia(J)[0]
        self.g = positive("g", g)
        self.k1 = nonnegative("k1", k1)
        if conversion not in ATTITUDE_CONVERSIONS:
            raise ParameterError("conversion", f"must be one of {ATTITUDE_CONVERSIONS}, got {conversion!r}")
        self.gains = attitude_gains(Q_q, Q_w, Q_qi, R_q, conversion)
        self.use_integral = bool(use_integral)
        self.reset()

    def reset(self):
        self.q_i = (0.0, 0.0, 0.0)
        self.tau_n = (0.0, 0.0, 0.0)   # tau_n of the last computed sample: the e_w_dot (62) it asks for
        self.sigma = 0.0          # 0: not latched yet; else sgn(q4e(t0)), latched by advance
        self._q_ve = (0.0, 0.0, 0.0)
        self._sigma_next = 0.0    # the sign the last computed sample used (0 while disabled)

    def state(self) -> list:
        return [*self.q_i, self.sigma, *self._q_ve, self._sigma_next]

    def set_state(self, state):
        self.q_i = tuple(float(x) for x in state[0:3])
        self.sigma = float(state[3])
        self._q_ve = tuple(float(x) for x in state[4:7])
        self._sigma_next = float(state[7]) if len(state) > 7 else self.sigma

    def error(self, q, q_d):
        """e_q = q_d^-1 (x) q (57, corrected in docs/ERRATA.md)."""
        return qmul(qconj(q_d), q)

    def compute(self, q, w, q_d, w_d, w_d_dot, K_delta, K_delta_dot, a_d, j_d, enable=True):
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
        G = self.gains
        k_w, k_q, k_i = G.k_w, G.k_q, G.k_i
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
            mvd = tuple(qdxK[i] - q4e_d * K[i] + qxKd[i] - q4e * Kd[i] for i in range(3))
            c = cross(theta, mv)
            c = (2 * k1 * c[0], 2 * k1 * c[1], 2 * k1 * c[2])
            a1 = cross(theta_d, mv)
            a2 = cross(theta, mvd)
            c_d = tuple(2.0 * k1 * (a1[i] + a2[i]) for i in range(3))
        else:
            c = c_d = (0.0, 0.0, 0.0)

        if self.use_integral:
            x3 = tuple(sigma * e_w[i] + c[i] + k_q[i] * q_ve[i] + k_i[i] * q_i[i] for i in range(3))  # (70)
            tau_n = tuple(sigma * (-c_d[i] - (1.0 + k_i[i]) * q_ve[i] - k_q[i] * q_ve_d[i] - k_w[i] * x3[i])
                          for i in range(3))                                                      # (73)
        else:     # no q_i: x3 without K_i q_i, and no K_i q_ve in tau_n (module docstring)
            x3 = tuple(sigma * e_w[i] + c[i] + k_q[i] * q_ve[i] for i in range(3))
            tau_n = tuple(sigma * (-c_d[i] - q_ve[i] - k_q[i] * q_ve_d[i] - k_w[i] * x3[i]) for i in range(3))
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

    def advance(self, h: float):
        """Commit the last computed sample: latch sigma (65) at the first active one and
        integrate (64) over the sample interval [t, t+h) (forward Euler)."""
        if self.sigma == 0.0:
            self.sigma = self._sigma_next
        if self.use_integral:
            qv = self._q_ve
            qi = self.q_i
            self.q_i = (qi[0] + h * qv[0], qi[1] + h * qv[1], qi[2] + h * qv[2])
