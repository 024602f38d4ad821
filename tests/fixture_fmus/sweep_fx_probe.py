"""Test FMU of the sweep tests: a ramp whose parameters also make it misbehave.

Outputs y = offset + gain * t and t, both without direct feedthrough (after
do_step(t, h) they hold their values at t + h). Parameters:

* ``fail_at``: from the first step starting at or after it, do_step returns False
  (fmi2Discard: the FMU refuses to step);
* ``raise_at``: from the first step starting at or after it, do_step raises
  (fmi2Fatal);
* ``exit_code``: when not 0, the first do_step ends the whole process with
  os._exit(exit_code): a crash that takes its host process with it;
* ``delay_s``: seconds of sleep per step (a slow run);
* ``spare_file``: when not empty and that file exists, ``exit_code`` is ignored (a crash
  that a later attempt no longer has);
* ``trace_file``: when not empty, one line is appended to it per initialization, "PID GAIN
  OFFSET" (counts the attempts at a run, and which process made each);
* ``tokens_dir``: when not empty, the first do_step of a run takes a token, a file of that
  folder (it deletes one; a file another process deleted first is not taken), and waits for
  one while the folder has none (for at most 120 s): a test hands out tokens to let runs
  finish one by one, and so knows that the others are still running;
* ``count`` (Integer), ``flag`` (Boolean), ``label`` (String): typed parameters
  that change nothing.
"""
import os
import time

from pythonfmu import (Boolean, Fmi2Causality, Fmi2Initial, Fmi2Slave, Fmi2Variability,
                       Integer, Real, String)
from pythonfmu.enums import Fmi2Status


class SweepFxProbe(Fmi2Slave):
    description = "sweep test fixture: ramp y = offset + gain t that can fail, raise or crash"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.gain = 1.0
        self.offset = 0.0
        self.fail_at = 1.0e30
        self.raise_at = 1.0e30
        self.exit_code = 0
        self.delay_s = 0.0
        self.trace_file = ""
        self.spare_file = ""
        self.tokens_dir = ""
        self.count = 0
        self.flag = False
        self.label = ""
        self.y = 0.0
        self.t = 0.0
        self._token = True
        for name in ("gain", "offset", "fail_at", "raise_at", "delay_s"):
            self.register_variable(Real(name, causality=Fmi2Causality.parameter,
                                        variability=Fmi2Variability.fixed))
        for name in ("exit_code", "count"):
            self.register_variable(Integer(name, causality=Fmi2Causality.parameter,
                                           variability=Fmi2Variability.fixed))
        self.register_variable(Boolean("flag", causality=Fmi2Causality.parameter,
                                       variability=Fmi2Variability.fixed))
        for name in ("trace_file", "spare_file", "tokens_dir", "label"):
            self.register_variable(String(name, causality=Fmi2Causality.parameter,
                                          variability=Fmi2Variability.fixed))
        self.register_variable(Real("y", causality=Fmi2Causality.output, initial=Fmi2Initial.exact))
        self.register_variable(Real("t", causality=Fmi2Causality.output, initial=Fmi2Initial.exact))

    def setup_experiment(self, start_time, stop_time=None, tolerance=None):
        self.t = start_time

    def exit_initialization_mode(self):
        self.y = self.offset + self.gain * self.t
        if self.trace_file:
            with open(self.trace_file, "a") as f:
                f.write(f"{os.getpid()} {self.gain!r} {self.offset!r}\n")
        self._token = not self.tokens_dir

    def _take_token(self):
        deadline = time.monotonic() + 120.0
        while time.monotonic() < deadline:
            try:
                names = sorted(os.listdir(self.tokens_dir))
            except OSError:
                names = []
            for name in names:
                try:
                    os.unlink(os.path.join(self.tokens_dir, name))
                    return
                except OSError:
                    continue          # another process took that one
            time.sleep(0.01)

    def do_step(self, current_time, step_size):
        if self.exit_code and not (self.spare_file and os.path.exists(self.spare_file)):
            os._exit(self.exit_code)
        if not self._token:
            self._token = True
            self._take_token()
        if current_time >= self.raise_at - 1e-9:
            raise RuntimeError("the probe raised on purpose")
        if current_time >= self.fail_at - 1e-9:
            self.log(f"the probe refuses to step at t={current_time:g}", Fmi2Status.discard)
            return False
        if self.delay_s > 0:
            time.sleep(self.delay_s)
        self.t = current_time + step_size
        self.y = self.offset + self.gain * self.t
        return True

    def to_xml(self, model_options=dict()):
        root = super().to_xml(model_options)
        for unknown in root.findall("ModelStructure/Outputs/Unknown"):
            unknown.set("dependencies", "")
        return root
