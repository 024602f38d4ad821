"""Test FMU: a static gain with direct feedthrough.

During do_step(t, h) it computes y = sign * k * 10**scale_exp * u from the input u
set before the step (sign = -1 when the Boolean input `negate` is true) and holds y
over the step. The model description declares no dependencies attribute, which under
FMI 2.0 means every output depends on every input.
"""
from pythonfmu import (Boolean, Fmi2Causality, Fmi2Initial, Fmi2Slave, Fmi2Variability,
                       Integer, Real, String)


class OrchFxGain(Fmi2Slave):
    description = "orchestrator test fixture: gain with direct feedthrough"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.k = 1.0
        self.scale_exp = 0
        self.label = "gain"
        self.u = 0.0
        self.negate = False
        self.y = 0.0
        self.register_variable(Real("k", causality=Fmi2Causality.parameter,
                                    variability=Fmi2Variability.tunable))
        self.register_variable(Integer("scale_exp", causality=Fmi2Causality.parameter,
                                       variability=Fmi2Variability.fixed))
        self.register_variable(String("label", causality=Fmi2Causality.parameter,
                                      variability=Fmi2Variability.fixed))
        self.register_variable(Real("u", causality=Fmi2Causality.input))
        self.register_variable(Boolean("negate", causality=Fmi2Causality.input,
                                       variability=Fmi2Variability.discrete))
        self.register_variable(Real("y", causality=Fmi2Causality.output,
                                    initial=Fmi2Initial.exact))

    def do_step(self, current_time, step_size):
        sign = -1.0 if self.negate else 1.0
        self.y = sign * self.k * (10.0 ** self.scale_exp) * self.u
        return True
