"""The body-frame saturated position controller (Sections 3.1 and 3.2).

Per sample, from the vehicle state (p inertial, v body, q, w body) and the
reference (p_d and its derivatives up to the 4th, psi_d and two derivatives):

* errors (8)-(9): e_p = p - p_d, e_v = v - R^T p_d_dot; x_v = R e_v is the
  inertial velocity error of the transformation (A5);
* k_min (48) from g e3 - p_d_ddot and the yaw frame;
* the saturated law (45) u_sat = -s(u1, eps1 k_min) - s(u2, eps2 k_min), with
  u1 = R^T (k_p e_p + k_v x_v) and u2 = R^T k_eta eta_s (s is rotation
  equivariant, so the saturation is evaluated on the inertial vectors);
* the modular integrator (46), in the inertial frame of (A10);
* thrust (32), roll-pitch quaternion (33), desired quaternion (36), (38);
* the desired body rate w_d and its derivative (39);
* K_Delta of (67)-(70) and its derivative, for the attitude backstepping, in one of
  three forms (the ``coupling`` parameter): ``"paper"``, (67) as printed,
  K_Delta^T = -b s1 + c x_v + (c k_v / k_p) s1; ``"full"``, the gradient of V_s1 (A8)
  with respect to x_v, which adds the term through s1 = s(u1) that (67) omits,
  K_Delta^T = k_v M (a s1 - b x_v) + (c k_v / k_p - b) s1 + c x_v (the bracket of
  (46), (A10); docs/ERRATA.md on (67)); ``"off"``, K_Delta = 0. Only ``"full"`` makes
  the Delta terms of V3_dot cancel exactly, so that V3_dot = (74).

w_d and w_d_dot (39) are the body rate of R_d = R(q_d) and its derivative,
obtained by differentiating (32)-(33) analytically: c1 = tan(pitch/2) and
c2 = tan(roll/2) are functions of t (reference and yaw) and of u_t, hence of
u_sat = R^T u_sl. Their derivatives use only available signals: the
reference derivatives, the measured body rate w (R_dot = R [w x]), and the
inertial acceleration error that the commanded thrust produces at the
measured attitude, x_v_dot = g e3 - (T/m) R e3 - p_d_ddot (the bias b is
unknown to the controller and taken as zero; with ``bias_estimate = "integral"`` it is
taken as the integral action's output s(k_eta eta, eps2 k_min), which equals b at the
equilibrium of (49), held constant over the sample: docs/bias.md). In d2/dt2 (R^T) the vehicle's
angular acceleration is not measured; ``w_dot_estimate`` selects its stand-in:
``"previous"`` (default), the previous sample's w_d_dot; ``"feedforward"``, the
angular acceleration the torque (61) produces when tau_n = 0,
R~ w_d_dot - e_w x (R~ w_d) with this sample's w_d_dot (a fixed point: w_d_dot is
affine in the stand-in). The remainder is tau_n itself, which only the attitude
controller knows. No numerical differentiation is used.

The thrust and q_d themselves follow (32)-(33) exactly as printed (with the
measured attitude in u_sat), written in a rationalized form that is
algebraically identical but has no 0/0 at hover:
c1 = (t1 - u_t1) / (t3 + sqrt(t1^2 + t3^2 - u_t1^2)),
c2 = (u_t2 - t2) / (u_t3 + sqrt(u_t2^2 + u_t3^2 - t2^2)).

Integrators are advanced by forward Euler over the sample interval: the
controller samples its inputs at t and its command holds over [t, t+h).
:meth:`PositionControllerBase.compute` does not change the controller's state, so it
may be evaluated any number of times for the inputs at t (as an FMI host may, in
initialization mode or before a step); :meth:`PositionControllerBase.advance` then
commits the sample: the integrators and the w_d_dot remembered for the next one.
"""
from __future__ import annotations

import math
from typing import Any

from quadfmu import paper
from quadfmu.plant.kinematics import (E3, ZERO3, Mat3, Quat, Vec3, cross, dot, matTvec, matvec, norm,
                                      q_yaw, qmul, rotation)
from quadfmu.plant.validation import ParameterError, finite, in_open_interval, positive, one_of
from . import saturation as S
from .gains import select_gains

MODE_IDLE = 0       # motors off: T = 0, level attitude at psi_d
MODE_TAKEOFF = 1    # open-loop climb: T = m (g + a_takeoff), level attitude at psi_d
MODE_ACTIVE = 2     # the paper's saturated position law
MODES = (MODE_IDLE, MODE_TAKEOFF, MODE_ACTIVE)


#: the forms of K_Delta (the ``coupling`` parameter)
COUPLINGS = ("paper", "full", "off")
#: the stand-ins for the vehicle's angular acceleration in d2/dt2 R^T (``w_dot_estimate``)
W_DOT_ESTIMATES = ("previous", "feedforward")
#: what the acceleration error x_v_dot of (39)'s derivatives assumes for the unknown bias b
#: (``bias_estimate``): "zero", or "integral", the integral action's output s(k_eta eta, eps2 k_min)
BIAS_ESTIMATES = ("zero", "integral")

#: A value and its first two time derivatives.
Jet = tuple[float, float, float]
#: A 3-vector and its first two time derivatives.
Jet3 = tuple[Vec3, Vec3, Vec3]
#: What (39) needs of one sample (PositionControllerBase.compute): u_sat, u_sat_dot, w x u_sat_dot,
#: w x R^T u_sl_dot, R^T u_sl_ddot, t, t_dot, t_ddot, u_t3, u_t3_dot, r, r_dot, psi_d_dot, psi_d_ddot
RatesJet = tuple[Vec3, Vec3, Vec3, Vec3, Vec3, Vec3, Vec3, Vec3, float, float, float, float, float, float]


class PositionCommand:
    """The outputs of one sample of a position controller (compares by value)."""

    def __init__(self, T: float, q_d: Quat, w_d: Vec3, w_d_dot: Vec3, K_delta: Vec3,
                 K_delta_dot: Vec3, u_sat: Vec3, k_min: float, e_p: Vec3, eta: Vec3,
                 T_demand: float) -> None:
        self.T = T                      # total thrust, N (T_demand clamped at T_max)
        self.q_d = q_d                  # desired attitude quaternion (36), scalar last
        self.w_d = w_d                  # desired body rate (39), rad/s
        self.w_d_dot = w_d_dot          # its derivative, rad/s^2
        self.K_delta = K_delta          # K_Delta^T of (67)-(70) in the body frame
        self.K_delta_dot = K_delta_dot  # d/dt of the body-frame K_Delta^T
        self.u_sat = u_sat              # (45), body frame, m/s^2
        self.k_min = k_min              # (48), m/s^2
        self.e_p = e_p                  # (8), inertial, m
        self.eta = eta                  # eta_s of (46), inertial
        self.T_demand = T_demand        # the thrust (32) the law asks for, before the clamp at T_max

    def _fields(self) -> tuple[float, Quat, Vec3, Vec3, Vec3, Vec3, Vec3, float, Vec3, Vec3, float]:
        return (self.T, self.q_d, self.w_d, self.w_d_dot, self.K_delta, self.K_delta_dot, self.u_sat,
                self.k_min, self.e_p, self.eta, self.T_demand)

    def __eq__(self, other: object) -> bool:
        return isinstance(other, PositionCommand) and self._fields() == other._fields()

    def __repr__(self) -> str:
        return (f"PositionCommand(T={self.T!r}, q_d={self.q_d!r}, w_d={self.w_d!r}, "
                f"w_d_dot={self.w_d_dot!r}, K_delta={self.K_delta!r}, K_delta_dot={self.K_delta_dot!r}, "
                f"u_sat={self.u_sat!r}, k_min={self.k_min!r}, e_p={self.e_p!r}, eta={self.eta!r}, "
                f"T_demand={self.T_demand!r})")

    @property
    def u_sat_norm(self) -> float:
        """||u_sat||, m/s^2 (<= k_min by (45))."""
        u = self.u_sat
        return (u[0] * u[0] + u[1] * u[1] + u[2] * u[2]) ** 0.5


def _norm_jet(x: Vec3, xd: Vec3, xdd: Vec3) -> Jet:
    """(||x||, d/dt ||x||, d2/dt2 ||x||)."""
    n = norm(x)
    if n == 0.0:
        return 0.0, 0.0, 0.0
    nd = dot(x, xd) / n
    ndd = (dot(xd, xd) + dot(x, xdd)) / n - nd * nd / n
    return n, nd, ndd


def _rz_t(c: float, s: float, a: Vec3) -> Vec3:
    """Rz(psi)^T a with c = cos(psi), s = sin(psi)."""
    return (c * a[0] + s * a[1], -s * a[0] + c * a[1], a[2])


def _e3x(a: Vec3) -> Vec3:
    """e3 x a."""
    return (-a[1], a[0], 0.0)


def _yaw_frame_jet(f: Vec3, fd: Vec3, fdd: Vec3, psi: float, psi_d: float, psi_dd: float) -> Jet3:
    """h = Rz(psi)^T f and its first two derivatives."""
    c, s = math.cos(psi), math.sin(psi)
    h = _rz_t(c, s, f)
    rfd = _rz_t(c, s, fd)
    e_h = _e3x(h)
    hd = (rfd[0] - psi_d * e_h[0], rfd[1] - psi_d * e_h[1], rfd[2] - psi_d * e_h[2])
    rfdd = _rz_t(c, s, fdd)
    e_rfd, e_hd = _e3x(rfd), _e3x(hd)
    hdd = (rfdd[0] - psi_d * e_rfd[0] - psi_dd * e_h[0] - psi_d * e_hd[0],
           rfdd[1] - psi_d * e_rfd[1] - psi_dd * e_h[1] - psi_d * e_hd[1],
           rfdd[2] - psi_d * e_rfd[2] - psi_dd * e_h[2] - psi_d * e_hd[2])
    return h, hd, hdd


def zyx_body_rates(phi: float, theta: float, phi_d: float, theta_d: float, phi_dd: float,
                   theta_dd: float, psi_d: float, psi_dd: float) -> tuple[Vec3, Vec3]:
    """Body rate of Rz(psi) Ry(theta) Rx(phi) and its derivative, from the Euler-angle rates."""
    sth, cth = math.sin(theta), math.cos(theta)
    sph, cph = math.sin(phi), math.cos(phi)
    w = (phi_d - psi_d * sth,
         theta_d * cph + psi_d * cth * sph,
         -theta_d * sph + psi_d * cth * cph)
    wd = (phi_dd - psi_dd * sth - psi_d * theta_d * cth,
          theta_dd * cph - theta_d * phi_d * sph + psi_dd * cth * sph
          - psi_d * theta_d * sth * sph + psi_d * phi_d * cth * cph,
          -theta_dd * sph - theta_d * phi_d * cph + psi_dd * cth * cph
          - psi_d * theta_d * sth * cph - psi_d * phi_d * cth * sph)
    return w, wd


def _ratio_jet(N: float, Nd: float, Ndd: float, D: float, Dd: float, Ddd: float) -> Jet:
    """(N/D, d/dt, d2/dt2)."""
    c = N / D
    cd = (Nd * D - N * Dd) / (D * D)
    cdd = (Ndd * D - N * Ddd) / (D * D) - 2.0 * Dd * cd / D
    return c, cd, cdd


def _half_angle_jet(c: float, cd: float, cdd: float) -> Jet:
    """angle = 2 atan(c) and its first two derivatives."""
    den = 1.0 + c * c
    return 2.0 * math.atan(c), 2.0 * cd / den, 2.0 * cdd / den - 4.0 * c * cd * cd / (den * den)


def _solve3(A: Mat3, b: Vec3) -> Vec3:
    """x with A x = b for a 3x3 matrix (Cramer's rule)."""
    (a, bb, c), (d, e, f), (g, h, i) = A
    det = a * (e * i - f * h) - bb * (d * i - f * g) + c * (d * h - e * g)
    x = (b[0] * (e * i - f * h) - bb * (b[1] * i - f * b[2]) + c * (b[1] * h - e * b[2])) / det
    y = (a * (b[1] * i - f * b[2]) - b[0] * (d * i - f * g) + c * (d * b[2] - b[1] * g)) / det
    z = (a * (e * b[2] - b[1] * h) - bb * (d * b[2] - b[1] * g) + b[0] * (d * h - e * g)) / det
    return (x, y, z)


def _rates_39(w_dot: Vec3, jet: RatesJet) -> tuple[Vec3, Vec3]:
    """w_d, w_d_dot (39) from the first and second derivatives of (33), for the angular
    acceleration w_dot in d2/dt2 R^T (w_d does not depend on it, w_d_dot is affine in it).
    ``jet`` holds what PositionControllerBase.compute has computed up to that point."""
    u_sat, u_satd, wxud, wxRu, Rt_usldd, t, td, tdd, u_t3, u_t3d, r, rd, psi_dot, psi_ddot = jet
    wdxu = cross(w_dot, u_sat)
    u_satdd = (-wdxu[0] - wxud[0] - wxRu[0] + Rt_usldd[0], -wdxu[1] - wxud[1] - wxRu[1] + Rt_usldd[1],
               -wdxu[2] - wxud[2] - wxRu[2] + Rt_usldd[2])
    u_t3dd = (dot(td, td) + dot(t, tdd) - u_satd[0] ** 2 - u_sat[0] * u_satdd[0]
              - u_satd[1] ** 2 - u_sat[1] * u_satdd[1] - u_t3d * u_t3d) / u_t3
    rdd = (td[0] ** 2 + t[0] * tdd[0] + td[2] ** 2 + t[2] * tdd[2]
           - u_satd[0] ** 2 - u_sat[0] * u_satdd[0]) / r - rd * rd / r
    c1 = _ratio_jet(t[0] - u_sat[0], td[0] - u_satd[0], tdd[0] - u_satdd[0],
                    t[2] + r, td[2] + rd, tdd[2] + rdd)
    c2 = _ratio_jet(u_sat[1] - t[1], u_satd[1] - td[1], u_satdd[1] - tdd[1],
                    u_t3 + r, u_t3d + rd, u_t3dd + rdd)
    theta, theta_d, theta_dd = _half_angle_jet(c1[0], c1[1], c1[2])      # pitch
    phi, phi_d, phi_dd = _half_angle_jet(c2[0], c2[1], c2[2])            # roll
    return zyx_body_rates(phi, theta, phi_d, theta_d, phi_dd, theta_dd, psi_dot, psi_ddot)


def thrust_and_attitude(u_sat: Vec3, t: Vec3, m: float) -> tuple[float, Quat, Vec3]:
    """(32), (33): thrust T and q_theta_phi_d from the body-frame command u* = u_sat
    and t = R(q_psi_d)^T (g e3 - p_d_ddot). Returns (T, q_theta_phi_d, u_t)."""
    u1, u2, u3 = u_sat
    disc = t[0] * t[0] + t[1] * t[1] + t[2] * t[2] - u1 * u1 - u2 * u2
    u_t3 = math.sqrt(disc) if disc > 0.0 else 0.0
    T = m * (u_t3 - u3)                                                   # (32)
    r1 = t[0] * t[0] + t[2] * t[2] - u1 * u1
    r2 = u2 * u2 + u_t3 * u_t3 - t[1] * t[1]
    c1 = (t[0] - u1) / (t[2] + math.sqrt(r1 if r1 > 0.0 else 0.0))        # (33), tan(pitch/2)
    c2 = (u2 - t[1]) / (u_t3 + math.sqrt(r2 if r2 > 0.0 else 0.0))        # (33), tan(roll/2)
    den = 1.0 / (math.sqrt(c1 * c1 + 1.0) * math.sqrt(c2 * c2 + 1.0))
    q_tp = (c2 * den, c1 * den, -c1 * c2 * den, den)
    return T, q_tp, (u1, u2, u_t3)


class PositionControllerBase:
    """The part every position controller of quadfmu shares: errors (8)-(9), k_min (48),
    the thrust and attitude extraction (32)-(38) and the desired rates (39).

    A subclass supplies the virtual input u_sl = R u_sat (inertial) and its first two
    time derivatives through three hooks, so that only the position law differs:

    * ``law(e_p, x_v, k)`` -> (u_sl, ctx), with k = (k_min, k_min_dot, k_min_ddot);
    * ``law_rate(ctx, x_v_dot)`` -> u_sl_dot;
    * ``law_accel(ctx, x_v_dot, x_v_ddot, u_sl_dot)`` -> u_sl_ddot;

    and optionally ``coupling(ctx, x_v_dot)`` -> (K_Delta, K_Delta_dot) in the inertial
    frame (zero unless the law has a backstepping coupling term), ``advance(h)`` for
    its integrators and ``law_state()`` / ``set_law_state()``.

    ``coupling`` selects the form of K_Delta (:data:`COUPLINGS`) for a law that has the
    backstepping coupling; laws without it output K_Delta = 0 whatever its value.
    """
    _w_d_dot_prev: Vec3
    _w_d_dot_next: Vec3

    def __init__(self, m: float = paper.M, g: float = paper.G, T_max: float = paper.T_MAX,
                 q1: float = paper.Q1, q2: float = paper.Q2, q3: float = paper.Q3,
                 eps1: float = paper.EPS1, p: float = paper.P, use_integral: bool = True,
                 a_takeoff: float = 0.5, k_p: float | None = None, k_v: float | None = None,
                 k_eta: float | None = None, coupling: str = "paper",
                 w_dot_estimate: str = "previous", bias_estimate: str = "zero") -> None:
        self.m = positive("m", m)
        self.g = positive("g", g)
        self.T_max = finite("T_max", T_max)
        if self.T_max <= self.m * self.g:
            raise ParameterError("T_max", f"must exceed the weight m g = {self.m * self.g:.6g} N, "
                                          f"got {self.T_max}")
        self.eps1 = in_open_interval("eps1", eps1, 0.0, 1.0)
        self.eps2 = 1.0 - self.eps1                                    # eps1 + eps2 = 1
        self.p = positive("p", p)
        self.a_takeoff = finite("a_takeoff", a_takeoff)
        if not 0.0 <= self.a_takeoff < self.T_max / self.m - self.g:
            raise ParameterError("a_takeoff", f"must lie in [0, T_max/m - g) = "
                                              f"[0, {self.T_max / self.m - self.g:.6g}), got {a_takeoff}")
        self.use_integral = bool(use_integral)
        one_of("coupling", coupling, COUPLINGS)
        self.coupling_form = coupling
        one_of("w_dot_estimate", w_dot_estimate, W_DOT_ESTIMATES)
        self.w_dot_estimate = w_dot_estimate
        one_of("bias_estimate", bias_estimate, BIAS_ESTIMATES)
        self.bias_estimate = bias_estimate
        self._bias_from_integral = bias_estimate == "integral"
        # every law uses the same gains: (A18) from q1, q2, q3, or explicit k_p, k_v, k_eta
        G = self.gains = select_gains(q1, q2, q3, k_p, k_v, k_eta)
        # (k_p, k_v, k_eta, a, b, c) as plain floats, for the 100 Hz path
        self._gains: tuple[float, float, float, float, float, float] = (
            float(G.k_p), float(G.k_v), float(G.k_eta), float(G.a), float(G.b), float(G.c))
        self.reset()

    # -- state ---------------------------------------------------------
    def reset(self) -> None:
        self._w_d_dot_prev = ZERO3      # w_d_dot of the last committed sample
        self._w_d_dot_next = ZERO3      # w_d_dot of the last computed sample
        self.reset_law()

    def state(self) -> list[float]:
        """The law's state and the last w_d_dot (the controller's memory)."""
        return [*self._w_d_dot_prev, *self.law_state()]

    def set_state(self, state: object) -> None:
        vals = [float(x) for x in state]  # type: ignore[attr-defined]
        self._w_d_dot_prev = self._w_d_dot_next = (vals[0], vals[1], vals[2])
        self.set_law_state(vals[3:])

    def computed_w_d_dot(self) -> Vec3:
        """w_d_dot of the last computed sample, which :meth:`advance` commits."""
        return self._w_d_dot_next

    def set_computed_w_d_dot(self, w_d_dot: object) -> None:
        v = [float(x) for x in w_d_dot]  # type: ignore[attr-defined]
        self._w_d_dot_next = (v[0], v[1], v[2])

    # -- hooks -------------------------------------------------------------
    def reset_law(self) -> None:
        pass

    def law_state(self) -> tuple[float, ...]:
        return ()

    def set_law_state(self, vals: list[float]) -> None:
        pass

    def law(self, e_p: Vec3, x_v: Vec3, k: Jet) -> tuple[Vec3, Any]:
        raise NotImplementedError

    def law_rate(self, ctx: Any, x_v_d: Vec3) -> Vec3:
        raise NotImplementedError

    def law_accel(self, ctx: Any, x_v_d: Vec3, x_v_dd: Vec3, u_sl_d: Vec3) -> Vec3:
        raise NotImplementedError

    def coupling(self, ctx: Any, x_v_d: Vec3) -> tuple[Vec3, Vec3]:
        return ZERO3, ZERO3

    def bias_hat(self, ctx: Any) -> Vec3:
        """The law's estimate of the bias b (inertial) for ``bias_estimate = "integral"``: 0 for
        a law without integral action."""
        return ZERO3

    def integrator(self) -> Vec3:
        """The integrator state reported as the ``eta`` output (inertial)."""
        return ZERO3

    def integral_bias(self, k_min: float) -> Vec3:
        """The bias b (inertial) that the law's integral action cancels at its present state:
        s(k_eta eta, eps2 k_min) for the saturated law, whose equilibrium of (49) has b = s2;
        0 for a law without integral action."""
        return ZERO3

    def hold(self) -> None:
        """Called instead of the law while the controller is not active."""

    def advance_law(self, h: float) -> None:
        """Integrate the law's states over the sample interval [t, t+h)."""

    def advance(self, h: float) -> None:
        """Commit the last computed sample and integrate over [t, t+h)."""
        self._w_d_dot_prev = self._w_d_dot_next
        self.advance_law(h)

    def _feedforward_rates(self, jet: RatesJet, R: Mat3, q_d: Quat, w: Vec3) -> tuple[Vec3, Vec3]:
        """w_d, w_d_dot with the angular acceleration the torque (61) produces when tau_n = 0:
        w_dot = R~ w_d_dot - e_w x (R~ w_d), R~ = R^T R_d, e_w = w - R~ w_d (58), (60)-(61).
        w_d_dot is affine in w_dot, so the fixed point is one 3x3 linear solve."""
        w_d, a0 = _rates_39(ZERO3, jet)
        cols: list[Vec3] = []
        for e in ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0)):
            wde = _rates_39(e, jet)[1]
            cols.append((wde[0] - a0[0], wde[1] - a0[1], wde[2] - a0[2]))
        Rd = rotation(q_d)
        Rt = (_row_rt(R, Rd, 0), _row_rt(R, Rd, 1), _row_rt(R, Rd, 2))          # R~ = R^T R_d
        Rw = matvec(Rt, w_d)
        e_w = (w[0] - Rw[0], w[1] - Rw[1], w[2] - Rw[2])
        ewRw = cross(e_w, Rw)
        Ra0 = matvec(Rt, a0)
        rhs = (Ra0[0] - ewRw[0], Ra0[1] - ewRw[1], Ra0[2] - ewRw[2])
        RL = [matvec(Rt, c) for c in cols]                                        # columns of R~ L
        A = ((1.0 - RL[0][0], 0.0 - RL[1][0], 0.0 - RL[2][0]),
             (0.0 - RL[0][1], 1.0 - RL[1][1], 0.0 - RL[2][1]),
             (0.0 - RL[0][2], 0.0 - RL[1][2], 1.0 - RL[2][2]))
        w_dot = _solve3(A, rhs)
        c0, c1, c2 = cols[0], cols[1], cols[2]
        return w_d, (a0[0] + c0[0] * w_dot[0] + c1[0] * w_dot[1] + c2[0] * w_dot[2],
                     a0[1] + c0[1] * w_dot[0] + c1[1] * w_dot[1] + c2[1] * w_dot[2],
                     a0[2] + c0[2] * w_dot[0] + c1[2] * w_dot[1] + c2[2] * w_dot[2])

    # -- k_min (48) ------------------------------------------------------
    def k_min_jet(self, a: Vec3, ad: Vec3, add: Vec3, psi: float, psi_d: float, psi_dd: float,
                  t_jet: Jet3 | None = None) -> Jet:
        """k_min of (48) and its first two time derivatives (of the active branch).

        a = g e3 - p_d_ddot; t_jet = (t, t_dot, t_ddot) of t = R(q_psi_d)^T a if known.
        k_min is clipped at 0 when the reference asks for more than the thrust can give."""
        n, nd, ndd = _norm_jet(a, ad, add)
        branch3 = (self.T_max / self.m - n, -nd, -ndd)
        t, td, tdd = t_jet if t_jet is not None else _yaw_frame_jet(a, ad, add, psi, psi_d, psi_dd)
        branch2 = _norm_jet((t[0], 0.0, t[2]), (td[0], 0.0, td[2]), (tdd[0], 0.0, tdd[2]))
        best = (n, nd, ndd)             # the first of the smallest, as min() picks it
        if branch2[0] < best[0]:
            best = branch2
        if branch3[0] < best[0]:
            best = branch3
        if best[0] <= 0.0:
            return 0.0, 0.0, 0.0
        return best

    # -- one sample --------------------------------------------------------
    def compute(self, p: Vec3, v: Vec3, q: Quat, w: Vec3, p_d: Vec3, v_d: Vec3, a_d: Vec3, j_d: Vec3,
                s_d: Vec3, psi_d: float, psi_d_dot: float, psi_d_ddot: float, mode: int = 2,     # 2: MODE_ACTIVE
                w_dot: Vec3 | None = None) -> PositionCommand:
        """One sample for the inputs at t (the controller's state is not changed).

        ``w_dot``: the vehicle's angular acceleration (body frame) for d2/dt2 R^T, when the
        caller knows it (analysis: the loop with the attitude law solved exactly); by default
        the controller's own stand-in, the previous sample's w_d_dot."""
        m, g = self.m, self.g
        R = rotation(q)
        e_p = (p[0] - p_d[0], p[1] - p_d[1], p[2] - p_d[2])                   # (8)
        Rv = matvec(R, v)
        x_v = (Rv[0] - v_d[0], Rv[1] - v_d[1], Rv[2] - v_d[2])                # R e_v, (9), (A5)
        a = (-a_d[0], -a_d[1], g - a_d[2])                                    # g e3 - p_d_ddot
        ad = (-j_d[0], -j_d[1], -j_d[2])
        add = (-s_d[0], -s_d[1], -s_d[2])
        t, td, tdd = t_jet = _yaw_frame_jet(a, ad, add, psi_d, psi_d_dot, psi_d_ddot)   # t = R(q_psi_d)^T a
        kjet = self.k_min_jet(a, ad, add, psi_d, psi_d_dot, psi_d_ddot, t_jet)
        k_min = kjet[0]
        q_psi = q_yaw(psi_d)                                                    # (38)

        if mode != MODE_ACTIVE:
            T = 0.0 if mode == MODE_IDLE else m * (g + self.a_takeoff)
            self.hold()
            self._w_d_dot_next = (0.0, 0.0, psi_d_ddot)
            return PositionCommand(T, q_psi, (0.0, 0.0, psi_d_dot), (0.0, 0.0, psi_d_ddot), ZERO3, ZERO3,
                                   ZERO3, k_min, e_p, self.integrator(), T)

        u_sl, ctx = self.law(e_p, x_v, kjet)
        u_sat = matTvec(R, u_sl)                                              # (45), (A7)

        # thrust and attitude extraction, (32), (33), (36)
        T, q_tp, u_t = thrust_and_attitude(u_sat, t, m)
        q_d = qmul(q_psi, q_tp)
        # T <= T_max holds by (41), (48) unless the reference itself asks for more
        # than T_max (k_min clipped at 0); the command then saturates at T_max.
        T_demand = T
        if T > self.T_max:
            T = self.T_max

        # First derivatives. x_v_dot is the inertial acceleration error that the
        # commanded thrust produces at the measured attitude (bias unknown, taken as 0).
        Re3 = (R[0][2], R[1][2], R[2][2])
        Tm = T / m
        x_v_d = (-Tm * Re3[0] - a_d[0], -Tm * Re3[1] - a_d[1], g - Tm * Re3[2] - a_d[2])
        if self._bias_from_integral:
            bh = self.bias_hat(ctx)
            x_v_d = (x_v_d[0] + bh[0], x_v_d[1] + bh[1], x_v_d[2] + bh[2])
        u_sld = self.law_rate(ctx, x_v_d)
        # u_sat = R^T u_sl, R_dot = R [w x]
        wxu = cross(w, u_sat)
        Rt_usld = matTvec(R, u_sld)
        u_satd = (Rt_usld[0] - wxu[0], Rt_usld[1] - wxu[1], Rt_usld[2] - wxu[2])

        # Second derivatives: x_v_ddot from the thrust rate and the measured body rate;
        # the angular acceleration in d2/dt2 (R^T) is the estimate ``w_dot_estimate`` selects.
        u_t3 = u_t[2] if u_t[2] > 1e-9 else 1e-9
        u_t3d = (dot(t, td) - u_sat[0] * u_satd[0] - u_sat[1] * u_satd[1]) / u_t3
        Tmd = u_t3d - u_satd[2]                                               # d/dt (T/m), from (32)
        Rwxe3 = matvec(R, cross(w, E3))
        x_v_dd = (-Tmd * Re3[0] - Tm * Rwxe3[0] - j_d[0], -Tmd * Re3[1] - Tm * Rwxe3[1] - j_d[1],
                  -Tmd * Re3[2] - Tm * Rwxe3[2] - j_d[2])
        u_sldd = self.law_accel(ctx, x_v_d, x_v_dd, u_sld)
        wxud = cross(w, u_satd)
        wxRu = cross(w, Rt_usld)
        Rt_usldd = matTvec(R, u_sldd)
        # (33) differentiated: r = sqrt(t1^2 + t3^2 - u_t1^2) is shared by c1 and c2
        r2_ = t[0] * t[0] + t[2] * t[2] - u_sat[0] * u_sat[0]
        r = math.sqrt(r2_) if r2_ > 1e-18 else 1e-9
        rd = (t[0] * td[0] + t[2] * td[2] - u_sat[0] * u_satd[0]) / r

        jet: RatesJet = (u_sat, u_satd, wxud, wxRu, Rt_usldd, t, td, tdd, u_t3, u_t3d, r, rd, psi_d_dot, psi_d_ddot)
        if w_dot is not None:
            w_d, w_d_dot = _rates_39(w_dot, jet)
        elif self.w_dot_estimate == "previous":
            w_d, w_d_dot = _rates_39(self._w_d_dot_prev, jet)
        else:
            w_d, w_d_dot = self._feedforward_rates(jet, R, q_d, w)
        self._w_d_dot_next = w_d_dot

        # K_Delta in the body frame: R^T K_i, d/dt = -w x (R^T K_i) + R^T K_i_dot
        kd_i, kd_i_dot = self.coupling(ctx, x_v_d)
        K_delta = matTvec(R, kd_i)
        Rt_kdd = matTvec(R, kd_i_dot)
        wxK = cross(w, K_delta)
        K_delta_dot = (Rt_kdd[0] - wxK[0], Rt_kdd[1] - wxK[1], Rt_kdd[2] - wxK[2])
        return PositionCommand(T, q_d, w_d, w_d_dot, K_delta, K_delta_dot, u_sat, k_min, e_p,
                               self.integrator(), T_demand)


class IntegralState(PositionControllerBase):
    """A position controller whose law has an integrator eta and its last rate: state, hold
    and the forward Euler update over the sample interval [t, t+h). The law sets ``_eta_dot``."""
    eta: Vec3
    _eta_dot: Vec3

    def reset_law(self) -> None:
        self.eta = ZERO3
        self._eta_dot = ZERO3

    def law_state(self) -> tuple[float, ...]:
        return (*self.eta, *self._eta_dot)

    def set_law_state(self, vals: list[float]) -> None:
        v = [float(x) for x in vals]
        self.eta, self._eta_dot = (v[0], v[1], v[2]), (v[3], v[4], v[5])

    def integrator(self) -> Vec3:
        return self.eta

    def hold(self) -> None:
        self._eta_dot = ZERO3

    def advance_law(self, h: float) -> None:
        ed = self._eta_dot
        e = self.eta
        self.eta = (e[0] + h * ed[0], e[1] + h * ed[1], e[2] + h * ed[2])


class _SaturatedLawContext:
    """The intermediate values of one sample of the law (45)-(46) that its derivatives and
    the coupling reuse."""

    def __init__(self, u1: Vec3, u2: Vec3, s1: Vec3, x_v: Vec3, u_sl: Vec3, y: Vec3, cc: float,
                 kap1: float, beta1: float, r1: float, k1: Jet, k2: Jet, eta_dot: Vec3,
                 My: Vec3 | None) -> None:
        self.u1 = u1
        self.u2 = u2
        self.s1 = s1
        self.x_v = x_v
        self.u_sl = u_sl
        self.y = y
        self.cc = cc
        self.kap1 = kap1            # kappa_beta(u1, k1) of (44), (47)
        self.beta1 = beta1
        self.r1 = r1
        self.k1 = k1                # eps1 k_min and its derivatives
        self.k2 = k2                # eps2 k_min and its derivatives
        self.eta_dot = eta_dot
        self.My = My                # M y of (46), None without the integral
        self.u1d: Vec3 = ZERO3      # set by law_rate
        self.s1d: Vec3 = ZERO3
        self.u2d: Vec3 = ZERO3
        self.Myd: Vec3 | None = None   # set by law_accel with the integral


class SaturatedPositionController(IntegralState):
    """The paper's position law (45)-(46) with the gains of Theorem 3 (Table 1 defaults)."""

    def law(self, e_p: Vec3, x_v: Vec3, k: Jet) -> tuple[Vec3, _SaturatedLawContext]:
        pp = self.p
        k_p, k_v, k_eta, A, B, C = self._gains
        k1 = (self.eps1 * k[0], self.eps1 * k[1], self.eps1 * k[2])
        k2 = (self.eps2 * k[0], self.eps2 * k[1], self.eps2 * k[2])
        u1 = (k_p * e_p[0] + k_v * x_v[0], k_p * e_p[1] + k_v * x_v[1], k_p * e_p[2] + k_v * x_v[2])
        eta = self.eta
        u2 = (k_eta * eta[0], k_eta * eta[1], k_eta * eta[2])
        kap1, beta1, r1 = S.kappa_beta(u1, k1[0], pp)
        s1 = (kap1 * u1[0], kap1 * u1[1], kap1 * u1[2])
        if self.use_integral:
            kap2 = S.kappa_beta(u2, k2[0], pp)[0]
            s2 = (kap2 * u2[0], kap2 * u2[1], kap2 * u2[2])
        else:
            s2 = ZERO3
        u_sl = (-s1[0] - s2[0], -s1[1] - s2[1], -s1[2] - s2[2])                 # R u_sat, (45), (A7)
        # (46) in the inertial frame (A10): eta_dot = k_v M (a s1 - b x_v) - b s1 + c x_v + c k_v/k_p s1
        cc = C * k_v / k_p - B
        y = (A * s1[0] - B * x_v[0], A * s1[1] - B * x_v[1], A * s1[2] - B * x_v[2])
        My: Vec3 | None
        if self.use_integral:
            My = S.mul_jacobian(u1, kap1, beta1, y)
            eta_dot = (k_v * My[0] + cc * s1[0] + C * x_v[0],
                       k_v * My[1] + cc * s1[1] + C * x_v[1],
                       k_v * My[2] + cc * s1[2] + C * x_v[2])
        else:
            My = None
            eta_dot = ZERO3
        self._eta_dot = eta_dot
        ctx = _SaturatedLawContext(u1, u2, s1, x_v, u_sl, y, cc, kap1, beta1, r1, k1, k2, eta_dot, My)
        return u_sl, ctx

    def integral_bias(self, k_min: float) -> Vec3:
        if not self.use_integral:
            return ZERO3
        k_eta = self._gains[2]
        eta = self.eta
        return S.sat((k_eta * eta[0], k_eta * eta[1], k_eta * eta[2]), self.eps2 * k_min, self.p)

    def bias_hat(self, ctx: _SaturatedLawContext) -> Vec3:
        """s(k_eta eta, eps2 k_min): at the equilibrium of (49) it cancels the bias, b = s2."""
        if not self.use_integral:
            return ZERO3
        u2 = ctx.u2
        kap2 = S.kappa_beta(u2, ctx.k2[0], self.p)[0]
        return (kap2 * u2[0], kap2 * u2[1], kap2 * u2[2])

    def law_rate(self, ctx: _SaturatedLawContext, x_v_d: Vec3) -> Vec3:
        k_p, k_v, k_eta, _, _, _ = self._gains
        pp = self.p
        k1, k2 = ctx.k1, ctx.k2
        x_v = ctx.x_v
        u1d = (k_p * x_v[0] + k_v * x_v_d[0], k_p * x_v[1] + k_v * x_v_d[1],
               k_p * x_v[2] + k_v * x_v_d[2])
        s1d = S.sat_jet(ctx.u1, u1d, None, k1[0], k1[1], k1[2], pp)[1]
        if self.use_integral:
            ed = ctx.eta_dot
            u2d = (k_eta * ed[0], k_eta * ed[1], k_eta * ed[2])
            s2d = S.sat_jet(ctx.u2, u2d, None, k2[0], k2[1], k2[2], pp)[1]
            ctx.u2d = u2d
        else:
            s2d = ZERO3
        ctx.u1d, ctx.s1d = u1d, s1d
        return (-s1d[0] - s2d[0], -s1d[1] - s2d[1], -s1d[2] - s2d[2])

    def law_accel(self, ctx: _SaturatedLawContext, x_v_d: Vec3, x_v_dd: Vec3, u_sld: Vec3) -> Vec3:
        pp = self.p
        k_p, k_v, k_eta, A, B, C = self._gains
        k1, k2 = ctx.k1, ctx.k2
        u1d, s1d = ctx.u1d, ctx.s1d
        u1dd = (k_p * x_v_d[0] + k_v * x_v_dd[0], k_p * x_v_d[1] + k_v * x_v_dd[1],
                k_p * x_v_d[2] + k_v * x_v_dd[2])
        s1dd = _some(S.sat_jet(ctx.u1, u1d, u1dd, k1[0], k1[1], k1[2], pp)[2])
        if self.use_integral:
            yd = (A * s1d[0] - B * x_v_d[0], A * s1d[1] - B * x_v_d[1], A * s1d[2] - B * x_v_d[2])
            Myd = S.mul_jacobian_dot(ctx.u1, u1d, ctx.kap1, ctx.beta1, k1[0], k1[1], pp, ctx.y, yd)
            ctx.Myd = Myd
            cc = ctx.cc
            eta_dd = (k_v * Myd[0] + cc * s1d[0] + C * x_v_d[0],
                      k_v * Myd[1] + cc * s1d[1] + C * x_v_d[1],
                      k_v * Myd[2] + cc * s1d[2] + C * x_v_d[2])
            u2dd = (k_eta * eta_dd[0], k_eta * eta_dd[1], k_eta * eta_dd[2])
            s2dd = _some(S.sat_jet(ctx.u2, ctx.u2d, u2dd, k2[0], k2[1], k2[2], pp)[2])
        else:
            s2dd = ZERO3
        return (-s1dd[0] - s2dd[0], -s1dd[1] - s2dd[1], -s1dd[2] - s2dd[2])

    def coupling(self, ctx: _SaturatedLawContext, x_v_d: Vec3) -> tuple[Vec3, Vec3]:
        """K_Delta^T and its time derivative, inertial frame, in the form ``coupling`` selects.

        ``"paper"``: (67), x_s^T P_s [0 I]^T + (1/k_c) s(u1)^T K_v with k_c = k_p / c
        (Appendix B), i.e. -b s1 + c x_v + (c k_v / k_p) s1.
        ``"full"``: the gradient of V_s1 (A8) with respect to x_v, which adds
        k_v M (a s1 - b x_v), M of (47) (docs/ERRATA.md on (67)); its derivative uses
        d/dt (M y) exactly (saturation.mul_jacobian_dot).
        ``"off"``: zero."""
        form = self.coupling_form
        if form == "off":
            return ZERO3, ZERO3
        cc, C = ctx.cc, self._gains[5]
        s1, s1d, x_v = ctx.s1, ctx.s1d, ctx.x_v
        K = (cc * s1[0] + C * x_v[0], cc * s1[1] + C * x_v[1], cc * s1[2] + C * x_v[2])
        Kd = (cc * s1d[0] + C * x_v_d[0], cc * s1d[1] + C * x_v_d[1], cc * s1d[2] + C * x_v_d[2])
        if form == "paper":
            return K, Kd
        _, k_v, _, A, B, _ = self._gains
        u1, y = ctx.u1, ctx.y
        My = ctx.My
        if My is None:
            My = S.mul_jacobian(u1, ctx.kap1, ctx.beta1, y)
        Myd = ctx.Myd
        if Myd is None:
            yd = (A * s1d[0] - B * x_v_d[0], A * s1d[1] - B * x_v_d[1], A * s1d[2] - B * x_v_d[2])
            k1 = ctx.k1
            Myd = S.mul_jacobian_dot(u1, ctx.u1d, ctx.kap1, ctx.beta1, k1[0], k1[1], self.p, y, yd)
        return ((K[0] + k_v * My[0], K[1] + k_v * My[1], K[2] + k_v * My[2]),       # (A10) bracket
                (Kd[0] + k_v * Myd[0], Kd[1] + k_v * Myd[1], Kd[2] + k_v * Myd[2]))

    # -- analysis ------------------------------------------------------------
    def lyapunov_vs1(self, e_p: Vec3, x_v: Vec3, eta: Vec3, k_min: float) -> float:
        """V_s1 of (A8) in the inertial coordinates of (A6), for the Lyapunov check."""
        G = self.gains
        u1 = (G.k_p * e_p[0] + G.k_v * x_v[0], G.k_p * e_p[1] + G.k_v * x_v[1], G.k_p * e_p[2] + G.k_v * x_v[2])
        u2 = (G.k_eta * eta[0], G.k_eta * eta[1], G.k_eta * eta[2])
        s1 = S.sat(u1, self.eps1 * k_min, self.p)
        quad = 0.5 * (G.a * dot(s1, s1) - 2.0 * G.b * dot(s1, x_v) + G.c * dot(x_v, x_v))
        k_c = G.k_p / G.c
        v = quad + S.integral_mu_kappa(norm(u1), self.eps1 * k_min, self.p) / k_c
        if self.use_integral:
            v += S.integral_mu_kappa(norm(u2), self.eps2 * k_min, self.p) / G.k_eta
        return v


def _row_rt(R: Mat3, Rd: Mat3, i: int) -> Vec3:
    """Row i of R^T R_d."""
    return (R[0][i] * Rd[0][0] + R[1][i] * Rd[1][0] + R[2][i] * Rd[2][0],
            R[0][i] * Rd[0][1] + R[1][i] * Rd[1][1] + R[2][i] * Rd[2][1],
            R[0][i] * Rd[0][2] + R[1][i] * Rd[1][2] + R[2][i] * Rd[2][2])


def _some(x: Vec3 | None) -> Vec3:
    """x, known not to be None (sat_jet's second derivative when it was asked for)."""
    assert x is not None
    return x
