"""The cascade computed one step ahead (quadfmu.controllers.cascade) against the paper's loop.

The paper's sampled loop evaluates the position law and then the attitude law on the state at
t_k and holds the command over [t_k, t_(k+1)). A host that exchanges values at communication
points gives the unit only the state at t_k in the step that ends at t_(k+1); the unit then
predicts the state at t_(k+1). With an exact nominal model (the plant's own equations and
integrator) and a reference that its Taylor preview reproduces, the two loops must be the same
flight, bit for bit. These tests fly both in plain Python, with no FMI.
"""
from __future__ import annotations

import math
import random

import numpy as np
import pytest

from quadfmu.controllers.attitude import BacksteppingAttitudeController
from quadfmu.controllers.cascade import MAX_HORIZON, PredictiveCascade, preview
from quadfmu.controllers.position import MODE_ACTIVE, SaturatedPositionController
from quadfmu.controllers.reference import ReferenceGenerator
from quadfmu.plant.dynamics import QuadrotorPlant
from quadfmu.plant.validation import ParameterError

H = 0.01


def _random_start(rng):
    """A hover start away from the target: position, a small attitude and rates."""
    ax = [rng.uniform(-1, 1) for _ in range(3)]
    n = math.sqrt(sum(a * a for a in ax))
    ang = rng.uniform(0, 0.3)
    q0 = tuple(a / n * math.sin(ang / 2) for a in ax) + (math.cos(ang / 2),)
    return dict(p0=tuple(rng.uniform(-1.5, 1.5) for _ in range(3)), q0=q0,
                w0=tuple(rng.uniform(-0.3, 0.3) for _ in range(3)), v0=tuple(rng.uniform(-0.5, 0.5) for _ in range(3)))


def _reference(rng):
    return ReferenceGenerator(kind="hover", p0=tuple(rng.uniform(-1, 1) for _ in range(3)),
                              psi0=rng.uniform(-3, 3))


def _laws(use_integral=True):
    return SaturatedPositionController(use_integral=use_integral), BacksteppingAttitudeController()


def fly_paper(n, start, ref, bias=(0.0, 0.0, 0.0), use_integral=True):
    """The paper's loop: both laws on the state at t_k, the command held over [t_k, t_(k+1))."""
    plant = QuadrotorPlant(ground=False, **start)
    pos, att = _laws(use_integral)
    ref.reset(0.0)
    path = []
    for k in range(n):
        r = ref.output()
        cmd = pos.compute(plant.p, plant.v, plant.q, plant.w, r[0:3], r[3:6], r[6:9], r[9:12], r[12:15],
                          r[15], r[16], r[17], MODE_ACTIVE)
        tau = att.compute(plant.q, plant.w, cmd.q_d, cmd.w_d, cmd.w_d_dot, cmd.K_delta, cmd.K_delta_dot,
                          r[6:9], r[9:12]).tau
        path.append((plant.p, cmd.T, tau))
        pos.advance(H)
        att.advance(H)
        plant.step(H, cmd.T, tau, bias)
        ref.step(k * H, H)
    return path


def fly_ahead(n, start, ref, horizon=1, delay=0, bias=(0.0, 0.0, 0.0), use_integral=True, fresh=False,
              predict_bias="observer"):
    """The cascade in a host that exchanges at communication points: in the step [t_k, t_(k+1))
    it is given the outputs at t_k (the measured state ``delay`` samples older) and returns the
    command for t_(k+1), which the plant applies from there. ``fresh``: a sequential host that
    steps the plant and the reference first and hands the unit their values at t_(k+1)."""
    plant = QuadrotorPlant(ground=False, **start)
    pos, att = _laws(use_integral)
    c = PredictiveCascade(pos, att, QuadrotorPlant(ground=False), horizon=horizon,
                          preview=0 if fresh else 1, predict_bias=predict_bias)
    ref.reset(0.0)
    r = ref.output()
    cmd = c.initial(plant.p, plant.v, plant.q, plant.w, r[0:3], r[3:6], r[6:9], r[9:12], r[12:15],
                    r[15], r[16], r[17])
    states = [(plant.p, plant.v, plant.q, plant.w)] * (delay + 1)
    path = []
    for k in range(n):
        path.append((plant.p, cmd.T, cmd.tau))
        applied = cmd
        if fresh:
            plant.step(H, applied.T, applied.tau, bias)
            ref.step(k * H, H)
            r = ref.output()
            cmd = c.step(H, plant.p, plant.v, plant.q, plant.w, r[0:3], r[3:6], r[6:9], r[9:12], r[12:15],
                         r[15], r[16], r[17])
            continue
        r = ref.output()
        p, v, q, w = states[0]                       # the measurement, ``delay`` samples late
        cmd = c.step(H, p, v, q, w, r[0:3], r[3:6], r[6:9], r[9:12], r[12:15], r[15], r[16], r[17])
        plant.step(H, applied.T, applied.tau, bias)
        ref.step(k * H, H)
        states = states[1:] + [(plant.p, plant.v, plant.q, plant.w)]
    return path


@pytest.mark.parametrize("seed", range(6))
def test_computing_ahead_is_the_papers_loop_bit_for_bit(seed):
    """Exchange at communication points, exact nominal model, a constant reference (which the
    Taylor preview gives exactly): every position, thrust and torque of the paper's loop."""
    rng = random.Random(seed)
    start, ref_seed = _random_start(rng), rng.random()
    paper = fly_paper(300, start, _reference(random.Random(ref_seed)))
    ahead = fly_ahead(300, start, _reference(random.Random(ref_seed)))
    assert ahead == paper


@pytest.mark.parametrize("delay", [1, 2, 3])
def test_a_longer_horizon_replays_the_commands_over_a_late_measurement(delay):
    """Measurements ``delay`` samples late and horizon = 1 + delay: the unit replays the
    commands of those steps from its memory, so that once it has seen ``delay`` measurements
    its prediction is the plant's state where the command applies, bit for bit: the law's
    e_p at t_(k+1) is p(t_(k+1)) - p_d exactly, and the vehicle approaches the target."""
    rng = random.Random(40 + delay)
    start = _random_start(rng)
    target = (0.2, -0.3, -1.0)
    plant = QuadrotorPlant(ground=False, **start)
    c = PredictiveCascade(*_laws(), QuadrotorPlant(ground=False), horizon=1 + delay, preview=1,
                          predict_bias="zero")
    ref = (target, (0.0,) * 3, (0.0,) * 3, (0.0,) * 3, (0.0,) * 3, 0.3, 0.0, 0.0)
    cmd = c.initial(plant.p, plant.v, plant.q, plant.w, *ref)
    late = [(plant.p, plant.v, plant.q, plant.w)] * (delay + 1)
    checked = 0
    for k in range(600):
        nxt = c.step(H, *late[0], *ref)
        plant.step(H, cmd.T, cmd.tau)
        late = late[1:] + [(plant.p, plant.v, plant.q, plant.w)]
        cmd = nxt                        # the command for t_(k+1); the plant is there now
        if k >= delay:                   # the measurement and the replayed commands are genuine
            assert cmd.e_p == tuple(a - b for a, b in zip(plant.p, target)), k
            checked += 1
    assert checked > 500
    assert math.dist(plant.p, target) < 0.05 * math.dist(start["p0"], target)


def test_horizon_zero_in_a_host_that_gives_the_state_at_the_next_point():
    """A sequential host that steps the plant and the reference before the unit gives it their
    values at t_(k+1): with horizon = preview = 0 the flight is the paper's loop."""
    rng = random.Random(7)
    start, ref_seed = _random_start(rng), rng.random()
    paper = fly_paper(300, start, _reference(random.Random(ref_seed)))
    ahead = fly_ahead(300, start, _reference(random.Random(ref_seed)), horizon=0, fresh=True)
    assert ahead == paper


def test_a_constant_bias_is_rejected_when_the_prediction_estimates_it():
    """Remark 2: a constant bias below eps2 k_min is rejected by the paper's loop. The nominal
    prediction (b = 0) mispredicts by b h^2/2 and b h every step and the loop settles away from
    p_d; with the bias its prediction errors show (the observer, the default) or the one the
    integral action cancels, s(k_eta eta, eps2 k_min), it settles on p_d as the paper's loop
    does, the observer's flight close to the paper's all along."""
    rng = random.Random(3)
    start = _random_start(rng)
    bias = (0.25, -0.2, 0.15)
    n = 6000
    final = {}
    paths = {}
    for name, kw in (("paper", None), ("zero", "zero"), ("integral", "integral"), ("observer", "observer")):
        ref = ReferenceGenerator(kind="hover", p0=(0.0, 0.0, -1.0))
        path = fly_paper(n, start, ref, bias) if kw is None else fly_ahead(n, start, ref, bias=bias,
                                                                            predict_bias=kw)
        final[name] = math.dist(path[-1][0], (0.0, 0.0, -1.0))
        paths[name] = path
    assert final["paper"] < 1e-5
    assert final["integral"] < 1e-5 and final["observer"] < 1e-5
    assert final["zero"] > 1e-3
    apart = max(math.dist(a[0], b[0]) for a, b in zip(paths["observer"], paths["paper"]))
    assert apart < 1e-3, apart


def test_the_preview_is_the_taylor_series_exact_for_polynomials():
    rng = np.random.default_rng(5)
    for _ in range(50):
        c = rng.normal(size=(5, 3))                      # p_d(t) = sum_i c_i t^i, degree 4
        y = rng.normal(size=3)                           # psi_d(t), degree 2
        t, tau = rng.uniform(-2, 2), rng.uniform(0, 0.1)

        def jet(s):
            d = [sum(c[i] * s ** i for i in range(5)),
                 sum(i * c[i] * s ** (i - 1) for i in range(1, 5)),
                 sum(i * (i - 1) * c[i] * s ** (i - 2) for i in range(2, 5)),
                 sum(i * (i - 1) * (i - 2) * c[i] * s ** (i - 3) for i in range(3, 5)),
                 24 * c[4]]
            psi = (y[0] + y[1] * s + y[2] * s * s, y[1] + 2 * y[2] * s, 2 * y[2])
            return [tuple(map(float, x)) for x in d] + [float(x) for x in psi]

        got = preview(tau, *jet(t))
        want = jet(t + tau)
        for g, w in zip(got, want):
            assert np.allclose(g, w, rtol=1e-12, atol=1e-12)


def test_the_preview_error_of_a_smooth_reference_is_fifth_order():
    """For p_d = sin(t) the error of the 4-derivative preview over tau is ~ tau^5/120."""
    errs = []
    for tau in (0.04, 0.02, 0.01):
        d = [(math.sin(1.0),) * 3, (math.cos(1.0),) * 3, (-math.sin(1.0),) * 3, (-math.cos(1.0),) * 3,
             (math.sin(1.0),) * 3]
        p = preview(tau, *d, 0.0, 0.0, 0.0)[0][0]
        errs.append(abs(p - math.sin(1.0 + tau)))
    assert 28 < errs[0] / errs[1] < 36 and 28 < errs[1] / errs[2] < 36     # 2^5 = 32


def test_the_prediction_holds_a_vehicle_resting_on_the_models_ground():
    """On the ground with T < m g the plant holds the vehicle still: so does the prediction
    when the nominal model has the ground, and the laws then see the vehicle where it is."""
    pos, att = _laws()
    c = PredictiveCascade(pos, att, QuadrotorPlant(ground=True), horizon=1)
    z, q = (0.0, 0.0, 0.0), (0.0, 0.0, 0.0, 1.0)
    ref = ((0.0, 0.0, -0.8), z, z, z, z, 0.0, 0.0, 0.0)
    c.initial(z, z, q, z, *ref, 0, False)                 # idle: T = 0
    for _ in range(5):
        cmd = c.step(H, z, z, q, z, *ref, 0, False)
    assert cmd.e_p == (0.0, 0.0, 0.8)                     # the predicted state is the resting one
    free = PredictiveCascade(*_laws(), QuadrotorPlant(ground=False), horizon=1)
    free.initial(z, z, q, z, *ref, 0, False)
    assert free.step(H, z, z, q, z, *ref, 0, False).e_p[2] > 0.8     # free fall below the floor


def test_the_state_restores_the_flight_exactly():
    rng = random.Random(11)
    start = _random_start(rng)
    plant = QuadrotorPlant(ground=False, **start)
    c = PredictiveCascade(*_laws(), QuadrotorPlant(ground=False), horizon=1)
    r = ((0.3, -0.2, -1.0), (0.1, 0.0, 0.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), 0.2, 0.1, 0.0)
    cmd = c.initial(plant.p, plant.v, plant.q, plant.w, *r)

    def run(k, cmd):
        out = []
        for _ in range(k):
            nxt = c.step(H, plant.p, plant.v, plant.q, plant.w, *r)
            plant.step(H, cmd.T, cmd.tau)
            cmd = nxt
            out.append((cmd.T, cmd.tau, cmd.q_i, cmd.eta))
        return out, cmd

    _, cmd = run(40, cmd)
    saved, plant_saved = c.state(), plant.state()
    first, _ = run(30, cmd)
    c.set_state(saved)
    plant.set_state(plant_saved)
    again, _ = run(30, cmd)
    assert again == first


@pytest.mark.parametrize("name, value", [("horizon", -1), ("horizon", MAX_HORIZON + 1), ("horizon", 1.5),
                                         ("preview", -1), ("preview", MAX_HORIZON + 1),
                                         ("predict_bias", "measured"), ("bias_gain", 0.0),
                                         ("bias_gain", 1.5), ("bias_gain", float("nan"))])
def test_bad_horizons_are_refused_naming_the_parameter(name, value):
    with pytest.raises(ParameterError) as e:
        PredictiveCascade(*_laws(), QuadrotorPlant(ground=False), **{name: value})
    assert e.value.name == name
