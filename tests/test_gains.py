"""The gains of controllers/gains.py, computed in plain Python, against scipy and numpy.

The FMUs compute their gains with the standard library only (their host may have no
numpy or scipy); here scipy.linalg.solve_continuous_are and numpy.roots are the oracles.
"""
import math
import random

import numpy as np
import pytest
import scipy.linalg

from quadfmu.controllers.gains import (A_78, B_78, attitude_lqr, care, convert_exact, cubic_roots,
                                       lqr_78, lqr_position_gains, loop_gains, lyapunov, riccati_a_ls,
                                       solve_linear, spectral_radius)
from quadfmu.plant.validation import ParameterError

TABLE1_ATTITUDE = (1e-2, 5.5, 1.0, 1e-4)          # Q_q, Q_w, Q_qi, R_q of roll and pitch
TABLE1_ATTITUDE_YAW = (1e-2, 5.5, 1.0, 8e-4)
TABLE1_POSITION = (93.0, 20.0, 0.1)              # q1, q2, q3


def _scipy_lqr_78(Q_q, Q_w, Q_qi, R_q):
    P = scipy.linalg.solve_continuous_are(np.array(A_78), np.array(B_78), np.diag([Q_q, Q_w, Q_qi]),
                                          np.array([[R_q]]))
    return np.linalg.solve(np.array([[R_q]]), np.array(B_78).T @ P).ravel()


def _perturbed(base, rng, n, decades):
    """Table 1, each weight alone scaled by 1/2 and 2, and n random points whose weights
    are each scaled by 10^U(-decades, decades)."""
    out = [tuple(base)]
    for i in range(len(base)):
        for f in (0.5, 2.0):
            out.append(tuple(b * f if j == i else b for j, b in enumerate(base)))
    for _ in range(n):
        out.append(tuple(b * 10.0 ** rng.uniform(-decades, decades) for b in base))
    return out


@pytest.mark.parametrize("base", [TABLE1_ATTITUDE, TABLE1_ATTITUDE_YAW], ids=["roll-pitch", "yaw"])
def test_attitude_lqr_equals_scipy_to_1e_12(base):
    """Newton-Kleinman in plain Python against scipy's Schur-method CARE solver, Table 1 and
    weights perturbed by up to a factor 2 (0.3 decades)."""
    rng = random.Random(7)
    worst = 0.0
    for w in _perturbed(base, rng, 150, 0.3):
        ours = np.array(lqr_78(*w))
        ref = _scipy_lqr_78(*w)
        rel = np.abs(ours - ref) / np.abs(ref)
        worst = max(worst, rel.max())
        assert rel.max() <= 1e-12, (w, ours, ref)
    print(f"\nattitude LQR (78), {base}: largest relative difference from scipy {worst:.2g}")


def test_attitude_lqr_is_exact_where_it_and_scipy_part():
    """Over six decades of every weight the two solvers can differ by more than 1e-12. Then the
    exact spectral-factorisation identities of (78) decide which one is right: with
    s^3 + a2 s^2 + a1 s + a0 = s^3 + K2 s^2 + (K1/2) s + K3/2 the closed-loop polynomial,
    Delta(s) Delta(-s) = -(s^6 - (Q_w/R) s^4 + (Q_q/(4R)) s^2 - Q_qi/(4R)), i.e.
    a2^2 - 2 a1 = Q_w/R, a1^2 - 2 a0 a2 = Q_q/(4R), a0^2 = Q_qi/(4R). Ours must satisfy them
    to 1e-12 everywhere, and never worse than scipy."""
    def defect(K, Q_q, Q_w, Q_qi, R):
        a2, a1, a0 = K[1], K[0] / 2.0, K[2] / 2.0
        # each identity scaled by the largest of its terms
        return max(abs(a2 * a2 - 2 * a1 - Q_w / R) / max(a2 * a2, Q_w / R),
                   abs(a1 * a1 - 2 * a0 * a2 - Q_q / (4 * R)) / max(a1 * a1, 2 * a0 * a2),
                   abs(a0 * a0 - Q_qi / (4 * R)) / (Q_qi / (4 * R)))
    rng = random.Random(11)
    parted = 0
    for w in _perturbed(TABLE1_ATTITUDE, rng, 250, 3.0):
        ours = lqr_78(*w)
        ref = tuple(_scipy_lqr_78(*w))
        d_ours, d_ref = defect(ours, *w), defect(ref, *w)
        assert d_ours <= 1e-12, (w, d_ours)
        if max(abs(a - b) / abs(b) for a, b in zip(ours, ref)) > 1e-12:
            parted += 1
            assert d_ours <= d_ref, (w, d_ours, d_ref)
    print(f"\nattitude LQR over 6 decades: {parted} of 257 points differ from scipy by > 1e-12; "
          f"there the identities hold better for ours")


def test_lqr_78_table1_gains():
    """The values docs/ERRATA.md lists (checked there with scipy)."""
    K1, K2, K3 = attitude_lqr((1e-2,) * 3, (5.5,) * 3, (1.0,) * 3, (1e-4, 1e-4, 8e-4))
    assert K1 == pytest.approx((306.87, 306.87, 108.77), abs=0.01)
    assert K2 == pytest.approx((235.17, 235.17, 83.569), abs=0.01)
    assert K3 == pytest.approx((100.0, 100.0, 35.355), abs=0.001)


def test_A18_equals_the_scipy_riccati_solution_to_1e_12():
    """(A18) closed form against scipy's P of (A17), R = 1/2, Table 1 and perturbed weights
    (one decade)."""
    rng = random.Random(3)
    B = np.array([[0.0], [1.0], [0.0]])
    worst = 0.0
    for q1, q2, q3 in _perturbed(TABLE1_POSITION, rng, 300, 1.0):
        k_p, k_v, k_eta = lqr_position_gains(q1, q2, q3)
        P = scipy.linalg.solve_continuous_are(np.array(riccati_a_ls(k_p, k_v)), B, np.diag([q1, q2, q3]),
                                              np.array([[0.5]]))
        rel = max(abs(P[0, 1] - k_p) / k_p, abs(P[1, 1] - k_v) / k_v, abs(P[1, 2] - k_eta) / k_eta)
        worst = max(worst, rel)
        assert rel <= 1e-12, (q1, q2, q3)
    print(f"\n(A18) against scipy: largest relative difference {worst:.2g}")


def test_care_solves_a_general_riccati_equation():
    """The Newton-Kleinman solver is not specific to (78): random stable 3x3 systems with two
    inputs, against scipy."""
    rng = np.random.default_rng(5)
    for _ in range(50):
        A = rng.normal(size=(3, 3))
        A -= (max(np.linalg.eigvals(A).real) + 0.5) * np.eye(3)        # K0 = 0 stabilizes
        B = rng.normal(size=(3, 2))
        L = rng.normal(size=(3, 3))
        Q = L @ L.T + 0.1 * np.eye(3)
        R = np.diag(rng.uniform(0.1, 10.0, size=2))
        P, K = care(A.tolist(), B.tolist(), Q.tolist(), R.tolist(), [[0.0] * 3, [0.0] * 3])
        P_ref = scipy.linalg.solve_continuous_are(A, B, Q, R)
        assert np.abs(np.array(P) - P_ref).max() <= 1e-10 * np.abs(P_ref).max()
        assert np.allclose(np.array(K), np.linalg.solve(R, B.T @ P_ref), rtol=1e-10, atol=1e-12)


def test_lyapunov_and_linear_solves():
    rng = np.random.default_rng(6)
    for _ in range(50):
        A = rng.normal(size=(3, 3)) - 3.0 * np.eye(3)
        L = rng.normal(size=(3, 3))
        M = L @ L.T
        P = np.array(lyapunov(A.tolist(), M.tolist()))
        assert np.abs(A.T @ P + P @ A + M).max() <= 1e-12 * max(1.0, np.abs(M).max(), np.abs(P).max())
        assert np.allclose(P, P.T, rtol=0, atol=0)
        b = rng.normal(size=4)
        S = rng.normal(size=(4, 4))
        assert np.allclose(solve_linear(S.tolist(), b.tolist()), np.linalg.solve(S, b), rtol=1e-10, atol=1e-12)
    with pytest.raises(ZeroDivisionError):
        solve_linear([[1.0, 2.0], [2.0, 4.0]], [1.0, 1.0])


def _sorted(z):
    return sorted((complex(x) for x in z), key=lambda w: (w.real, w.imag))


def test_cubic_roots_agree_with_numpy_roots():
    """Random cubics (three real roots, one real and a pair, close and wide root spreads)."""
    rng = random.Random(9)
    for _ in range(2000):
        kind = rng.randrange(3)
        if kind == 0:
            r = [rng.uniform(-10, 10) * 10.0 ** rng.uniform(-3, 3) for _ in range(3)]
            coeffs = np.poly(r)
        elif kind == 1:
            x = rng.uniform(-10, 10) * 10.0 ** rng.uniform(-3, 3)
            z = complex(rng.uniform(-10, 10), rng.uniform(0.01, 10)) * 10.0 ** rng.uniform(-3, 3)
            coeffs = np.poly([x, z, z.conjugate()]).real
        else:
            coeffs = np.array([rng.uniform(-5, 5) for _ in range(4)])
            if abs(coeffs[0]) < 1e-3:
                continue
        coeffs = coeffs * rng.uniform(0.1, 10.0)
        real, pair = cubic_roots(*map(float, coeffs))
        ours = _sorted(list(real) + list(pair))
        ref = sorted(np.roots(coeffs).astype(complex), key=lambda z: (z.real, z.imag))
        assert len(ours) == 3
        # match each numpy root with its nearest root of ours
        scale = max(abs(z) for z in ref)
        for z in ref:
            assert min(abs(z - w) for w in ours) <= 1e-7 * scale, (coeffs, ours, ref)
        # each of our roots is a root to rounding: |p(x)| small against the polynomial's terms
        for w in ours:
            terms = [abs(c) * abs(w) ** (3 - i) for i, c in enumerate(coeffs)]
            assert abs(np.polyval(coeffs, w)) <= 1e-12 * max(terms)


def test_exact_conversion_solves_the_implemented_loop_for_perturbed_weights():
    """The K_w, K_q, K_i of convert_exact give the LQR gains back through the implemented
    loop's K1 = 1 + k_i + k_w k_q, K2 = k_w + k_q/2, K3 = k_w k_i, and the root is that of
    numpy.roots for the cubic 2 k_w^3 - 2 K2 k_w^2 + (K1 - 1) k_w - K3."""
    rng = random.Random(4)
    for w in _perturbed(TABLE1_ATTITUDE, rng, 200, 1.0) + _perturbed(TABLE1_ATTITUDE_YAW, rng, 100, 1.0):
        K = lqr_78(*w)
        k_w, k_q, k_i = convert_exact(*K)
        assert min(k_w, k_q, k_i) > 0.0
        back = loop_gains(k_w, k_q, k_i)
        assert back == pytest.approx(K, rel=1e-12)
        roots = np.roots([2.0, -2.0 * K[1], K[0] - 1.0, -K[2]])
        real = [r.real for r in roots if abs(r.imag) <= 1e-9 * abs(r)]
        assert min(abs(k_w - r) for r in real) <= 1e-10 * k_w


def test_table1_exact_gains_and_the_printed_79_cubic():
    """docs/ERRATA.md (79): roll 234.52, 1.302, 0.4264 and yaw 82.92, 1.2945, 0.4264 solve the
    implemented loop; the cubic of the printed (79) gives 233.87, 1.306, 0.4276 for roll."""
    K1, K2, K3 = attitude_lqr((1e-2,) * 3, (5.5,) * 3, (1.0,) * 3, (1e-4, 1e-4, 8e-4))
    # to the digits printed there
    roll, yaw = convert_exact(K1[0], K2[0], K3[0]), convert_exact(K1[2], K2[2], K3[2])
    for got, want, tol in zip(roll, (234.52, 1.302, 0.4264), (0.005, 0.0005, 0.00005)):
        assert got == pytest.approx(want, abs=tol)
    for got, want, tol in zip(yaw, (82.92, 1.2945, 0.4264), (0.005, 0.00005, 0.00005)):
        assert got == pytest.approx(want, abs=tol)
    printed = max(r.real for r in np.roots([1.0, -K2[0], K1[0] - 1.0, -K3[0]]) if abs(r.imag) < 1e-9)
    assert printed == pytest.approx(233.87, abs=0.005)
    assert abs(printed - convert_exact(K1[0], K2[0], K3[0])[0]) > 0.5


def test_spectral_radius_agrees_with_numpy():
    rng = np.random.default_rng(8)
    for _ in range(500):
        M = rng.normal(size=(3, 3)) * 10.0 ** rng.uniform(-2, 2)
        assert spectral_radius(M.tolist()) == pytest.approx(max(abs(np.linalg.eigvals(M))), rel=1e-9)


def test_invalid_weights_are_refused_by_name():
    with pytest.raises(ParameterError) as err:
        attitude_lqr((1e-2,) * 3, (5.5,) * 3, (1.0, 1.0, 0.0), (1e-4,) * 3)
    assert err.value.name == "Q_qi[2]"
    with pytest.raises(ParameterError) as err:
        attitude_lqr((1e-2,) * 3, (5.5, math.nan, 5.5), (1.0,) * 3, (1e-4,) * 3)
    assert err.value.name == "Q_w[1]"


def test_exact_gains_fly_the_lemniscate_at_200hz_and_diverge_at_100hz():
    """The shipped scenario lemniscate-exact-200hz passes its criteria (in-process run of the
    same slave classes the FMUs wrap); the same flight at 100 Hz diverges, as the spectral
    radius 1.35 of the sampled loop says."""
    import dataclasses
    from pathlib import Path

    from quadfmu.fmus.build import slave_classes
    from quadfmu.orchestrator import read_scenario, run_scenario

    path = Path(__file__).resolve().parent.parent / "scenarios" / "lemniscate-exact-200hz.toml"
    sc = read_scenario(path)
    assert sc.step_size == 0.005
    res = run_scenario(path, resolver=slave_classes(), in_process=True, plots=False)
    assert res.status == "completed", res.message
    assert all(c.passed for c in res.criteria), [(c.name, c.value) for c in res.criteria if not c.passed]
    # 100 Hz, first 8 s (the loop closes at 4.5 s): the attitude loop diverges, the body rates
    # grow by orders of magnitude until the run stops (the abort guard, a non-finite value, or
    # the controller refusing a non-finite prediction)
    fast = dataclasses.replace(sc, step_size=0.01, stop_time=8.0)
    res = run_scenario(fast, resolver=slave_classes(), in_process=True, plots=False)
    assert res.status in ("diverged", "failed"), res.message
    assert any(s in res.message for s in ("non-finite", "not finite", "diverged")), res.message
    w = res.values[:, [res.names.index(f"plant.w_{a}") for a in "xyz"]]
    assert np.nanmax(np.abs(w)) > 100.0, np.nanmax(np.abs(w))       # rad/s
