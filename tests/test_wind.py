"""The disturbance model: constant and step biases, Dryden gusts (plant/wind.py)."""
import math

import numpy as np
import pytest

from quadfmu.plant.validation import ParameterError
from quadfmu.plant.wind import FT, KNOT, Wind, low_altitude_dryden, parse_steps


def test_default_is_no_disturbance():
    w = Wind()
    for _ in range(100):
        assert w.step(0.01) == (0.0, 0.0, 0.0)
    assert w.u == (0.0, 0.0, 0.0)


def test_constant_and_steps_on_the_sample_grid():
    b0 = (0.1, -0.2, 0.3)
    times = [4.5, 6.0, 7.25]
    values = [(0.65, 0.0, -0.65), (0.0, 0.5, 0.0), (-0.3, 0.0, 0.1)]
    w = Wind(b0=b0, step_times=times, step_values=values, k_drag=(0.0, 0.0, 0.0))
    assert w.b == b0
    for k in range(1, 1000):
        b = w.step(0.01)
        t = k / 100                            # the exact sample time
        i = sum(t >= ti for ti in times)
        assert b == (b0 if i == 0 else values[i - 1]), t
    assert parse_steps("4.5 0.65 0 -0.65; 6, 0, 0.5, 0") == ([4.5, 6.0],
                                                            [(0.65, 0.0, -0.65), (0.0, 0.5, 0.0)])


def test_mean_wind_through_the_drag_coefficient():
    w = Wind(u_mean=(2.0, -1.0, 0.5), k_drag=(0.3, 0.2, 0.1), b0=(0.0, 0.0, 0.05))
    for _ in range(10):
        b = w.step(0.01)
    assert b == pytest.approx((0.6, -0.2, 0.1), abs=1e-15) and w.u == (2.0, -1.0, 0.5)


def gust_series(n, h, sigma, L, V, seed):
    w = Wind(sigma_gust=sigma, L_gust=L, airspeed=V, k_drag=(1.0, 1.0, 1.0), seed=seed)
    out = [w.u]
    for _ in range(n - 1):
        w.step(h)
        out.append(w.u)
    return np.array(out)


def test_dryden_gusts_have_the_variance_and_correlation_of_the_theory():
    """First-order Dryden form: a stationary Gauss-Markov process with variance sigma^2 and
    autocorrelation exp(-V tau / L). Sampled at h, lag-k correlation a^k with a =
    exp(-V h / L); the correlation time (integral of the autocorrelation) is L / V.
    Bounds: the sample variance of an AR(1) with n samples has a relative standard error
    of about sqrt(2 (1 + a^2) / (n (1 - a^2))); allow 5 of them."""
    n, h, V = 60000, 0.05, 2.0
    sigma, L = (0.8, 0.5, 0.3), (0.2, 0.4, 0.1)
    u = gust_series(n, h, sigma, L, V, seed=1)
    for i in range(3):
        a = math.exp(-V * h / L[i])
        x = u[:, i]
        rel_se = math.sqrt(2 * (1 + a * a) / (n * (1 - a * a)))
        assert abs(x.var() / sigma[i] ** 2 - 1) < 5 * rel_se
        assert abs(x.mean()) < 5 * sigma[i] * math.sqrt((1 + a) / ((1 - a) * n))
        for k in (1, 2, 5):
            r = np.corrcoef(x[k:], x[:-k])[0, 1]
            # Bartlett's variance of the lag-k sample autocorrelation of an AR(1)
            var_r = ((1 + a * a) * (1 - a ** (2 * k)) / (1 - a * a) - 2 * k * a ** (2 * k)) / n
            assert abs(r - a ** k) < 5 * math.sqrt(var_r)
        # correlation time: the trapezoid sum h (1/2 + sum_k r_k) of the sampled
        # autocorrelation, whose exact value (h/2) coth(x/2) = (L/V) (1 + x^2/12 + ...),
        # x = V h / L, is L / V to within x^2 / 10
        rs = [np.corrcoef(x[k:], x[:-k])[0, 1] for k in range(1, int(8 * L[i] / (V * h)) + 1)]
        assert h * (0.5 + sum(rs)) == pytest.approx(h * (0.5 + a / (1 - a)), rel=0.1)
        assert h * (0.5 + a / (1 - a)) == pytest.approx(L[i] / V, rel=(V * h / L[i]) ** 2 / 10)


def test_gust_transition_is_exact_for_any_step():
    """One step is the exact transition of the Gauss-Markov process: u_(k+1) - a u_k with
    a = exp(-V h / L) is independent of u_k and has the variance sigma^2 (1 - a^2), even for
    a step as long as the correlation time (where Euler's factor 1 - V h / L would be 0)."""
    V, L, h, sigma, n = 1.0, 0.5, 0.5, 0.7, 2000
    a = math.exp(-V * h / L)
    starts, innovations = [], []
    for seed in range(n):
        w = Wind(sigma_gust=(sigma, 0.0, 0.0), L_gust=(L, 1.0, 1.0), airspeed=V, seed=seed)
        u0 = w.gust[0]
        w.step(h)
        starts.append(u0)
        innovations.append(w.gust[0] - a * u0)
    assert abs(np.corrcoef(starts, innovations)[0, 1]) < 4 / math.sqrt(n)
    assert np.std(starts) == pytest.approx(sigma, rel=5 / math.sqrt(2 * n))
    assert np.std(innovations) == pytest.approx(sigma * math.sqrt(1 - a * a), rel=5 / math.sqrt(2 * n))


def test_airspeed_input_sets_the_correlation_time_and_zero_freezes_the_field():
    w = Wind(sigma_gust=(0.5, 0.5, 0.5), L_gust=(1.0, 1.0, 1.0), airspeed=1.0, seed=3)
    g = w.gust
    for _ in range(10):
        w.step(0.01, V=0.0)
    assert w.gust == g                         # frozen turbulence, vehicle at rest in air
    w.step(0.01, V=5.0)
    assert w.gust != g


def test_seed_determinism_and_state_round_trip():
    kw = dict(sigma_gust=(0.5, 0.4, 0.2), L_gust=(3.0, 3.0, 1.0), u_mean=(1.0, 0.0, 0.0),
              step_times=[1.0], step_values=[(0.1, 0.0, 0.0)], seed=12)
    a = Wind(**kw)
    ref = [a.step(0.01) for _ in range(300)]
    b = Wind(**kw)
    assert [b.step(0.01) for _ in range(300)] == ref
    assert [Wind(**dict(kw, seed=13)).step(0.01) for _ in range(3)] != ref[:3]
    for k in (100, 101):                       # 3 draws a step: both gauss parities
        c = Wind(**kw)
        for _ in range(k):
            c.step(0.01)
        snap = c.state()
        d = Wind(**kw)
        d.set_state(snap)
        assert d.state() == snap and d.b == c.b
        assert [d.step(0.01) for _ in range(300 - k)] == ref[k:]
    u1, u2 = gust_series(4000, 0.05, (1, 1, 1), (0.1, 0.1, 0.1), 2.0, 1), \
        gust_series(4000, 0.05, (1, 1, 1), (0.1, 0.1, 0.1), 2.0, 2)
    for i in range(3):                         # different seeds: uncorrelated gusts
        a_ = math.exp(-1.0)
        assert abs(np.corrcoef(u1[:, i], u2[:, i])[0, 1]) < 4 * math.sqrt((1 + a_ * a_) / ((1 - a_ * a_) * 4000))


def test_low_altitude_dryden_meets_the_medium_altitude_model_at_1000_ft():
    """MIL-F-8785C: at 1000 ft the low-altitude scales and intensities become isotropic,
    L_u = L_v = L_w = 1000 ft and sigma_u = sigma_v = sigma_w; below, L_w = h and the
    horizontal components are larger and longer."""
    (su, sv, sw), (Lu, Lv, Lw) = low_altitude_dryden(1000 * FT, 30 * KNOT)
    assert Lu == pytest.approx(1000 * FT, rel=1e-12) and Lw == pytest.approx(1000 * FT)
    assert su == pytest.approx(sw, rel=1e-12) and sw == pytest.approx(3 * KNOT)
    (su, sv, sw), (Lu, Lv, Lw) = low_altitude_dryden(50 * FT, 15 * KNOT)
    assert Lw == pytest.approx(50 * FT) and Lu > Lw and su > sw and (su, Lu) == (sv, Lv)
    assert low_altitude_dryden(0.5, 5.0) == low_altitude_dryden(10 * FT, 5.0)   # clamped


@pytest.mark.parametrize("kwargs,name", [
    (dict(b0=(0.0, float("nan"), 0.0)), "b0"), (dict(step_times=[2.0, 1.0],
                                                     step_values=[(0, 0, 0)] * 2), "step_times"),
    (dict(step_times=[1.0], step_values=[]), "step_values"),
    (dict(step_times=[1.0], step_values=[(0.0, 0.0)]), "step_values"),
    (dict(sigma_gust=(-0.1, 0.0, 0.0)), "sigma_gust"), (dict(L_gust=(1.0, 0.0, 1.0)), "L_gust"),
    (dict(airspeed=-1.0), "airspeed"), (dict(k_drag=(0.1, -0.1, 0.0)), "k_drag"),
    (dict(seed=float("nan")), "seed"), (dict(seed=0.5), "seed"),
    (dict(sigma_gust=(0.3, 0.3, 0.1)), "airspeed"),
])
def test_parameter_errors_name_the_parameter(kwargs, name):
    with pytest.raises(ParameterError) as info:
        Wind(**kwargs)
    assert info.value.name == name
    assert f"'{name}'" in str(info.value)
