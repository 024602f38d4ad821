"""Compliance-check fixture QfxGood. A well-made fixture: every compliance check passes on it."""
import math

from pythonfmu.enums import Fmi2Status

from qfx_base import QfxBase


class QfxGood(QfxBase):
    def exit_initialization_mode(self):
        self.error = None if math.isfinite(self.k) else f"invalid parameter k = {self.k}"
        if self.error:
            self.log(self.error, Fmi2Status.error)
        self.ready = True

    def do_step(self, t, h):
        if self.error or not self.ready:
            self.log(self.error or "doStep before initialization", Fmi2Status.error)
            return False
        if not (math.isfinite(self.u) and math.isfinite(h) and h > 0):
            self.log(f"non-finite input u = {self.u} or step {h}", Fmi2Status.error)
            return False
        x = self.x + h * self.k * self.u          # the integrator is a registered variable
        if not math.isfinite(x):
            self.log("the integrator overflowed", Fmi2Status.error)
            return False
        self.x = x
        self.y = self.x
        return True
