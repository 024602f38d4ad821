"""Compliance-check fixture QfxHang. Defect: a long step never returns."""
from qfx_base import QfxBase


class QfxHang(QfxBase):
    def do_step(self, t, h):
        while h > 0.5:
            pass
        self.x += h * self.u
        self.y = self.x
        return True
