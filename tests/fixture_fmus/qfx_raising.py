"""Compliance-check fixture QfxRaising. Defect: an invalid parameter raises out of the slave (fmi2Fatal)."""
import math

from pythonfmu.enums import Fmi2Status

from qfx_base import QfxBase


class QfxRaising(QfxBase):
    def exit_initialization_mode(self):
        if not math.isfinite(self.k):
            raise ValueError("k must be finite")

    def do_step(self, t, h):
        if not math.isfinite(self.u):
            self.log("non-finite input", Fmi2Status.error)
            return False
        self.x += h * self.k * self.u
        self.y = self.x
        return True
