"""FMU adapter of the flight sequence (quadfmu.controllers.sequence): the timed switches of
the position controller's ``mode`` and the attitude controller's ``enable`` as parameters,
the two commands as outputs."""
import math

from quadfmu.controllers.position import MODE_ACTIVE
from quadfmu.controllers.sequence import MAX_LEAD, SLOT_TIME, SLOTS, TOLERANCE, FlightSequence
from quadfmu.fmus.ports import Port, scalar
from quadfmu.fmus.slave import QuadfmuSlave


def _channel(name: str, type_: str, initial, default, meaning: str) -> tuple:
    return (
        scalar(f"{name}0", type_, initial, f"{name} before the first switch: {meaning} [-]"),
        scalar(f"{name}_count", "Integer", 0, f"number of {name} switches used, 0 .. {SLOTS}; "
                                              "0: the value stays " + f"{name}0 [-]"),
        Port(f"{name}_t", "Real",
             tuple((f"{name}_t_{k}", SLOT_TIME, f"time of {name} switch {k}, strictly increasing over "
                    f"the switches used; it shows at the first communication point >= it - h/1000 [s]")
                   for k in range(1, SLOTS + 1)), "vector"),
        Port(f"{name}_values", type_,
             tuple((f"{name}_{k}", default, f"{name} from switch {k} on [-]") for k in range(1, SLOTS + 1)),
             "vector"),
    )


MODE_MEANING = "0 idle (T = 0), 1 take-off (T = m (g + a_takeoff), level), 2 position control"


class QuadSequencer(QuadfmuSlave):
    DESCRIPTION = ("Flight sequence: the timed switches of the position controller's mode and the "
                   "attitude controller's enable (arming, take-off, position control), given as "
                   f"parameters (up to {SLOTS} switches each); with none it holds its initial values.")
    FEEDTHROUGH = False
    PARAMETERS = (_channel("mode", "Integer", MODE_ACTIVE, MODE_ACTIVE, MODE_MEANING)
                  + _channel("enable", "Boolean", True, True, "attitude controller active")
                  + (scalar("lead", "Integer", 0, "the outputs at a communication point T are the values at "
                                                  "T + lead h (from the first step on): 1 for a controller "
                                                  "that computes its command one step ahead (QuadController); "
                                                  f"0 .. {MAX_LEAD} [-]"),))
    OUTPUTS = (
        scalar("mode", "Integer", MODE_ACTIVE, f"mode for the position controller: {MODE_MEANING} [-]"),
        scalar("enable", "Boolean", True, "enable for the attitude controller: controller active [-]"),
    )

    def make_model(self, P):
        return FlightSequence(**P)

    def start(self):
        self.model.reset(self.time)
        self._publish(self.model)

    def _fmi2_quiet(self, h):
        """The outputs are a function of time alone: after a step they stay as they are between
        the last switch shown and the next one. A step of size h whose end lies from that last
        switch on, and before the next one less twice the timing rule's tolerance (h / 1000, a
        margin far above the rounding of a time), changes nothing but the time; with a lead the
        switches show ``lead`` steps earlier."""
        if self.model is None or self.error is not None:
            return math.inf, -math.inf
        shift = h * self.model.lead
        since, until = self.model.constant_around(self.time + shift + h * TOLERANCE)
        return since - shift, until - shift - 2.0 * h * TOLERANCE
