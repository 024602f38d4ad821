"""The normed smooth saturation (44) and its time derivatives.

    s(x, k) = x kappa(x),   kappa = (||x||^p / k^p + 1)^(-1/p)

with Jacobian (47) M = kappa (I - beta x x^T / ||x||^2), where
beta = ||x||^p / (||x||^p + k^p). When both x and the limit k vary in time,
with gamma = x.x_dot / ||x||^2 - k_dot / k,

    s_dot  = kappa [x_dot - beta gamma x]
    s_ddot = kappa [x_ddot - 2 beta gamma x_dot
                    + (beta^2 gamma^2 - p beta (1 - beta) gamma^2 - beta gamma_dot) x]

    gamma_dot = (x_dot.x_dot + x.x_ddot)/||x||^2 - 2 (x.x_dot)^2/||x||^4 - (k_ddot/k - k_dot^2/k^2)

(these follow from kappa_dot = -kappa beta gamma and beta_dot = p beta (1 - beta) gamma).
Vectors are 3-tuples of floats.
"""
from __future__ import annotations

import math

from quadfmu.plant.kinematics import ZERO3, Mat3, Vec3


def kappa_beta(x: Vec3, k: float, p: float) -> tuple[float, float, float]:
    """(kappa, beta, ||x||) for s(x, k); k = 0 saturates everything to zero."""
    r = math.sqrt(x[0] * x[0] + x[1] * x[1] + x[2] * x[2])
    if k <= 0.0:
        return 0.0, 1.0, r
    if r == 0.0:
        return 1.0, 0.0, 0.0
    # math.pow(x, y) is x ** y for these positive bases (the same C pow), and compiles to it
    if r <= k:
        rho = math.pow(r / k, p)
        return math.pow(1.0 + rho, -1.0 / p), rho / (1.0 + rho), r
    inv = math.pow(k / r, p)               # avoids overflow of (r/k)^p far in saturation
    return (k / r) * math.pow(1.0 + inv, -1.0 / p), 1.0 / (1.0 + inv), r


def sat(x: Vec3, k: float, p: float) -> Vec3:
    """s(x, k) of (44)."""
    kap = kappa_beta(x, k, p)[0]
    return (kap * x[0], kap * x[1], kap * x[2])


def jacobian(x: Vec3, k: float, p: float) -> Mat3:
    """M = ds/dx of (47) as a 3x3 tuple matrix."""
    kap, beta, r = kappa_beta(x, k, p)
    if r == 0.0 or kap == 0.0:
        return ((kap, 0.0, 0.0), (0.0, kap, 0.0), (0.0, 0.0, kap))
    f = beta / (r * r)

    def m(i: int, j: int) -> float:
        return kap * ((1.0 if i == j else 0.0) - f * x[i] * x[j])
    return ((m(0, 0), m(0, 1), m(0, 2)), (m(1, 0), m(1, 1), m(1, 2)), (m(2, 0), m(2, 1), m(2, 2)))


def sat_jet(x: Vec3, xd: Vec3, xdd: Vec3 | None, k: float, kd: float, kdd: float,
            p: float) -> tuple[Vec3, Vec3, Vec3 | None, float, float]:
    """(s, s_dot, s_ddot, kappa, beta) along a trajectory x(t) with limit k(t).

    Pass ``xdd=None`` (and any kdd) when only the first derivative is needed;
    s_ddot is then None."""
    kap, beta, r = kappa_beta(x, k, p)
    s = (kap * x[0], kap * x[1], kap * x[2])
    sd = sat_rate(x, xd, k, kd, kap, beta, r)
    sdd = None if xdd is None else sat_accel(x, xd, xdd, k, kd, kdd, p, kap, beta, r)
    return s, sd, sdd, kap, beta


def sat_rate(x: Vec3, xd: Vec3, k: float, kd: float, kap: float, beta: float, r: float) -> Vec3:
    """s_dot along x(t) with limit k(t), from ``kappa_beta(x, k, p)``."""
    if kap == 0.0:
        return ZERO3
    if beta == 0.0:   # linear region to machine precision (or x = 0)
        return (kap * xd[0], kap * xd[1], kap * xd[2])
    r2 = r * r
    xxd = x[0] * xd[0] + x[1] * xd[1] + x[2] * xd[2]
    gamma = xxd / r2 - kd / k
    bg = beta * gamma
    return (kap * (xd[0] - bg * x[0]), kap * (xd[1] - bg * x[1]), kap * (xd[2] - bg * x[2]))


def sat_accel(x: Vec3, xd: Vec3, xdd: Vec3, k: float, kd: float, kdd: float, p: float,
              kap: float, beta: float, r: float) -> Vec3:
    """s_ddot along x(t) with limit k(t), from ``kappa_beta(x, k, p)``."""
    if kap == 0.0:
        return ZERO3
    if beta == 0.0:   # linear region to machine precision (or x = 0)
        return (kap * xdd[0], kap * xdd[1], kap * xdd[2])
    r2 = r * r
    xxd = x[0] * xd[0] + x[1] * xd[1] + x[2] * xd[2]
    gamma = xxd / r2 - kd / k
    bg = beta * gamma
    gamma_d = ((xd[0] * xd[0] + xd[1] * xd[1] + xd[2] * xd[2]
                + x[0] * xdd[0] + x[1] * xdd[1] + x[2] * xdd[2]) / r2
               - 2.0 * xxd * xxd / (r2 * r2) - (kdd / k - (kd / k) ** 2))
    cx = bg * bg - p * beta * (1.0 - beta) * gamma * gamma - beta * gamma_d
    c1 = 2.0 * bg
    return (kap * (xdd[0] - c1 * xd[0] + cx * x[0]),
            kap * (xdd[1] - c1 * xd[1] + cx * x[1]),
            kap * (xdd[2] - c1 * xd[2] + cx * x[2]))


def mul_jacobian(x: Vec3, kap: float, beta: float, y: Vec3) -> Vec3:
    """M y with M of (47) at x (kappa and beta as returned by kappa_beta)."""
    r2 = x[0] * x[0] + x[1] * x[1] + x[2] * x[2]
    if r2 == 0.0 or beta == 0.0:
        return (kap * y[0], kap * y[1], kap * y[2])
    f = beta * (x[0] * y[0] + x[1] * y[1] + x[2] * y[2]) / r2
    return (kap * (y[0] - f * x[0]), kap * (y[1] - f * x[1]), kap * (y[2] - f * x[2]))


def mul_jacobian_dot(x: Vec3, xd: Vec3, kap: float, beta: float, k: float, kd: float, p: float, y: Vec3,
                     yd: Vec3) -> Vec3:
    """d/dt (M y) along x(t), k(t), y(t)."""
    r2 = x[0] * x[0] + x[1] * x[1] + x[2] * x[2]
    if kap == 0.0:
        return ZERO3
    if r2 == 0.0 or beta == 0.0:
        return (kap * yd[0], kap * yd[1], kap * yd[2])
    # M y = kap (y - beta x (x.y) / r2)
    xy = x[0] * y[0] + x[1] * y[1] + x[2] * y[2]
    xxd = x[0] * xd[0] + x[1] * xd[1] + x[2] * xd[2]
    gamma = xxd / r2 - kd / k
    kap_d = -kap * beta * gamma
    beta_d = p * beta * (1.0 - beta) * gamma
    g = xy / r2                              # (x.y)/r2
    g_d = ((xd[0] * y[0] + xd[1] * y[1] + xd[2] * y[2] + x[0] * yd[0] + x[1] * yd[1] + x[2] * yd[2]) / r2
           - 2.0 * xy * xxd / (r2 * r2))
    bg = beta * g
    bg_d = beta_d * g + beta * g_d
    return (kap_d * (y[0] - bg * x[0]) + kap * (yd[0] - bg_d * x[0] - bg * xd[0]),
            kap_d * (y[1] - bg * x[1]) + kap * (yd[1] - bg_d * x[1] - bg * xd[1]),
            kap_d * (y[2] - bg * x[2]) + kap * (yd[2] - bg_d * x[2] - bg * xd[2]))


def integral_mu_kappa(r: float, k: float, p: float, n: int = 2000) -> float:
    """int_0^r mu kappa(mu) d mu, the radial terms of V_s1 (A8) (Simpson's rule)."""
    if r <= 0.0:
        return 0.0
    if k <= 0.0:
        return 0.0
    if n % 2:
        n += 1
    hh = r / n
    total = 0.0
    for i in range(n + 1):
        mu = i * hh
        w = 1.0 if i in (0, n) else (4.0 if i % 2 else 2.0)
        total += w * mu * kappa_beta((mu, 0.0, 0.0), k, p)[0]
    return total * hh / 3.0
