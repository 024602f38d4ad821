"""The options behind the Remark 2 measurements (docs/bias.md): the position controller's
``bias_estimate`` and the reference's ``lemniscate_yaw``."""
from __future__ import annotations

import numpy as np
import pytest

from quadfmu.controllers.position import SaturatedPositionController
from quadfmu.controllers.reference import LEMNISCATE_RATE, ReferenceGenerator
from quadfmu.plant import kinematics as kin

Z = (0.0, 0.0, 0.0)


def hover_equilibrium(bias_estimate, b, m=0.55, g=9.81):
    """The controller at the equilibrium of (49) under an inertial bias b: e_p = 0, x_v = 0,
    s(k_eta eta, eps2 k_min) = b (the normed saturation (44) inverted: |x| = |s| / (1 - (|s|/k)^p)^(1/p)),
    and the attitude equal to the q_d it asks for (a fixed point). Returns the command and the
    true x_v_dot = g e3 + b - (T/m) R e3 there."""
    c = SaturatedPositionController(bias_estimate=bias_estimate)
    k = c.eps2 * (c.T_max / m - g)                 # eps2 k_min (48) in hover
    nb = float(np.linalg.norm(b))
    x = np.array(b) / (1.0 - (nb / k) ** c.p) ** (1.0 / c.p)
    c.set_state([0.0, 0.0, 0.0, *(x / c.gains.k_eta), 0.0, 0.0, 0.0])
    q = (0.0, 0.0, 0.0, 1.0)
    for _ in range(2000):
        cmd = c.compute(Z, Z, q, Z, Z, Z, Z, Z, Z, 0.0, 0.0, 0.0)
        if cmd.q_d == q:
            break
        q = cmd.q_d
    R = np.array(kin.rotation(q))
    return cmd, np.array([0.0, 0.0, g]) + np.array(b) - cmd.T / m * R[:, 2]


@pytest.mark.parametrize("b", [(0.1, -0.05, 0.02), (0.0, 0.25, -0.1), (-0.3, 0.0, 0.0)])
def test_at_the_biased_equilibrium_the_integral_estimate_asks_for_no_rotation(b):
    """At rest under a bias that the integral cancels, the vehicle's true acceleration error is
    0, so the desired attitude must not move: w_d = w_d_dot = 0. Taking the bias as 0 in
    x_v_dot (the default) sees an acceleration error of -b and asks for a rotation."""
    cmd, xdot = hover_equilibrium("integral", b)
    assert np.allclose(xdot, 0.0, atol=1e-12)                  # it is an equilibrium
    assert np.allclose(cmd.w_d, 0.0, atol=1e-12) and np.allclose(cmd.w_d_dot, 0.0, atol=1e-12)
    cmd0, xdot0 = hover_equilibrium("zero", b)
    assert np.allclose(xdot0, 0.0, atol=1e-12)
    assert np.linalg.norm(cmd0.w_d) > 1e-3
    # the thrust and the attitude do not depend on the option (only the derivatives (39) do)
    assert cmd0.T == cmd.T and cmd0.q_d == cmd.q_d


def test_without_a_bias_the_estimate_changes_nothing():
    """eta = 0: s(k_eta eta) = 0, so both options give the same command, bit for bit."""
    rng = np.random.default_rng(4)
    for _ in range(20):
        q = rng.normal(size=4)
        args = (tuple(rng.normal(size=3)), tuple(rng.normal(size=3)), tuple(q / np.linalg.norm(q)),
                tuple(rng.normal(size=3) * 0.3), Z, tuple(rng.normal(size=3) * 0.2), tuple(rng.normal(size=3)),
                Z, Z, 0.3, 0.1, 0.0)
        assert (SaturatedPositionController(bias_estimate="zero").compute(*args)
                == SaturatedPositionController(bias_estimate="integral").compute(*args))


def test_a_fixed_lemniscate_yaw_holds_psi0_and_leaves_the_path_alone():
    ramp = ReferenceGenerator(filtered=False, psi0=0.4)
    fixed = ReferenceGenerator(filtered=False, psi0=0.4, lemniscate_yaw="fixed")
    for t in np.linspace(12.0, 54.0, 50):
        a, b = ramp.raw(t), fixed.raw(t)
        assert a[:15] == b[:15]                                  # p_d and four derivatives
        assert b[15:] == (0.4, 0.0, 0.0)
        assert a[15] == pytest.approx(LEMNISCATE_RATE * (t - 12.0), abs=1e-12) and a[16] == LEMNISCATE_RATE


def test_an_unknown_lemniscate_yaw_is_refused():
    from quadfmu.plant.validation import ParameterError
    with pytest.raises(ParameterError) as e:
        ReferenceGenerator(lemniscate_yaw="heading")
    assert e.value.name == "lemniscate_yaw"
