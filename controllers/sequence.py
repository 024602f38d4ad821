"""The flight sequence: the timed switches of the controllers' discrete commands.

A flight of the paper (Section 5) is not one law from t = 0: the vehicle rests on the
ground with the motors idle, the attitude controller is armed and the vehicle takes off
open loop, and then the position controller takes over. Those switches are the
position controller's ``mode`` (0 idle, 1 take-off, 2 position control;
:data:`quadfmu.controllers.position.MODES`) and the attitude controller's ``enable``.
This model holds one timed sequence per command and gives, at each communication
point, the value the sequence has there.

Each command (a *channel*) is an initial value and up to :data:`SLOTS` switches
``(t_i, v_i)``, of which the first ``count`` are used. Times are in seconds and strictly
increase: t_1 < t_2 < ... < t_count.

Timing rule. The output at a communication point T is the value of the last switch
with ``t_i <= T + h * TOLERANCE`` (h the step that ends at T), or the initial value
when there is none. That is the event rule of quadfmu's master for ``[[events]]``: an
event at t_e applies at the first communication point t_k >= t_e - h/1000, before the
step that starts there, so it shows in the row of t_k. The tolerance of h/1000 makes
the rule immune to the rounding of T (a host's t + h may differ from k h in the last
bit, and libcosim's times are whole nanoseconds). At the start time t0 (no step yet)
the output is the value of the last switch with ``t_i <= t0``.

Lead. With ``lead = n`` the output at T is the value the sequence has at T + n h: what a
controller that computes its command one step ahead needs (quadfmu.controllers.cascade,
whose command for T + h is computed from its inputs at T: ``lead = 1``). The step h is
known from the first step on, so at t0 the output is still the value at t0.

The model has no state besides its parameters: the output is a function of the time
alone (a step after a restored FMU state gives what it gave the first time).
"""
from __future__ import annotations

import math
from bisect import bisect_right

from quadfmu.controllers.position import MODE_ACTIVE, MODES
from quadfmu.plant.validation import ParameterError, finite, integer

#: switches per channel (FMI 2.0 has no arrays: each is a Real time and a value parameter)
SLOTS = 8
#: the timing tolerance, as a fraction of the communication step (the master's event rule)
TOLERANCE = 1e-3

#: the default of a switch slot: time 0 s; a slot beyond ``count`` must keep it
SLOT_TIME = 0.0
#: the largest lead, in steps
MAX_LEAD = 8


class Channel:
    """One command's sequence: ``initial`` before the first switch, then ``values[i]``
    from ``times[i]`` on (validated: finite, strictly increasing times)."""

    def __init__(self, name: str, initial, count: int, times, values, check, default):
        self.name = name
        n = integer(f"{name}_count", count, 0, SLOTS)
        times, values = tuple(times), tuple(values)
        if len(times) != SLOTS or len(values) != SLOTS:
            raise ParameterError(f"{name}_t", f"needs {SLOTS} times and {SLOTS} values, got "
                                              f"{len(times)} and {len(values)}")
        self.initial = check(f"{name}0", initial)
        ts: list[float] = []
        for i in range(n):
            t = finite(f"{name}_t[{i}]", times[i])
            if ts and not t > ts[-1]:
                raise ParameterError(f"{name}_t[{i}]", f"switch times must increase: got {t!r} s after "
                                                       f"{name}_t_{i} = {ts[-1]!r} s")
            ts.append(t)
        vs = [check(f"{name}_values[{i}]", values[i]) for i in range(n)]
        for i in range(n, SLOTS):
            if times[i] != SLOT_TIME or values[i] != default:
                what = (f"{name}_t_{i + 1} = {times[i]!r}" if times[i] != SLOT_TIME
                        else f"{name}_{i + 1} = {values[i]!r}")
                raise ParameterError(f"{name}_t[{i}]" if times[i] != SLOT_TIME else f"{name}_values[{i}]",
                                     f"switch {i + 1} is set ({what}) but {name}_count = {n}: raise "
                                     f"{name}_count or leave the slot at its default")
        self.times = tuple(ts)
        self.values = tuple(vs)

    def at(self, limit: float):
        """The value of the last switch with time <= ``limit`` (else the initial value)."""
        i = bisect_right(self.times, limit)
        return self.values[i - 1] if i else self.initial

    def around(self, limit: float) -> tuple[float, float]:
        """The times of the last switch at or before ``limit`` and of the first after it
        (-infinity and infinity where there is none): the value is ``at(limit)`` between them."""
        i = bisect_right(self.times, limit)
        return (self.times[i - 1] if i else -math.inf), (self.times[i] if i < len(self.times) else math.inf)


def _mode(name: str, value) -> int:
    if isinstance(value, bool) or value not in MODES:
        raise ParameterError(name, f"must be a mode {MODES} (0 idle, 1 take-off, 2 position "
                                   f"control), got {value!r}")
    return int(value)


def _boolean(name: str, value) -> bool:
    if not isinstance(value, bool):
        raise ParameterError(name, f"must be true or false, got {value!r}")
    return value


class FlightSequence:
    """The sequence of the position controller's ``mode`` and the attitude controller's
    ``enable``. With no switches (``*_count = 0``, the default) it holds its initial
    values: mode 2 and enable true, the controllers' own defaults."""

    def __init__(self, mode0: int = MODE_ACTIVE, mode_count: int = 0,
                 mode_t=(SLOT_TIME,) * SLOTS, mode_values=(MODE_ACTIVE,) * SLOTS,
                 enable0: bool = True, enable_count: int = 0,
                 enable_t=(SLOT_TIME,) * SLOTS, enable_values=(True,) * SLOTS, lead: int = 0):
        self.lead = integer("lead", lead, 0, MAX_LEAD)
        self.channels = (Channel("mode", mode0, mode_count, mode_t, mode_values, _mode, MODE_ACTIVE),
                         Channel("enable", enable0, enable_count, enable_t, enable_values, _boolean, True))
        self._mode, self._enable = self.channels
        self.mode = self._mode.initial
        self.enable = self._enable.initial

    def reset(self, t0: float) -> None:
        """The outputs at the start time t0."""
        self.mode = self._mode.at(t0)
        self.enable = self._enable.at(t0)

    def step(self, t: float, h: float) -> None:
        """Over [t, t + h): the outputs are then those at the communication point t + h."""
        limit = t + h + h * (self.lead + TOLERANCE)
        self.mode = self._mode.at(limit)
        self.enable = self._enable.at(limit)

    def constant_around(self, limit: float) -> tuple[float, float]:
        """The times between which the outputs are those at ``limit``: the last switch of
        either command at or before it and the first after it (a step gives them again when
        its ``t + h + h * TOLERANCE`` lies in that range, the first included)."""
        m0, m1 = self._mode.around(limit)
        e0, e1 = self._enable.around(limit)
        return max(m0, e0), min(m1, e1)

    def state(self) -> tuple:
        return ()

    def set_state(self, state) -> None:
        if tuple(state):
            raise ValueError("the flight sequence has no state")

