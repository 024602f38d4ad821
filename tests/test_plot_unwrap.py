"""Time plots of angles (``unwrap = true``): a wrapped angle is drawn without its 2 pi
jumps, on the branch of the unwrapped angle it is compared with."""
import numpy as np
import pytest

from quadfmu.orchestrator import ScenarioError, parse_scenario
from quadfmu.orchestrator.outputs import unwrap_on_branch


def wrap(x):
    return np.pi - np.remainder(np.pi - x, 2.0 * np.pi)


@pytest.mark.parametrize("seed", range(5))
def test_a_wrapped_angle_is_drawn_on_the_branch_of_its_overlay(seed):
    """For any continuous angle theta whose samples change by less than pi, and an overlay
    within pi of it at the first sample, the drawn curve is theta itself (to rounding),
    whichever multiple of 2 pi the overlay sits on."""
    rng = np.random.default_rng(seed)
    theta = np.cumsum(rng.uniform(-3.0, 3.0, 2000)) + rng.uniform(-20, 20)
    k = rng.integers(-5, 6)
    overlay = theta + rng.uniform(-3.0, 3.0, theta.size)       # psi_d, on any branch
    drawn = unwrap_on_branch(wrap(theta), overlay)
    assert np.max(np.abs(drawn - theta)) < 1e-9
    assert np.max(np.abs(unwrap_on_branch(wrap(theta + 2 * np.pi * k), overlay) - theta)) < 1e-9
    # without an overlay the curve is continuous and starts on the principal branch
    alone = unwrap_on_branch(wrap(theta))
    assert np.max(np.abs(np.diff(alone))) < np.pi
    assert np.max(np.abs(alone - theta - (alone[0] - theta[0]))) < 1e-9


def test_a_full_turn_away_from_the_overlay_is_still_shown():
    """A vehicle that turns the long way (359 deg) while its reference stays put: the drawn
    yaw ends 2 pi away from the overlay, it is not folded back onto it."""
    t = np.linspace(0.0, 1.0, 101)
    theta = 0.01 - (2 * np.pi - 0.02) * t                      # from +0.01 rad, the long way
    drawn = unwrap_on_branch(wrap(theta), np.zeros_like(t))
    assert drawn[-1] == pytest.approx(theta[-1])
    assert abs(drawn[-1]) > 6.0


def test_nan_samples_are_left_out_of_the_unwrapping():
    y = wrap(np.linspace(0.0, 10.0, 200))
    y[50:60] = np.nan
    drawn = unwrap_on_branch(y)
    assert np.isnan(drawn[50:60]).all()
    ok = np.isfinite(drawn)
    assert np.allclose(drawn[ok], np.linspace(0.0, 10.0, 200)[ok])


def _scenario(plot):
    return {"scenario": {"step_size": 0.1, "stop_time": 1.0},
            "fmus": {"a": {"fmu": "A"}}, "plots": [plot]}


def test_unwrap_is_a_time_plot_option():
    sc = parse_scenario(_scenario({"file": "y.png", "signals": ["a.y"], "overlay": ["a.r"],
                                   "unwrap": True}))
    assert sc.plots[0].unwrap
    with pytest.raises(ScenarioError, match=r"plots\[0\]\.unwrap: only used by kind = \"time\""):
        parse_scenario(_scenario({"file": "y.png", "kind": "xy", "signals": ["a.x", "a.y"],
                                  "unwrap": True}))
    with pytest.raises(ScenarioError, match=r"plots\[0\]\.unwrap: expected true or false"):
        parse_scenario(_scenario({"file": "y.png", "signals": ["a.y"], "unwrap": "yes"}))
