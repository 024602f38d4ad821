"""Test FMU: discrete signals with direct feedthrough.

From the Integer input ``n`` and the Boolean input ``on`` set before the step it computes,
and holds over the step, the Integer output ``twice = 2 n``, the Boolean output
``off = not on`` and the Real output ``y = n`` when ``on``, else ``-n``. No dependencies
attribute: every output depends on every input.
"""
from pythonfmu import Boolean, Fmi2Causality, Fmi2Initial, Fmi2Slave, Fmi2Variability, Integer, Real


class OrchFxSwitch(Fmi2Slave):
    description = "orchestrator test fixture: Integer and Boolean signals with direct feedthrough"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.n = 0
        self.on = True
        self.twice = 0
        self.off = False
        self.y = 0.0
        self.register_variable(Integer("n", causality=Fmi2Causality.input, variability=Fmi2Variability.discrete))
        self.register_variable(Boolean("on", causality=Fmi2Causality.input, variability=Fmi2Variability.discrete))
        self.register_variable(Integer("twice", causality=Fmi2Causality.output,
                                       variability=Fmi2Variability.discrete, initial=Fmi2Initial.exact))
        self.register_variable(Boolean("off", causality=Fmi2Causality.output,
                                       variability=Fmi2Variability.discrete, initial=Fmi2Initial.exact))
        self.register_variable(Real("y", causality=Fmi2Causality.output, initial=Fmi2Initial.exact))

    def do_step(self, current_time, step_size):
        self.twice = 2 * self.n
        self.off = not self.on
        self.y = float(self.n) if self.on else -float(self.n)
        return True
