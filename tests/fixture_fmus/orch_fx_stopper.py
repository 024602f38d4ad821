"""Test FMU: a pass-through y = u that fails at a given time.

From the first step whose start time reaches t_fail it either returns False from
do_step (fmi2Discard, mode 0) or raises (fmi2Fatal, mode 1), logging why first.
"""
from pythonfmu import Fmi2Causality, Fmi2Initial, Fmi2Slave, Fmi2Variability, Integer, Real
from pythonfmu.enums import Fmi2Status


class OrchFxStopper(Fmi2Slave):
    description = "orchestrator test fixture: pass-through that stops at t_fail"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.t_fail = 1.0e30
        self.mode = 0
        self.u = 0.0
        self.y = 0.0
        self.register_variable(Real("t_fail", causality=Fmi2Causality.parameter,
                                    variability=Fmi2Variability.fixed))
        self.register_variable(Integer("mode", causality=Fmi2Causality.parameter,
                                       variability=Fmi2Variability.fixed))
        self.register_variable(Real("u", causality=Fmi2Causality.input))
        self.register_variable(Real("y", causality=Fmi2Causality.output,
                                    initial=Fmi2Initial.exact))

    def do_step(self, current_time, step_size):
        if current_time >= self.t_fail - 1e-9:
            if self.mode == 1:
                raise RuntimeError(f"model blew up at t={current_time:g}")
            self.log(f"cannot step past t={current_time:g}", Fmi2Status.discard)
            return False
        self.y = self.u
        return True
