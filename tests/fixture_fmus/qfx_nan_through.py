"""Compliance-check fixture QfxNanThrough. Defect: NaN inputs pass through silently."""
from qfx_base import QfxBase


class QfxNanThrough(QfxBase):
    def do_step(self, t, h):
        self.x += h * self.u
        self.y = self.u
        return True
