"""Compliance-check fixture QfxLeakyState. Defect: state kept in an attribute that FMU states do not save."""
import math

from pythonfmu.enums import Fmi2Status

from qfx_base import QfxBase


class QfxLeakyState(QfxBase):
    def exit_initialization_mode(self):
        self.acc = 0.0

    def do_step(self, t, h):
        if not math.isfinite(self.u):
            self.log("non-finite input", Fmi2Status.error)
            return False
        self.acc = getattr(self, "acc", 0.0) + h * self.u
        self.y = self.x = self.acc
        return True
