"""The rotor model: mixer, exact motor lag, limits and PWM quantisation (plant/rotors.py)."""
import math

import numpy as np
import pytest

from quadfmu.plant.rotors import DEFAULTS, IDEAL, RotorSet, invert4, mixer, rotor_layout
from quadfmu.plant.validation import ParameterError

E3 = np.array([0.0, 0.0, 1.0])


def mixer_from_physics(config, arm, kappa):
    """Independent construction: column i is the wrench (T, tau) of rotor i at unit thrust,
    T = f, tau = r_i x (-f e3) - s_i kappa f e3 (numpy cross product)."""
    pos, spin = rotor_layout(config, arm)
    cols = []
    for (x, y), s in zip(pos, spin):
        tau = np.cross(np.array([x, y, 0.0]), -E3) - s * kappa * E3
        cols.append([1.0, *tau])
    return np.array(cols).T


@pytest.mark.parametrize("config", ["x", "plus"])
def test_mixer_is_the_wrench_of_the_rotors_and_its_inverse_is_exact(config):
    M = np.array(mixer(config, 0.18, 0.013))
    assert np.allclose(M, mixer_from_physics(config, 0.18, 0.013), rtol=0, atol=1e-15)
    Minv = np.array(invert4(M))
    assert np.allclose(M @ Minv, np.eye(4), rtol=0, atol=1e-12)
    assert np.allclose(Minv @ M, np.eye(4), rtol=0, atol=1e-12)
    assert np.allclose(Minv, np.linalg.inv(M), rtol=0, atol=1e-12 * np.abs(Minv).max())


def test_sign_conventions_against_the_body_frame():
    """NED body frame: more thrust on the right rotors rolls the right side up (tau_x < 0),
    on the front rotors pitches the nose up (tau_y > 0); the clockwise rotors (1, 3, seen
    from above) turn the body anticlockwise (tau_z < 0)."""
    r = RotorSet(config="x", **IDEAL)
    right, front, cw = (0.0, 1.0, 1.0, 0.0), (1.0, 1.0, 0.0, 0.0), (1.0, 0.0, 1.0, 0.0)
    assert r.mix(right)[1][0] < 0 and r.mix(front)[1][1] > 0 and r.mix(cw)[1][2] < 0
    p = RotorSet(config="plus", **IDEAL)
    assert p.mix((0.0, 1.0, 0.0, 0.0))[1][0] < 0 and p.mix((1.0, 0.0, 0.0, 0.0))[1][1] > 0
    assert p.mix((1.0, 0.0, 1.0, 0.0))[1][2] < 0


def admissible_commands(r, n, rng, f_hi=1.6):
    """Random commands whose rotor thrusts all lie in [0, f_hi]: (T, tau) = M f."""
    return [r.mix(tuple(rng.uniform(0.0, f_hi, 4))) for _ in range(n)]


@pytest.mark.parametrize("config", ["x", "plus"])
def test_zero_lag_no_quantisation_wide_limits_is_the_identity(config):
    rng = np.random.default_rng(1)
    for kw in (IDEAL, dict(IDEAL, f_max=100.0)):
        r = RotorSet(config=config, **kw)
        for T, tau in admissible_commands(r, 2000, rng):
            T_out, tau_out, f = r.step(0.01, T, tau)
            assert abs(T_out - T) <= 1e-12 * max(1.0, abs(T))
            assert max(abs(a - b) for a, b in zip(tau_out, tau)) <= 1e-12
        assert r.clipped == 0


def test_first_order_lag_is_exact_whatever_the_step():
    """t_m f' = c - f from f(0): f(t) = c + (f(0) - c) e^(-t/t_m) at every step end, for any
    step size (an exact discretisation, unlike Euler); the output over a step is the mean of
    that response over the step (compared with a fine Simpson quadrature)."""
    t_m = 0.05
    c = (1.2, 0.4, 0.9, 0.0)
    f0 = (0.1, 1.5, 0.9, 0.7)
    T, tau = RotorSet(**IDEAL).mix(c)
    for h in (0.01, 0.003, 0.25):
        r = RotorSet(t_motor=t_m, pwm_levels=0, f_max=0.0, f0=f0)
        t = 0.0
        for _ in range(40):
            _, _, f_mean = r.step(h, T, tau)
            s = np.linspace(t, t + h, 2001)
            for i in range(4):
                resp = c[i] + (f0[i] - c[i]) * np.exp(-s / t_m)
                w = np.ones_like(s); w[1:-1:2] = 4; w[2:-1:2] = 2
                mean = (w @ resp) * (s[1] - s[0]) / 3 / h
                assert f_mean[i] == pytest.approx(mean, abs=1e-9)
            t += h
            exact = [ci + (fi - ci) * math.exp(-t / t_m) for ci, fi in zip(c, f0)]
            assert max(abs(a - b) for a, b in zip(r.f, exact)) < 1e-12
    # the same time reached in 1 or in 10 steps: the same state to rounding
    a = RotorSet(t_motor=t_m, pwm_levels=0, f_max=0.0, f0=f0)
    b = RotorSet(t_motor=t_m, pwm_levels=0, f_max=0.0, f0=f0)
    a.step(0.1, T, tau)
    for _ in range(10):
        b.step(0.01, T, tau)
    assert max(abs(x - y) for x, y in zip(a.f, b.f)) < 1e-14


def test_a_constant_command_is_reached_in_steady_state():
    r = RotorSet(pwm_levels=0)
    T, tau = 5.0, (2e-3, -1e-3, 5e-4)
    for _ in range(300):                       # 3 s = 60 time constants
        out = r.step(0.01, T, tau)
    assert out[0] == pytest.approx(T, abs=1e-12)
    assert np.allclose(out[1], tau, rtol=0, atol=1e-12)


@pytest.mark.parametrize("law", ["linear", "quadratic"])
def test_quantisation_error_bound_and_levels(law):
    """Commands land on the N levels between the limits; linear: |f_q - f| <= span/(2(N-1));
    quadratic (levels d^2, d = k/(N-1)): the duty cycle is within 1/(2(N-1)) of sqrt of the
    normalised thrust, so |f_q - f| <= span |d_q^2 - d^2|."""
    N, lo, hi = 64, 0.05, 1.6
    span = hi - lo
    r = RotorSet(t_motor=0.0, pwm_levels=N, pwm_law=law, f_min=lo, f_max=hi)
    rng = np.random.default_rng(3)
    worst = 0.0
    for f in rng.uniform(lo, hi, 20000):
        fq = r.quantise(float(f))
        u, uq = (f - lo) / span, (fq - lo) / span
        if law == "linear":
            k = uq * (N - 1)
            assert abs(k - round(k)) < 1e-9
            bound = span / (2 * (N - 1))
        else:
            d, dq = math.sqrt(u), math.sqrt(uq)
            assert abs(dq * (N - 1) - round(dq * (N - 1))) < 1e-9
            assert abs(dq - d) <= 0.5 / (N - 1) + 1e-12
            bound = span * abs(dq - d) * (dq + d)
        assert abs(fq - f) <= bound + 1e-12
        assert lo <= fq <= hi
        worst = max(worst, abs(fq - f) / span)
    assert worst > 0.25 / (N - 1) ** (2 if law == "quadratic" else 1)   # it does quantise


def test_limits_clip_each_rotor_and_count():
    lo, hi = 0.1, 1.0
    r = RotorSet(t_motor=0.0, pwm_levels=0, f_min=lo, f_max=hi)
    rng = np.random.default_rng(4)
    n_clip = 0
    for _ in range(500):
        f = tuple(rng.uniform(-0.5, 1.5, 4))
        T, tau = r.mix(f)
        _, _, f_out = r.step(0.01, T, tau)
        expected = tuple(min(hi, max(lo, x)) for x in f)
        assert np.allclose(f_out, expected, rtol=0, atol=1e-12)
        n_clip += any(not lo <= x <= hi for x in f)
    assert 0 < n_clip == r.clipped


def test_compute_does_not_change_the_state_and_state_round_trip_is_bit_identical():
    rng = np.random.default_rng(5)
    a = RotorSet()
    cmds = admissible_commands(a, 400, rng, f_hi=2.0)      # some beyond f_max: clipped
    for T, tau in cmds[:150]:
        a.step(0.01, T, tau)
    before = a.state()
    out1 = a.compute(*cmds[150])
    out2 = a.compute(*cmds[150])
    assert out1 == out2
    snap = a.state()
    assert snap[:5] == before[:5]
    b = RotorSet()
    b.set_state(snap)
    assert b.state() == snap
    a.advance()
    b.advance()
    for T, tau in cmds[151:]:
        assert a.step(0.01, T, tau) == b.step(0.01, T, tau)
    assert a.state() == b.state() and a.clipped > 0
    a.reset()
    assert a.state() == RotorSet().state()


def test_defaults_follow_the_paper_thrust_limit():
    assert DEFAULTS["f_max"] * 4 == 6.5
    r = RotorSet()
    assert (r.config, r.pwm_levels) == ("x", 512)


@pytest.mark.parametrize("kwargs,name", [
    (dict(config="hex"), "config"), (dict(arm=0.0), "arm"), (dict(arm=float("nan")), "arm"),
    (dict(kappa=-0.01), "kappa"), (dict(t_motor=-0.01), "t_motor"),
    (dict(t_motor=float("inf")), "t_motor"), (dict(f_min=-0.1), "f_min"),
    (dict(f_max=-1.0), "f_max"), (dict(f_min=1.0, f_max=0.5), "f_max"),
    (dict(pwm_levels=1), "pwm_levels"), (dict(pwm_levels=2.5), "pwm_levels"),
    (dict(pwm_levels=-4), "pwm_levels"), (dict(pwm_levels=16, f_max=0.0), "pwm_levels"),
    (dict(pwm_law="cubic"), "pwm_law"), (dict(h=0.0), "h"),
    (dict(f0=(0.0, 0.0, 0.0)), "f0"), (dict(f0=(0.0, 0.0, 0.0, 5.0)), "f0"),
])
def test_parameter_errors_name_the_parameter(kwargs, name):
    with pytest.raises(ParameterError) as info:
        RotorSet(**kwargs)
    assert info.value.name == name
    assert f"'{name}'" in str(info.value)


def test_nan_command_is_refused():
    with pytest.raises(ValueError):
        RotorSet().compute(float("nan"), (0.0, 0.0, 0.0))


def test_the_new_models_import_without_numpy_or_scipy():
    """They run inside FMUs whose runtime is standard-library only."""
    import subprocess
    import sys
    code = ("import sys; sys.modules['numpy'] = None; sys.modules['scipy'] = None\n"
            "import quadfmu.plant.rotors, quadfmu.plant.sensors, quadfmu.plant.wind, "
            "quadfmu.plant.dynamics\n"
            "r = quadfmu.plant.rotors.RotorSet(); r.step(0.01, 5.0, (0.0, 0.0, 0.0))\n"
            "s = quadfmu.plant.sensors.QuadSensors()\n"
            "s.step(0.01, (0, 0, 0), (0, 0, 0), (0, 0, 0, 1), (0, 0, 0))\n"
            "quadfmu.plant.wind.Wind(sigma_gust=(1, 1, 1), airspeed=1.0).step(0.01)\n")
    subprocess.run([sys.executable, "-c", code], check=True)
