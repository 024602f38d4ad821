"""Test FMU: a signal source with no direct feedthrough.

Outputs y = offset + amp * sin(omega * t) and the time t itself. After do_step(t, h)
the outputs hold their values at t + h. The outputs depend on no input, which the
model description states with dependencies="" on ModelStructure/Outputs/Unknown.
"""
import math

from pythonfmu import Fmi2Causality, Fmi2Initial, Fmi2Slave, Fmi2Variability, Integer, Real


class OrchFxSource(Fmi2Slave):
    description = "orchestrator test fixture: sine source, no direct feedthrough"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.amp = 1.0
        self.omega = 1.0
        self.offset = 0.0
        self.y = 0.0
        self.t = 0.0
        self.count = 0
        self.register_variable(Real("amp", causality=Fmi2Causality.parameter,
                                    variability=Fmi2Variability.fixed))
        self.register_variable(Real("omega", causality=Fmi2Causality.parameter,
                                    variability=Fmi2Variability.fixed))
        self.register_variable(Real("offset", causality=Fmi2Causality.parameter,
                                    variability=Fmi2Variability.tunable))
        self.register_variable(Real("y", causality=Fmi2Causality.output,
                                    initial=Fmi2Initial.exact))
        self.register_variable(Real("t", causality=Fmi2Causality.output,
                                    initial=Fmi2Initial.exact))
        self.register_variable(Integer("count", causality=Fmi2Causality.output,
                                       variability=Fmi2Variability.discrete,
                                       initial=Fmi2Initial.exact))

    def setup_experiment(self, start_time, stop_time=None, tolerance=None):
        self.t = start_time

    def exit_initialization_mode(self):
        self.y = self.offset + self.amp * math.sin(self.omega * self.t)

    def do_step(self, current_time, step_size):
        self.t = current_time + step_size
        self.y = self.offset + self.amp * math.sin(self.omega * self.t)
        self.count += 1
        return True

    def to_xml(self, model_options=dict()):
        root = super().to_xml(model_options)
        for unknown in root.findall("ModelStructure/Outputs/Unknown"):
            unknown.set("dependencies", "")
        return root
