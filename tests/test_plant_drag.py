"""Linear body-frame drag of the plant (plant/dynamics.py, the ``drag`` option)."""
import importlib.util
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

from quadfmu.plant import kinematics as kin
from quadfmu.plant.dynamics import QuadrotorPlant
from quadfmu.plant.validation import ParameterError

M, G = 0.55, 9.81
J_FULL = ((2.2e-3, 1.5e-4, -8e-5), (1.5e-4, 2.9e-3, 1.2e-4), (-8e-5, 1.2e-4, 5.3e-3))
#: The main commit the drag option was merged onto: its plant is the reference for "drag = 0
#: changes nothing".
BASE = "944aa19"
REPO = Path(__file__).resolve().parents[1]


def base_plant_class(tmp_path):
    """QuadrotorPlant as it was at BASE, loaded from git next to today's modules."""
    if shutil.which("git") is None:
        pytest.skip("git is not available")
    try:
        src = subprocess.run(["git", "-C", str(REPO), "show", f"{BASE}:plant/dynamics.py"],
                             capture_output=True, text=True, check=True).stdout
    except subprocess.CalledProcessError:
        pytest.skip(f"commit {BASE} is not in this checkout")
    path = tmp_path / "dynamics_base.py"
    path.write_text(src)
    spec = importlib.util.spec_from_file_location("quadfmu.plant._dynamics_base", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod.QuadrotorPlant


def bits(values):
    return [float(x).hex() for x in values]


@pytest.mark.parametrize("ground", [False, True])
def test_zero_drag_is_bit_identical_to_the_plant_without_drag(tmp_path, ground):
    Base = base_plant_class(tmp_path)
    rng = np.random.default_rng(10 + ground)
    for trial in range(3):
        q0 = rng.normal(size=4)
        kw = dict(m=M, J=J_FULL, g=G, p0=(0.1, -0.2, -3.0 if not ground else 0.0),
                  v0=tuple(rng.normal(size=3)) if not ground else (0.0, 0.0, 0.0),
                  q0=tuple(q0 / np.linalg.norm(q0)) if not ground else (0.0, 0.0, 0.0, 1.0),
                  w0=tuple(rng.normal(size=3)) if not ground else (0.0, 0.0, 0.0),
                  ground=ground, substeps=4, T_max=8.0 * (trial % 2), tau_max=(0.0, 0.0, 0.0))
        new_default, new_zero, old = (QuadrotorPlant(**kw), QuadrotorPlant(**kw, drag=(0.0, 0.0, 0.0)),
                                      Base(**kw))
        for _ in range(300):
            T = float(rng.uniform(0.0, 2.0 * M * G))
            tau = tuple(rng.uniform(-0.01, 0.01, 3))
            b = tuple(rng.uniform(-0.5, 0.5, 3))
            for plant in (new_default, new_zero, old):
                plant.step(0.01, T, tau, b)
            assert bits(new_default.state()) == bits(old.state()) == bits(new_zero.state())
            d_old = old.derivative(old.p, old.v, old.q, old.w, T, tau, b)
            d_new = new_zero.derivative(old.p, old.v, old.q, old.w, T, tau, b)
            assert [bits(x) for x in d_new] == [bits(x) for x in d_old]


def test_drag_enters_the_derivative_as_minus_d_v_in_the_body_frame():
    rng = np.random.default_rng(3)
    d = (0.4, 0.25, 0.1)
    with_drag, without = QuadrotorPlant(J=J_FULL, ground=False, drag=d), \
        QuadrotorPlant(J=J_FULL, ground=False)
    for _ in range(200):
        q = rng.normal(size=4)
        x = ((0.0, 0.0, 0.0), tuple(rng.normal(size=3) * 3), tuple(q / np.linalg.norm(q)),
             tuple(rng.normal(size=3)))
        T, tau, b = float(rng.uniform(0, 10)), tuple(rng.normal(size=3) * 1e-2), (0.1, -0.2, 0.3)
        a = with_drag.derivative(*x, T, tau, b)
        c = without.derivative(*x, T, tau, b)
        assert a[0] == c[0] and a[2] == c[2] and a[3] == c[3]
        assert np.allclose(np.subtract(a[1], c[1]), -np.multiply(d, x[1]), rtol=0, atol=1e-14)


def test_a_coasting_velocity_decays_exponentially():
    """T = m g, level, no rotation: the body-frame velocity obeys v_dot = -D v exactly, so
    v(t) = v0 exp(-d t) per axis and, with R the constant yaw rotation,
    p(t) = p0 + R v0 (1 - exp(-d t)) / d. RK4 at h = 0.01 s: error ~ (d h)^5 t / h, far
    below the tolerance."""
    d = np.array([0.5, 0.3, 0.2])
    v0 = np.array([2.0, -1.0, 0.5])
    p0 = np.array([0.0, 0.0, -10.0])
    q = kin.q_yaw(0.7)
    R = np.array(kin.rotation(q))
    plant = QuadrotorPlant(ground=False, p0=tuple(p0), v0=tuple(v0), q0=q, drag=tuple(d))
    for k in range(1, 501):
        plant.step(0.01, M * G)
        if k % 50 == 0:
            t = 0.01 * k
            decay = np.exp(-d * t)
            assert np.allclose(plant.v, v0 * decay, rtol=0, atol=1e-11)
            assert np.allclose(plant.p, p0 + R @ (v0 * (1 - decay) / d), rtol=0, atol=1e-11)
    assert plant.q == q and plant.w == (0.0, 0.0, 0.0)


def test_velocity_under_a_constant_bias_tends_to_b_over_d():
    """A constant inertial push b on a level, non-rotating vehicle with drag d:
    v(t) = (b / d) (1 - exp(-d t)) per axis, tending to the terminal velocity b / d."""
    d, b = np.array([0.5, 0.4, 0.3]), np.array([0.2, -0.1, 0.05])
    plant = QuadrotorPlant(ground=False, p0=(0.0, 0.0, -50.0), drag=tuple(d))
    for k in range(1, 501):
        plant.step(0.01, M * G, (0.0, 0.0, 0.0), tuple(b))
        if k % 100 == 0:
            assert np.allclose(plant.v, b / d * (1 - np.exp(-d * 0.01 * k)), rtol=0, atol=1e-11)


@pytest.mark.parametrize("drag", [(-0.1, 0.0, 0.0), (0.0, float("nan"), 0.0), (0.1, 0.1)])
def test_invalid_drag_is_refused_naming_the_parameter(drag):
    with pytest.raises(ParameterError) as info:
        QuadrotorPlant(drag=drag)
    assert info.value.name == "drag"
