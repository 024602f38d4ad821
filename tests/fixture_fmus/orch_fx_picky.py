"""Test FMU: refuses an invalid parameter at initialization.

`limit` must be positive. With refuse_by = 0, exit_initialization_mode raises, which
the FMI wrapper reports as fmi2Fatal. With refuse_by = 1 it logs the reason with
fmi2Error status and returns normally (a pythonfmu slave cannot return an error
status from exit_initialization_mode); every doStep is then refused with fmi2Discard.
"""
from pythonfmu import Fmi2Causality, Fmi2Initial, Fmi2Slave, Fmi2Variability, Integer, Real
from pythonfmu.enums import Fmi2Status


class OrchFxPicky(Fmi2Slave):
    description = "orchestrator test fixture: validates its parameter"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.limit = 1.0
        self.refuse_by = 0
        self.y = 0.0
        self.error = None
        self.register_variable(Real("limit", causality=Fmi2Causality.parameter,
                                    variability=Fmi2Variability.fixed))
        self.register_variable(Integer("refuse_by", causality=Fmi2Causality.parameter,
                                       variability=Fmi2Variability.fixed))
        self.register_variable(Real("y", causality=Fmi2Causality.output,
                                    initial=Fmi2Initial.exact))

    def exit_initialization_mode(self):
        if not self.limit > 0.0:
            self.error = f"invalid parameter 'limit': must be > 0, got {self.limit}"
            self.log(self.error, Fmi2Status.error)
            if self.refuse_by == 0:
                raise ValueError(f"limit must be > 0, got {self.limit}")
            return
        self.y = self.limit

    def do_step(self, current_time, step_size):
        if self.error is not None:
            self.log(self.error, Fmi2Status.error)
            return False
        return True
