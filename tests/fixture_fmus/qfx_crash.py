"""Compliance-check fixture QfxCrash. Defect: doStep before initialization crashes the process."""
from qfx_base import QfxBase


class QfxCrash(QfxBase):
    def exit_initialization_mode(self):
        self.ready = True

    def do_step(self, t, h):
        if not self.ready:
            import os
            import signal
            os.kill(os.getpid(), signal.SIGSEGV)
        self.x += h * self.u
        self.y = self.x
        return True
