"""Compliance-check fixture QfxGlobal. Defect: a module-level counter shared by all instances and surviving fmi2Reset."""
import math

from pythonfmu.enums import Fmi2Status

from qfx_base import QfxBase


class QfxGlobal(QfxBase):
    def do_step(self, t, h):
        if not math.isfinite(self.u):
            self.log("non-finite input", Fmi2Status.error)
            return False
        _COUNT[0] += 1
        self.x += h * self.u
        self.y = self.x + 1e-3 * _COUNT[0]
        return True


_COUNT = [0]
