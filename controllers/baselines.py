"""Baseline position laws for the comparisons of Section 5 (Figures 10-12).

The paper compares its normed saturation (44)-(45) with three laws that it cites
but describes only in words: a nested saturation ([39]), a law that saturates
each component separately ([40]) and a robust law with a per-component saturated
integral ([14]). The classes below are representative forms of those three
structures, not transcriptions of the cited papers. Each is a
:class:`~quadfmu.controllers.position.PositionControllerBase`, so errors (8)-(9),
k_min (48), the thrust and attitude extraction (32)-(38) and the desired rates
(39) are the shared ones and only the virtual input u_sl = R u_sat (inertial)
differs.

Per-component smooth saturation, the scalar form of (44)::

    sigma(x, k) = x (|x|^p / k^p + 1)^(-1/p),      |sigma(x, k)| < k,

with p the ``p`` parameter (30 in Table 1). Per-axis bounds are
k_1 = eps1 k_min / sqrt(3) for the feedback and k_2 = eps2 k_min / sqrt(3) for the
integral (Section 5, "Robustness Comparisons"), so that

    ||u_sl|| <= sqrt(3) (k_1 + k_2) = (eps1 + eps2) k_min = k_min

and the thrust stays within T_max exactly as for the paper's law (41), (48).

Gains: the same k_p, k_v, k_eta as the paper's law ((A18) from q1, q2, q3, or the
explicit k_p, k_v, k_eta parameters), so that every law has the same linear
region u_sl = -(k_p e_p + k_v x_v) [- k_eta eta] and only the saturation
structure differs. With x_v = R e_v the inertial velocity error (A5),
e_p_dot = x_v exactly, and all the laws, i = x, y, z:

* nested ([39]), :class:`NestedSaturationController`::

      u_sl,i = -sigma(k_v x_v,i + sigma(k_p e_p,i, k_in), k_1),   k_in = k_1 / 2,

  position error inside, velocity error on the outer function. k_in = k_1/2 is
  the classic choice of nested designs: the inner term never uses more than half
  of the outer bound, so the velocity term always keeps the other half. In
  saturation the speed settles near k_in / k_v per axis. No integral action.
* componentwise ([40]), :class:`ComponentwiseSaturatedController`::

      u_sl,i = -sigma(k_p e_p,i + k_v x_v,i, k_1),

  no integral action.
* componentwise-robust ([14]), :class:`ComponentwiseRobustController`::

      u_sl,i = -sigma(k_p e_p,i + k_v x_v,i, k_1) - sigma(k_eta eta_i, k_2),
      eta_dot_i = k_p e_p,i + k_v x_v,i,

  the integral (10) with w1 = k_p, w2 = k_v (the linear region of (46)). At an
  equilibrium with a constant inertial bias b, u_sl = -b; the integral term can
  supply at most k_2 per axis, so a bias component |b_i| > k_2 leaves the
  steady error |e_p,i| = sigma^-1(|b_i| - k_2, k_1) / k_p ~ (|b_i| - k_2) / k_p.

``use_integral`` exists on every law (the same parameter set as the paper's
law); the nested and componentwise laws have no integral and ignore it, the
robust law switches its integral with it.

Time derivatives: u_sl_dot and u_sl_ddot are analytic (no numerical
differentiation), from the scalar jet of sigma along x(t) with a time-varying
bound k(t) = c k_min(t) (:func:`sat1_jet`). With kappa = (1 + |x/k|^p)^(-1/p),
beta = |x|^p / (|x|^p + k^p) and G = x_dot - x k_dot / k::

    sigma_dot  = kappa (x_dot - beta G)
    sigma_ddot = kappa (x_ddot - beta G_dot - (beta/x) G (x_dot - beta G)
                        - p (1 - beta) (beta/x) G^2),
    G_dot = x_ddot - x_dot k_dot / k - x (k_ddot / k - k_dot^2 / k^2),

(the one-dimensional case of the formulas in quadfmu.controllers.saturation;
beta / x ~ |x|^(p-1) / k^p is finite at x = 0).
"""
from __future__ import annotations

import math
from typing import Any

from quadfmu.plant.kinematics import ZERO3, Vec3
from .position import IntegralState, Jet

#: Per-component saturation values kept between a law and its derivatives.
Ctx = dict[str, Any]

SQRT3 = math.sqrt(3.0)
#: k_in / k_out of the nested law
NESTED_INNER_RATIO = 0.5


# --------------------------------------------------------------------------- scalar saturation

def sat1_kb(x: float, k: float, p: float) -> tuple[float, float, float]:
    """(kappa, beta, beta / x) of sigma(x, k); k <= 0 saturates everything to zero."""
    if k <= 0.0:
        return 0.0, 1.0, 0.0
    r = abs(x)
    if r == 0.0:
        return 1.0, 0.0, 0.0
    if r <= k:
        rho = math.pow(r / k, p)
        beta = rho / (1.0 + rho)
        return math.pow(1.0 + rho, -1.0 / p), beta, beta / x
    inv = math.pow(k / r, p)               # no overflow of (r/k)^p far in saturation
    beta = 1.0 / (1.0 + inv)
    return (k / r) * math.pow(1.0 + inv, -1.0 / p), beta, beta / x


def sat1(x: float, k: float, p: float) -> float:
    """sigma(x, k), the scalar form of (44)."""
    return sat1_kb(x, k, p)[0] * x


def _rate(kap: float, beta: float, x: float, xd: float, k: float, kd: float) -> tuple[float, float]:
    """(sigma_dot, G) from kappa, beta."""
    if kap == 0.0:
        return 0.0, 0.0
    G = xd - x * kd / k
    return kap * (xd - beta * G), G


def _accel(kap: float, beta: float, bx: float, p: float, x: float, xd: float, xdd: float, k: float,
           kd: float, kdd: float, G: float) -> float:
    """sigma_ddot from kappa, beta, beta/x and G = x_dot - x k_dot / k."""
    if kap == 0.0:
        return 0.0
    rk = kd / k
    Gd = xdd - xd * rk - x * (kdd / k - rk * rk)
    return kap * (xdd - beta * Gd - bx * G * (xd - beta * G) - p * (1.0 - beta) * bx * G * G)


def sat1_jet(x: float, xd: float, xdd: float, k: float, kd: float, kdd: float,
             p: float) -> tuple[float, float, float]:
    """(sigma, sigma_dot, sigma_ddot) along x(t) with the bound k(t)."""
    kap, beta, bx = sat1_kb(x, k, p)
    sd, G = _rate(kap, beta, x, xd, k, kd)
    return kap * x, sd, _accel(kap, beta, bx, p, x, xd, xdd, k, kd, kdd, G)


# --------------------------------------------------------------------------- laws

class _PerComponentLaw(IntegralState):
    """Shared parameters of the baselines: those of the paper's law, the same gains (the
    integrator stays at zero unless the law sets ``_eta_dot``)."""

    def _bound(self, k: Jet, share: float) -> Jet:
        """Per-axis bound share k_min / sqrt(3) and its two derivatives."""
        c = share / SQRT3
        return c * k[0], c * k[1], c * k[2]


class ComponentwiseSaturatedController(_PerComponentLaw):
    """[40]-style law: u_sl,i = -sigma(k_p e_p,i + k_v x_v,i, eps1 k_min / sqrt(3)); no integral."""

    def law(self, e_p: Vec3, x_v: Vec3, k: Jet) -> tuple[Vec3, Ctx]:
        kp, kv, pp = self._gains[0], self._gains[1], self.p
        kb = self._bound(k, self.eps1)
        u1 = (kp * e_p[0] + kv * x_v[0], kp * e_p[1] + kv * x_v[1], kp * e_p[2] + kv * x_v[2])
        j = [sat1_kb(u1[i], kb[0], pp) for i in range(3)]
        ctx = {"u1": u1, "j1": j, "kb": kb, "x_v": x_v}
        return (-j[0][0] * u1[0], -j[1][0] * u1[1], -j[2][0] * u1[2]), ctx

    def law_rate(self, ctx: Ctx, x_v_d: Vec3) -> Vec3:
        kp, kv = self._gains[0], self._gains[1]
        u1, j, kb, x_v = ctx["u1"], ctx["j1"], ctx["kb"], ctx["x_v"]
        u1d = (kp * x_v[0] + kv * x_v_d[0], kp * x_v[1] + kv * x_v_d[1], kp * x_v[2] + kv * x_v_d[2])
        r = [_rate(j[i][0], j[i][1], u1[i], u1d[i], kb[0], kb[1]) for i in range(3)]
        ctx["u1d"], ctx["r1"] = u1d, r
        return (-r[0][0], -r[1][0], -r[2][0])

    def law_accel(self, ctx: Ctx, x_v_d: Vec3, x_v_dd: Vec3, u_sl_d: Vec3) -> Vec3:
        kp, kv, pp = self._gains[0], self._gains[1], self.p
        u1, u1d, j, r, kb = ctx["u1"], ctx["u1d"], ctx["j1"], ctx["r1"], ctx["kb"]
        a = [-_accel(j[i][0], j[i][1], j[i][2], pp, u1[i], u1d[i], kp * x_v_d[i] + kv * x_v_dd[i],
                     kb[0], kb[1], kb[2], r[i][1]) for i in range(3)]
        return (a[0], a[1], a[2])


class NestedSaturationController(_PerComponentLaw):
    """[39]-style nested law: u_sl,i = -sigma(k_v x_v,i + sigma(k_p e_p,i, k_in), k_out),
    k_out = eps1 k_min / sqrt(3), k_in = k_out / 2; no integral."""

    def law(self, e_p: Vec3, x_v: Vec3, k: Jet) -> tuple[Vec3, Ctx]:
        kp, kv, pp = self._gains[0], self._gains[1], self.p
        ko = self._bound(k, self.eps1)
        ki = (NESTED_INNER_RATIO * ko[0], NESTED_INNER_RATIO * ko[1], NESTED_INNER_RATIO * ko[2])
        a = (kp * e_p[0], kp * e_p[1], kp * e_p[2])
        jin = [sat1_kb(a[i], ki[0], pp) for i in range(3)]
        y = (kv * x_v[0] + jin[0][0] * a[0], kv * x_v[1] + jin[1][0] * a[1], kv * x_v[2] + jin[2][0] * a[2])
        jout = [sat1_kb(y[i], ko[0], pp) for i in range(3)]
        ctx = {"a": a, "y": y, "jin": jin, "jout": jout, "ki": ki, "ko": ko, "x_v": x_v}
        return (-jout[0][0] * y[0], -jout[1][0] * y[1], -jout[2][0] * y[2]), ctx

    def law_rate(self, ctx: Ctx, x_v_d: Vec3) -> Vec3:
        kp, kv = self._gains[0], self._gains[1]
        a, y, jin, jout, ki, ko, x_v = (ctx[n] for n in ("a", "y", "jin", "jout", "ki", "ko", "x_v"))
        ad = (kp * x_v[0], kp * x_v[1], kp * x_v[2])                  # e_p_dot = x_v
        rin = [_rate(jin[i][0], jin[i][1], a[i], ad[i], ki[0], ki[1]) for i in range(3)]
        yd = (kv * x_v_d[0] + rin[0][0], kv * x_v_d[1] + rin[1][0], kv * x_v_d[2] + rin[2][0])
        rout = [_rate(jout[i][0], jout[i][1], y[i], yd[i], ko[0], ko[1]) for i in range(3)]
        ctx.update(ad=ad, rin=rin, yd=yd, rout=rout)
        return (-rout[0][0], -rout[1][0], -rout[2][0])

    def law_accel(self, ctx: Ctx, x_v_d: Vec3, x_v_dd: Vec3, u_sl_d: Vec3) -> Vec3:
        kp, kv, pp = self._gains[0], self._gains[1], self.p
        a, ad, y, yd, jin, jout, rin, rout, ki, ko = (
            ctx[n] for n in ("a", "ad", "y", "yd", "jin", "jout", "rin", "rout", "ki", "ko"))
        out: list[float] = []
        for i in range(3):
            zdd = _accel(jin[i][0], jin[i][1], jin[i][2], pp, a[i], ad[i], kp * x_v_d[i],
                         ki[0], ki[1], ki[2], rin[i][1])
            ydd = kv * x_v_dd[i] + zdd
            out.append(-_accel(jout[i][0], jout[i][1], jout[i][2], pp, y[i], yd[i], ydd,
                               ko[0], ko[1], ko[2], rout[i][1]))
        return (out[0], out[1], out[2])


class ComponentwiseRobustController(ComponentwiseSaturatedController):
    """[14]-style robust law: the componentwise feedback plus a per-component saturated
    integral, u_sl,i = -sigma(u1_i, eps1 k_min/sqrt(3)) - sigma(k_eta eta_i, eps2 k_min/sqrt(3)),
    eta_dot = u1 = k_p e_p + k_v x_v ((10) with w1 = k_p, w2 = k_v)."""

    def law(self, e_p: Vec3, x_v: Vec3, k: Jet) -> tuple[Vec3, Ctx]:
        u_fb, ctx = super().law(e_p, x_v, k)
        if not self.use_integral:
            self._eta_dot = ZERO3
            return u_fb, ctx
        ke, pp = self._gains[2], self.p
        k2 = self._bound(k, self.eps2)
        eta = self.eta
        u2 = (ke * eta[0], ke * eta[1], ke * eta[2])
        j2 = [sat1_kb(u2[i], k2[0], pp) for i in range(3)]
        self._eta_dot = ctx["u1"]                                       # (10), w1 = k_p, w2 = k_v
        ctx.update(u2=u2, j2=j2, k2=k2)
        return (u_fb[0] - j2[0][0] * u2[0], u_fb[1] - j2[1][0] * u2[1], u_fb[2] - j2[2][0] * u2[2]), ctx

    def law_rate(self, ctx: Ctx, x_v_d: Vec3) -> Vec3:
        u_d = super().law_rate(ctx, x_v_d)
        if not self.use_integral:
            return u_d
        ke = self._gains[2]
        u2, j2, k2, u1 = ctx["u2"], ctx["j2"], ctx["k2"], ctx["u1"]
        u2d = (ke * u1[0], ke * u1[1], ke * u1[2])
        r2 = [_rate(j2[i][0], j2[i][1], u2[i], u2d[i], k2[0], k2[1]) for i in range(3)]
        ctx.update(u2d=u2d, r2=r2)
        return (u_d[0] - r2[0][0], u_d[1] - r2[1][0], u_d[2] - r2[2][0])

    def law_accel(self, ctx: Ctx, x_v_d: Vec3, x_v_dd: Vec3, u_sl_d: Vec3) -> Vec3:
        u_dd = super().law_accel(ctx, x_v_d, x_v_dd, u_sl_d)
        if not self.use_integral:
            return u_dd
        ke, pp = self._gains[2], self.p
        u2, u2d, j2, r2, k2, u1d = (ctx[n] for n in ("u2", "u2d", "j2", "r2", "k2", "u1d"))
        a = [u_dd[i] - _accel(j2[i][0], j2[i][1], j2[i][2], pp, u2[i], u2d[i], ke * u1d[i],
                              k2[0], k2[1], k2[2], r2[i][1]) for i in range(3)]
        return (a[0], a[1], a[2])
