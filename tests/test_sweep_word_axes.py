"""A sweep map over an axis of words (a frame, a mode: `plant.bias_frame = [body, inertial]`)
places the words at 0, 1, ... in sorted order and labels the ticks with them; numeric axes
are unchanged."""
import numpy as np

from quadfmu.orchestrator.sweep.summary import _coordinates


def test_word_values_become_sorted_positions_with_their_labels():
    rows = [{"f": "inertial"}, {"f": "body"}, {"f": "inertial"}, {"f": "true"}]
    x, ticks = _coordinates(rows, "f")
    assert ticks == ["body", "inertial", "true"]
    assert x.tolist() == [1.0, 0.0, 1.0, 2.0]


def test_numbers_stay_numbers():
    rows = [{"b": "0.25"}, {"b": 0.5}, {"b": "1e-3"}]
    x, ticks = _coordinates(rows, "b")
    assert ticks is None and np.array_equal(x, [0.25, 0.5, 1e-3])
