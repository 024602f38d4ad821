"""The sensor model: motion capture, gyro and the velocity estimate (plant/sensors.py)."""
import math

import numpy as np
import pytest

from quadfmu.plant import kinematics as kin
from quadfmu.plant.sensors import DEFAULTS, IDEAL, QuadSensors
from quadfmu.plant.validation import ParameterError

H = 0.01
OFF = dict(IDEAL, velocity="estimate")          # no noise, no latency, estimated velocity


def tilted_q():
    return kin.qnormalize(kin.qmul(kin.q_axis_angle((0.0, 0.0, 1.0), 0.7),
                                   kin.qmul(kin.q_axis_angle((0.0, 1.0, 0.0), 0.4),
                                            kin.q_axis_angle((1.0, 0.0, 0.0), -0.3))))


def random_states(n, seed):
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(n):
        q = rng.normal(size=4)
        out.append((tuple(rng.normal(size=3)), tuple(rng.normal(size=3)),
                    tuple(q / np.linalg.norm(q)), tuple(rng.normal(size=3))))
    return out


def run(s, states):
    return [s.step(H, *x) for x in states]


def rotation_vector(q_true, q_meas):
    """The body-frame rotation vector r with q_meas = q_true (x) dq(r)."""
    x, y, z, w = kin.qmul(kin.qconj(q_true), q_meas)
    n = math.sqrt(x * x + y * y + z * z)
    if n == 0.0:
        return (0.0, 0.0, 0.0)
    angle = 2.0 * math.atan2(n, w)
    return (angle * x / n, angle * y / n, angle * z / n)


# ------------------------------------------------------------------- identity
def test_ideal_sensors_are_exactly_the_identity():
    states = random_states(500, 1)
    s = QuadSensors(**IDEAL, seed=7)
    for x, out in zip(states, run(s, states)):
        assert out == x
    assert s.dropped == 0


# ------------------------------------------------------------ determinism, RNG
def test_same_seed_same_run_and_state_round_trip_is_bit_identical():
    kw = dict(DEFAULTS, dropout=0.2, latency=3, gyro_latency=2, seed=11)
    states = random_states(300, 2)
    a = QuadSensors(**kw)
    ref = run(a, states)
    assert run(QuadSensors(**kw), states) == ref
    # snapshots at consecutive samples: 9 normal draws per sample, so random.gauss holds a
    # spare variate after every other sample; both parities must round-trip
    has_spare = []
    for k in (100, 101):
        b = QuadSensors(**kw)
        run(b, states[:k])
        b.compute(*states[k])                 # a computed, uncommitted sample is state too
        snap = b.state()
        has_spare.append(b._rng.getstate()[2] is not None)
        c = QuadSensors(**kw)
        c.set_state(snap)
        assert c.state() == snap
        b.advance(H)
        c.advance(H)
        assert run(c, states[k + 1:]) == ref[k + 1:] == run(b, states[k + 1:])
    assert sorted(has_spare) == [False, True]
    a.reset()
    assert a.state() == QuadSensors(**kw).state()


def noise_series(seed, n):
    s = QuadSensors(sigma_p=1.0, sigma_att=0.0, latency=0, sigma_w=0.0, gyro_bias=(0, 0, 0),
                    velocity="true", seed=seed)
    z = ((0.0, 0.0, 0.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0, 1.0), (0.0, 0.0, 0.0))
    return np.array([s.step(H, *z)[0] for _ in range(n)])


def test_different_seeds_give_uncorrelated_noise():
    n = 4000
    a, b, a2 = noise_series(1, n), noise_series(2, n), noise_series(1, n)
    assert np.array_equal(a, a2)
    assert not np.array_equal(a, b)
    bound = 4.0 / math.sqrt(n)                 # 4 standard errors of a correlation of 0
    for i in range(3):
        for j in range(3):
            assert abs(np.corrcoef(a[:, i], b[:, j])[0, 1]) < bound
            if i != j:                         # axes of one instance are independent too
                assert abs(np.corrcoef(a[:, i], a[:, j])[0, 1]) < bound
        assert abs(np.corrcoef(a[1:, i], a[:-1, i])[0, 1]) < bound     # white


# ----------------------------------------------------------------- statistics
def test_noise_statistics_follow_the_parameters():
    sp, sa, sw, bias = 2e-3, 5e-3, 1e-3, (0.01, -0.02, 0.005)
    n = 20000
    s = QuadSensors(sigma_p=sp, sigma_att=sa, latency=0, sigma_w=sw, gyro_bias=bias,
                    velocity="true", seed=3)
    p, q, w = (0.3, -0.2, -1.0), tilted_q(), (0.1, 0.2, -0.3)
    dp, dr, dw, norms = [], [], [], []
    for _ in range(n):
        pm, _, qm, wm = s.step(H, p, (0.0, 0.0, 0.0), q, w)
        dp.append(np.subtract(pm, p))
        dr.append(rotation_vector(q, qm))
        dw.append(np.subtract(wm, w))
        norms.append(abs(math.sqrt(sum(x * x for x in qm)) - 1.0))
    assert max(norms) < 1e-15                  # attitude stays a unit quaternion
    for data, sigma, mean in ((dp, sp, (0, 0, 0)), (dr, sa, (0, 0, 0)), (dw, sw, bias)):
        data = np.array(data)
        # mean within 5 standard errors sigma/sqrt(n); std within 5 of sigma/sqrt(2n)
        assert np.all(np.abs(data.mean(axis=0) - mean) < 5 * sigma / math.sqrt(n))
        assert np.all(np.abs(data.std(axis=0) - sigma) < 5 * sigma / math.sqrt(2 * n))


def test_latency_delivers_the_sample_taken_latency_samples_ago():
    states = random_states(60, 4)
    for L, G in ((1, 0), (4, 2), (0, 3)):
        s = QuadSensors(**dict(IDEAL, latency=L, gyro_latency=G))
        for k, (x, out) in enumerate(zip(states, run(s, states))):
            old, old_g = states[max(k - L, 0)], states[max(k - G, 0)]
            assert out[0] == old[0] and out[2] == old[2] and out[1] == old[1]
            assert out[3] == old_g[3]


def test_dropouts_hold_the_last_sample_at_the_given_rate():
    pr, n = 0.3, 10000
    states = random_states(n, 5)
    s = QuadSensors(**dict(IDEAL, dropout=pr), seed=9)
    outs = run(s, states)
    held = 0
    for k in range(1, n):
        if outs[k][0] != states[k][0]:
            held += 1
            assert outs[k][0] == outs[k - 1][0] and outs[k][2] == outs[k - 1][2]
        else:
            assert outs[k][2] == states[k][2]
        assert outs[k][3] == states[k][3]      # the gyro is not affected
    assert held == s.dropped
    assert abs(held / (n - 1) - pr) < 5 * math.sqrt(pr * (1 - pr) / n)


# ------------------------------------------------------------ velocity estimate
@pytest.mark.parametrize("latency", [0, 2])
def test_velocity_estimate_of_a_constant_velocity_is_the_exact_filter_response(latency):
    """p = p0 + V t (noise free): every difference is V, so the first-order filter gives
    vhat_k = (1 - a^(k - latency)) V after the first delivered sample, a = exp(-2 pi f_c h),
    and the output is R(q)^T vhat in the body frame."""
    fc = 7.0
    a = math.exp(-2 * math.pi * fc * H)
    V = np.array([0.8, -0.5, 0.3])
    q = tilted_q()
    R = np.array(kin.rotation(q))
    s = QuadSensors(**dict(OFF, latency=latency, v_cutoff=fc))
    for k in range(200):
        p = tuple(np.array([1.0, 2.0, -1.0]) + V * (k * H))
        v_m = s.step(H, p, (9.0, 9.0, 9.0), q, (0.0, 0.0, 0.0))[1]
        m = max(k - latency, 0)
        assert np.allclose(v_m, R.T @ V * (1 - a ** m), rtol=0, atol=1e-12)


def test_velocity_estimate_spans_dropouts():
    """A dropped sample is not new: the filter holds and the next difference spans the gap,
    so a constant velocity is still estimated as (1 - exp(-2 pi f_c (t_new - t_first))) V."""
    fc = 5.0
    V = np.array([0.4, 0.2, -0.1])
    s = QuadSensors(**dict(OFF, dropout=0.4, v_cutoff=fc), seed=2)
    t_new = 0.0
    last_p = None
    for k in range(300):
        p = tuple(V * (k * H))
        pm, v_m, _, _ = s.step(H, p, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0, 1.0), (0.0, 0.0, 0.0))
        if pm != last_p:
            t_new = k * H
        last_p = pm
        assert np.allclose(v_m, V * (1 - math.exp(-2 * math.pi * fc * t_new)), rtol=0, atol=1e-12)
    assert s.dropped > 50


def test_velocity_estimate_noise_of_a_vehicle_at_rest():
    """Position noise sigma through the filtered difference: vhat = (1 - a)/h sum a^i
    (n_(k-i) - n_(k-i-1)), whose standard deviation is (1 - a) sigma sqrt(2 / (1 + a)) / h."""
    sp, fc, n = 1e-3, 10.0, 20000
    a = math.exp(-2 * math.pi * fc * H)
    s = QuadSensors(**dict(OFF, sigma_p=sp, v_cutoff=fc), seed=4)
    z = ((0.0, 0.0, -1.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0, 1.0), (0.0, 0.0, 0.0))
    v = np.array([s.step(H, *z)[1] for _ in range(n)])[100:]
    expected = (1 - a) * sp * math.sqrt(2 / (1 + a)) / H
    assert np.all(np.abs(v.std(axis=0) / expected - 1) < 0.06)
    assert np.all(np.abs(v.mean(axis=0)) < 5 * expected / math.sqrt(n / 10))


def test_compute_does_not_change_the_state():
    """Computing any number of samples leaves nothing behind but the last one, which
    advance commits: the same state as computing only that one."""
    s = QuadSensors(**dict(DEFAULTS, dropout=0.1, latency=2))
    states = random_states(50, 6)
    run(s, states[:20])
    snap = s.state()
    assert s.compute(*states[20]) == s.compute(*states[20])
    s.compute(*states[21])
    s.compute(*states[22])
    t = QuadSensors(**dict(DEFAULTS, dropout=0.1, latency=2))
    t.set_state(snap)
    assert t.compute(*states[22]) == s.compute(*states[22])
    s.advance(H)
    t.advance(H)
    assert s.state() == t.state()


# ----------------------------------------------------------------- parameters
@pytest.mark.parametrize("kwargs,name", [
    (dict(sigma_p=-1e-3), "sigma_p"), (dict(sigma_att=float("nan")), "sigma_att"),
    (dict(sigma_w=-1.0), "sigma_w"), (dict(latency=-1), "latency"),
    (dict(latency=1.5), "latency"), (dict(gyro_latency=-2), "gyro_latency"),
    (dict(latency=500, run_samples=500), "latency"),
    (dict(gyro_latency=20, run_samples=10), "gyro_latency"), (dict(run_samples=-1), "run_samples"),
    (dict(dropout=1.0), "dropout"), (dict(dropout=-0.1), "dropout"),
    (dict(gyro_bias=(0.0, float("inf"), 0.0)), "gyro_bias"), (dict(velocity="kalman"), "velocity"),
    (dict(v_cutoff=-5.0), "v_cutoff"), (dict(seed=float("nan")), "seed"),
    (dict(seed=1.5), "seed"), (dict(seed=-3), "seed"), (dict(seed=True), "seed"),
    (dict(seed="7"), "seed"),
])
def test_parameter_errors_name_the_parameter(kwargs, name):
    with pytest.raises(ParameterError) as info:
        QuadSensors(**kwargs)
    assert info.value.name == name
    assert f"'{name}'" in str(info.value)


def test_an_integral_float_seed_is_the_integer_seed():
    states = random_states(20, 8)
    assert run(QuadSensors(seed=5.0), states) == run(QuadSensors(seed=5), states)
