"""Controller gains of the paper's Sections 3.2, 3.3 and 4.

Position loop (Theorem 3, Appendix C): closed-form LQR gains (A18) from the
weights q1, q2, q3, then a, b, c of Theorem 3 from (52)-(53) with the choice
w1 = k_p, w2 = k_v. Gains that violate Lemma 1 are refused.

Attitude loop (Section 4): LQR on the per-axis system (78) with weights
Q_q, Q_w, Q_qi, R_q gives K1, K2, K3; they are converted to K_w, K_q, K_i
either by (80) as printed (the paper's procedure, the default) or exactly,
so that the loop the controller implements is the LQR loop (docs/ERRATA.md on
(79): that loop has K2 = k_w + k_q/2, not the printed k_w + k_q).

Plain Python only (this module runs inside the FMUs, whose host may have no
numpy or scipy): the Riccati equation of (78) is solved by Newton-Kleinman
iteration with small dense solves, cubics by Cardano/Viete plus Newton
polishing. The tests check both against scipy.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from quadfmu.plant.validation import ParameterError, finite, positive, one_of

ATTITUDE_CONVERSIONS = ("paper", "exact")


@dataclass(frozen=True)
class PositionGains:
    k_p: float
    k_v: float
    k_eta: float
    a: float
    b: float
    c: float

    @property
    def s(self) -> float:
        """The ratio s = (w2 / w1) k_v of Lemma 1; here s = k_v^2 / k_p."""
        return self.k_v ** 2 / self.k_p


def lqr_position_gains(q1: float, q2: float, q3: float) -> tuple[float, float, float]:
    """(A18): k_p = sqrt(2 q1)/2, k_v = sqrt(2)/4 (sqrt(q3) + sqrt(4 q2 + q3 + 4 sqrt(2 q1))),
    k_eta = sqrt(2 q3)/2. (55) prints k_v with a wrong leading minus sign."""
    q1 = positive("q1", q1)
    q2 = positive("q2", q2)
    q3 = positive("q3", q3)
    k_p = math.sqrt(2.0 * q1) / 2.0
    k_v = math.sqrt(2.0) / 4.0 * (math.sqrt(q3) + math.sqrt(4.0 * q2 + q3 + 4.0 * math.sqrt(2.0 * q1)))
    k_eta = math.sqrt(2.0 * q3) / 2.0
    return k_p, k_v, k_eta


def riccati_a_ls(k_p: float, k_v: float) -> tuple:
    """The per-axis state matrix A_ls of (A16), which depends on the gains (rows)."""
    return ((0.0, 1.0, 0.0), (0.0, 0.0, 0.0), (k_p, k_v, 0.0))


def lemma1_holds(k_p: float, k_v: float) -> bool:
    """Lemma 1, inequalities (50) or (51), with s = k_v^2 / k_p."""
    s = k_v ** 2 / k_p
    r = k_p / k_v ** 2
    if s <= 1.0:
        return False
    root = math.sqrt((s - 1.0) * (s + 3.0))
    lo = 0.5 * (1.0 + s - root)
    hi = 0.5 * (1.0 + s + root)
    cond50 = lo < r < hi and r < 1.0 / (s - 1.0)
    cond51 = r < hi and r > 2.0
    return cond50 or cond51


def theorem3_abc(k_p: float, k_v: float) -> tuple[float, float, float]:
    """a (53), b = a k_p / k_v, c (52), with w1 = k_p and w2 = k_v (Theorem 3)."""
    w1, w2 = k_p, k_v
    a = (w1 * (k_v ** 3 + k_p * k_v) - w2 * k_p * k_v ** 2) / (k_p ** 2 * (2.0 * k_v ** 2 - k_p))
    c = (a * (k_p ** 2 / k_v - k_p * k_v) + w1) / k_v
    b = a * k_p / k_v
    return a, b, c


def position_gains(q1: float, q2: float, q3: float) -> PositionGains:
    """Gains of Theorem 3 from the weights of the cost (56)."""
    return gains_from(*lqr_position_gains(q1, q2, q3))


def explicit_gains(k_p, k_v, k_eta) -> bool:
    """True when the gains are given explicitly (all three), False when all are
    left unset (None or 0, meaning: from (A18)); anything else is refused."""
    given = {"k_p": k_p, "k_v": k_v, "k_eta": k_eta}
    for name, value in given.items():
        if value is not None:
            finite(name, value)
    unset = [n for n, v in given.items() if not v]
    if len(unset) in (0, 3):
        return not unset
    raise ParameterError(unset[0], "the gains k_p, k_v, k_eta are set together (all > 0) "
                                   f"or all left 0 to come from q1, q2, q3; {', '.join(unset)} unset")


def select_gains(q1, q2, q3, k_p=None, k_v=None, k_eta=None) -> PositionGains:
    """The explicit gains when all three are given, else those of (A18) from q1, q2, q3."""
    if explicit_gains(k_p, k_v, k_eta):
        return gains_from(k_p, k_v, k_eta)
    return position_gains(q1, q2, q3)


def gains_from(k_p: float, k_v: float, k_eta: float) -> PositionGains:
    """a, b, c of Theorem 3 for given gains; refuses gains that violate Lemma 1.

    With w1 = k_p and w2 = k_v, s = k_v^2 / k_p and Lemma 1 holds exactly when
    s > 1; every (A18) gain set satisfies it (s >= 1 + q2 / (2 k_p))."""
    k_p = positive("k_p", k_p)
    k_v = positive("k_v", k_v)
    k_eta = positive("k_eta", k_eta)
    if not lemma1_holds(k_p, k_v):
        raise ParameterError(
            "k_v", f"the gains k_p = {k_p:.6g}, k_v = {k_v:.6g} violate Lemma 1: s = k_v^2/k_p = "
                   f"{k_v ** 2 / k_p:.4g} must exceed 1 (raise k_v or lower k_p)")
    a, b, c = theorem3_abc(k_p, k_v)
    if not (a > 0.0 and c > a * k_p ** 2 / k_v ** 2):
        raise ParameterError("k_v", f"Theorem 2 needs a > 0 and c > a k_p^2/k_v^2, got a = {a:.6g}, c = {c:.6g}")
    return PositionGains(k_p, k_v, k_eta, a, b, c)


# --------------------------------------------------------------------------- small dense algebra
# Matrices are tuples of rows; sizes here are 3x3 at most, so plain Python is exact enough
# and fast (a full attitude LQR takes about a millisecond).


def _matmul(A, B):
    Bt = tuple(zip(*B))
    return tuple(tuple(sum(a * b for a, b in zip(row, col)) for col in Bt) for row in A)


def _transpose(A):
    return tuple(zip(*A))


def solve_linear(M, b) -> list[float]:
    """x with M x = b (M square), by Gaussian elimination with partial pivoting."""
    n = len(M)
    a = [list(map(float, row)) + [float(bi)] for row, bi in zip(M, b)]
    for col in range(n):
        piv = max(range(col, n), key=lambda r: abs(a[r][col]))
        if a[piv][col] == 0.0:
            raise ZeroDivisionError("singular linear system")
        a[col], a[piv] = a[piv], a[col]
        pr = a[col]
        for r in range(col + 1, n):
            f = a[r][col] / pr[col]
            if f != 0.0:
                row = a[r]
                for c in range(col, n + 1):
                    row[c] -= f * pr[c]
    x = [0.0] * n
    for r in range(n - 1, -1, -1):
        s = a[r][n] - sum(a[r][c] * x[c] for c in range(r + 1, n))
        x[r] = s / a[r][r]
    return x


def lyapunov(Acl, M) -> tuple:
    """The symmetric P with Acl^T P + P Acl + M = 0 (M symmetric), from the linear system
    in the n (n + 1) / 2 entries of P's upper triangle."""
    n = len(Acl)
    idx = {}
    m = 0
    for i in range(n):
        for j in range(i, n):
            idx[(i, j)] = idx[(j, i)] = m
            m += 1
    rows, rhs = [], []
    for i in range(n):
        for j in range(i, n):
            row = [0.0] * m
            for k in range(n):
                row[idx[(k, j)]] += Acl[k][i]          # (Acl^T P)_ij = sum_k Acl_ki P_kj
                row[idx[(i, k)]] += Acl[k][j]          # (P Acl)_ij = sum_k P_ik Acl_kj
            rows.append(row)
            rhs.append(-M[i][j])
    p = solve_linear(rows, rhs)
    return tuple(tuple(p[idx[(i, j)]] for j in range(n)) for i in range(n))


def care(A, B, Q, R, K0, max_iter: int = 100) -> tuple[tuple, tuple]:
    """Stabilizing solution P of A^T P + P A - P B R^-1 B^T P + Q = 0 and the gain
    K = R^-1 B^T P, by Newton-Kleinman iteration from a stabilizing gain K0.

    Each step solves the Lyapunov equation of the closed loop A - B K_k,
    (A - B K_k)^T P_k + P_k (A - B K_k) + Q + K_k^T R K_k = 0, and sets
    K_(k+1) = R^-1 B^T P_k. From a stabilizing K0 the iterates stay stabilizing
    and converge quadratically (Kleinman 1968); the loop stops when the gain no
    longer changes beyond rounding."""
    n, m = len(A), len(R)
    Bt = _transpose(B)
    K = tuple(tuple(float(x) for x in row) for row in K0)
    last = math.inf
    for _ in range(max_iter):
        BK = _matmul(B, K)
        Acl = tuple(tuple(A[i][j] - BK[i][j] for j in range(n)) for i in range(n))
        KtRK = _matmul(_transpose(K), _matmul(R, K))
        P = lyapunov(Acl, tuple(tuple(Q[i][j] + KtRK[i][j] for j in range(n)) for i in range(n)))
        BtP = _matmul(Bt, P)
        cols = [solve_linear(R, [BtP[r][c] for r in range(m)]) for c in range(n)]
        K_new = tuple(tuple(cols[c][r] for c in range(n)) for r in range(m))
        scale = max(abs(x) for row in K_new for x in row)
        change = max(abs(a - b) for ra, rb in zip(K_new, K) for a, b in zip(ra, rb)) / scale
        K = K_new
        if change <= 4.0 * 2.0 ** -52 or (change < 1e-12 and change >= last):
            return P, K
        last = change
    raise ArithmeticError(f"Newton-Kleinman did not converge in {max_iter} iterations "
                          f"(last relative change {last:.3g})")


def _polish(coeffs, x, iterations: int = 6):
    """Newton's method on the polynomial with these coefficients (highest first), from x;
    a step is kept only while it lowers |p(x)|."""
    def value(z):
        p = dp = 0.0
        for c in coeffs:
            dp = dp * z + p
            p = p * z + c
        return p, dp
    p, dp = value(x)
    for _ in range(iterations):
        if p == 0 or dp == 0:
            break
        y = x - p / dp
        q, dq = value(y)
        if abs(q) >= abs(p):
            break
        x, p, dp = y, q, dq
    return x


def cubic_roots(a: float, b: float, c: float, d: float) -> tuple[list[float], list[complex]]:
    """The roots of a x^3 + b x^2 + c x + d (real coefficients, a != 0): the real roots
    (ascending) and the complex ones (a conjugate pair, or none), each polished by Newton.

    Depressed cubic t^3 + p t + q with x = t - b/(3a): three real roots by Viete's
    trigonometric form when the discriminant (q/2)^2 + (p/3)^3 is negative, otherwise
    one real root by Cardano and the conjugate pair from it."""
    if a == 0.0:
        raise ZeroDivisionError("not a cubic: leading coefficient 0")
    b, c, d = b / a, c / a, d / a
    coeffs = (1.0, b, c, d)
    shift = b / 3.0
    p = c - b * b / 3.0
    q = 2.0 * b ** 3 / 27.0 - b * c / 3.0 + d
    disc = (q / 2.0) ** 2 + (p / 3.0) ** 3
    if disc < 0.0:                                   # three distinct real roots (p < 0)
        mag = 2.0 * math.sqrt(-p / 3.0)
        arg = max(-1.0, min(1.0, 3.0 * q / (p * mag)))
        theta = math.acos(arg) / 3.0
        real = [_polish(coeffs, mag * math.cos(theta - 2.0 * math.pi * k / 3.0) - shift) for k in range(3)]
        return sorted(real), []
    s = math.sqrt(disc)
    u = math.copysign(abs(-q / 2.0 + s) ** (1.0 / 3.0), -q / 2.0 + s)
    v = math.copysign(abs(-q / 2.0 - s) ** (1.0 / 3.0), -q / 2.0 - s)
    x1 = _polish(coeffs, u + v - shift)
    # deflate: x^2 + e x + f = (x^3 + b x^2 + c x + d) / (x - x1)
    e = b + x1
    f = c + x1 * e
    half = -e / 2.0
    rad = half * half - f
    if rad >= 0.0:                                   # a double root, or rounding at one
        r = math.sqrt(rad)
        return sorted([x1, _polish(coeffs, half + r), _polish(coeffs, half - r)]), []
    z = _polish(coeffs, complex(half, math.sqrt(-rad)))
    return [x1], [z, z.conjugate()]


# --------------------------------------------------------------------------- attitude (Section 4)


@dataclass(frozen=True)
class AttitudeGains:
    """Diagonal gains (one entry per body axis) and the LQR gains they came from."""
    k_w: tuple
    k_q: tuple
    k_i: tuple
    K1: tuple
    K2: tuple
    K3: tuple
    conversion: str


#: The per-axis system (78) in the states (q_ve, e_w, q_i): q_ve_dot = 1/2 e_w (59, linearised),
#: e_w_dot = u (62), q_i_dot = q_ve (64).
A_78 = ((0.0, 0.5, 0.0), (0.0, 0.0, 0.0), (1.0, 0.0, 0.0))
B_78 = ((0.0,), (1.0,), (0.0,))


def lqr_78(Q_q: float, Q_w: float, Q_qi: float, R_q: float) -> tuple[float, float, float]:
    """[K1, K2, K3] minimising the LQR cost of one axis of (78) with Q = diag(Q_q, Q_w, Q_qi)
    and R = R_q.

    Newton-Kleinman starts from the gain that puts all three closed-loop poles at -w0,
    w0 = (Q_qi / (4 R_q))^(1/6): the closed loop of (78) with u = -K x has the
    characteristic polynomial s^3 + K2 s^2 + (K1/2) s + K3/2, so K0 = (6 w0^2, 3 w0, 2 w0^3).
    The product of the optimal poles is sqrt(Q_qi / (4 R_q)), hence that scale."""
    w0 = (Q_qi / (4.0 * R_q)) ** (1.0 / 6.0)
    K0 = ((6.0 * w0 * w0, 3.0 * w0, 2.0 * w0 ** 3),)
    Q = ((Q_q, 0.0, 0.0), (0.0, Q_w, 0.0), (0.0, 0.0, Q_qi))
    _, K = care(A_78, B_78, Q, ((R_q,),), K0)
    return K[0][0], K[0][1], K[0][2]


def attitude_lqr(Q_q, Q_w, Q_qi, R_q) -> tuple[tuple, tuple, tuple]:
    """Per-axis LQR gains [K1, K2, K3] of the system (78)."""
    K1, K2, K3 = [], [], []
    for axis in range(3):
        names = ("Q_q", "Q_w", "Q_qi", "R_q")
        vals = [positive(f"{n}[{axis}]", v[axis]) for n, v in zip(names, (Q_q, Q_w, Q_qi, R_q))]
        try:
            k = lqr_78(*vals)
        except (ArithmeticError, ZeroDivisionError) as e:
            raise ParameterError("Q_q", f"the LQR of (78) cannot be solved for axis {axis} "
                                        f"with Q_q, Q_w, Q_qi, R_q = {vals}: {e}") from None
        K1.append(k[0])
        K2.append(k[1])
        K3.append(k[2])
    return tuple(K1), tuple(K2), tuple(K3)


def loop_gains(k_w: float, k_q: float, k_i: float) -> tuple[float, float, float]:
    """[K1, K2, K3] of the loop the controller implements, linearised at e_q = [0, 1]:
    tau_n = -(1 + k_i) q_ve - k_q q_ve_dot - k_w x3 with x3 = e_w + k_q q_ve + k_i q_i (70)
    and q_ve_dot = 1/2 e_w (59) gives e_w_dot = -K1 q_ve - K2 e_w - K3 q_i with
    K1 = 1 + k_i + k_w k_q, K2 = k_w + k_q/2, K3 = k_w k_i. The printed (79) has
    K2 = k_w + k_q (docs/ERRATA.md)."""
    return 1.0 + k_i + k_w * k_q, k_w + 0.5 * k_q, k_w * k_i


def convert_paper(K1: float, K2: float, K3: float) -> tuple[float, float, float]:
    """(80) as printed: K_w = (K3 + K2)/K1, K_i = K1 K3/(K3 + K2), K_q = K2 - K_w."""
    k_w = (K3 + K2) / K1
    k_i = K1 * K3 / (K3 + K2)
    k_q = K2 - k_w
    return k_w, k_q, k_i


def convert_exact(K1: float, K2: float, K3: float) -> tuple[float, float, float]:
    """k_w, k_q, k_i whose implemented loop (:func:`loop_gains`) has exactly the LQR gains.

    K1 = 1 + k_i + k_w k_q, K2 = k_w + k_q/2, K3 = k_w k_i; eliminating
    k_q = 2 (K2 - k_w) and k_i = K3 / k_w gives the cubic
    2 k_w^3 - 2 K2 k_w^2 + (K1 - 1) k_w - K3 = 0 (docs/ERRATA.md on (79)). Of its real
    roots with k_w, k_q, k_i > 0 the largest k_w is taken (the rate damping in k_w,
    as LQR puts it); for Table 1 there is only one real root."""
    real, _ = cubic_roots(2.0, -2.0 * K2, K1 - 1.0, -K3)
    candidates = []
    for k_w in real:
        if k_w <= 0.0:
            continue
        k_q = 2.0 * (K2 - k_w)
        k_i = K3 / k_w
        if k_q > 0.0 and k_i > 0.0:
            candidates.append((k_w, k_q, k_i))
    if not candidates:
        raise ParameterError("attitude_gains", f"no k_w, k_q, k_i > 0 give the LQR loop "
                                               f"K1={K1:.6g}, K2={K2:.6g}, K3={K3:.6g}")
    return max(candidates)


def attitude_gains(Q_q, Q_w, Q_qi, R_q, conversion: str = "paper") -> AttitudeGains:
    """K_w, K_q, K_i per body axis from Table 1's weights (Section 4)."""
    one_of("attitude_gains", conversion, ATTITUDE_CONVERSIONS)
    K1, K2, K3 = attitude_lqr(Q_q, Q_w, Q_qi, R_q)
    conv = convert_paper if conversion == "paper" else convert_exact
    k_w, k_q, k_i = zip(*(conv(K1[i], K2[i], K3[i]) for i in range(3)))
    for name, vals in (("k_w", k_w), ("k_q", k_q), ("k_i", k_i)):
        if min(vals) <= 0.0:
            raise ParameterError("attitude_gains", f"the conversion '{conversion}' gives a non-positive {name} = {vals}")
    return AttitudeGains(tuple(k_w), tuple(k_q), tuple(k_i), K1, K2, K3, conversion)


def closed_loop_79(k_w: float, k_q: float, k_i: float) -> tuple:
    """Per-axis closed-loop matrix, states (q_ve, e_w, q_i), of the loop the controller
    implements (:func:`loop_gains`: (79) with the corrected K2 = k_w + k_q/2)."""
    K1, K2, K3 = loop_gains(k_w, k_q, k_i)
    return ((0.0, 0.5, 0.0), (-K1, -K2, -K3), (1.0, 0.0, 0.0))


def closed_loop_79_as_printed(k_w: float, k_q: float, k_i: float) -> tuple:
    """The closed-loop matrix of (79) as printed (K2 = k_w + k_q), which (80) was derived for."""
    K1, K3 = 1.0 + k_i + k_w * k_q, k_w * k_i
    return ((0.0, 0.5, 0.0), (-K1, -(k_w + k_q), -K3), (1.0, 0.0, 0.0))


def closed_loop_eigenvalues(k_w: float, k_q: float, k_i: float) -> list[complex]:
    """Eigenvalues of :func:`closed_loop_79`: the roots of s^3 + K2 s^2 + (K1/2) s + K3/2."""
    K1, K2, K3 = loop_gains(k_w, k_q, k_i)
    real, pair = cubic_roots(1.0, K2, 0.5 * K1, 0.5 * K3)
    return sorted([complex(x) for x in real] + pair, key=lambda z: (z.real, z.imag))


def sampled_loop(k_w: float, k_q: float, k_i: float, h: float) -> tuple:
    """The per-axis loop as the FMUs run it, linearised: the torque computed at t_k is
    held over [t_k, t_k + h) (so e_w_dot = u_k, q_ve_dot = e_w / 2 integrate exactly)
    and the integrator (64) takes a forward-Euler step. x_(k+1) = Phi x_k, x = (q_ve, e_w, q_i)."""
    K1, K2, K3 = loop_gains(k_w, k_q, k_i)
    a, b = 0.25 * h * h, h
    return ((1.0 - a * K1, 0.5 * h - a * K2, -a * K3),
            (-b * K1, 1.0 - b * K2, -b * K3),
            (h, 0.0, 1.0))


def spectral_radius(M) -> float:
    """Largest |eigenvalue| of a 3x3 matrix, from the roots of its characteristic polynomial."""
    (a, b, c), (d, e, f), (g, hh, i) = M
    tr = a + e + i
    minors = (a * e - b * d) + (a * i - c * g) + (e * i - f * hh)
    det = a * (e * i - f * hh) - b * (d * i - f * g) + c * (d * hh - e * g)
    real, pair = cubic_roots(1.0, -tr, minors, -det)
    return max(abs(z) for z in [*real, *pair])


TABLE1_ATTITUDE = dict(Q_q=(1e-2,) * 3, Q_w=(5.5,) * 3, Q_qi=(1.0,) * 3, R_q=(1e-4, 1e-4, 8e-4))


def main() -> int:
    """``python -m quadfmu.controllers.gains``: the Table 1 attitude gains of both conversions,
    the eigenvalues of the loop the controller implements, and the spectral radius of
    that loop sampled at 100 Hz and 200 Hz."""
    for conversion in ATTITUDE_CONVERSIONS:
        G = attitude_gains(**TABLE1_ATTITUDE, conversion=conversion)
        print(f"conversion = {conversion!r}")
        for axis, name in enumerate("xyz"):
            k = (G.k_w[axis], G.k_q[axis], G.k_i[axis])
            eig = ", ".join(f"{z.real:.6g}" + (f"{z.imag:+.6g}j" if z.imag else "")
                            for z in closed_loop_eigenvalues(*k))
            rho = [spectral_radius(sampled_loop(*k, h)) for h in (0.01, 0.005)]
            print(f"  {name}: k_w = {k[0]:.6g}, k_q = {k[1]:.6g}, k_i = {k[2]:.6g}; "
                  f"eigenvalues {eig}; spectral radius {rho[0]:.4f} at 100 Hz, {rho[1]:.4f} at 200 Hz")
    G = attitude_gains(**TABLE1_ATTITUDE)
    print("LQR (78): " + "; ".join(f"{n} = ({', '.join(f'{x:.6g}' for x in getattr(G, n))})"
                                   for n in ("K1", "K2", "K3")))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
