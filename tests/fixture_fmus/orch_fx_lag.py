"""Test FMU: the forward-Euler integrator of orch_fx_integrator, x(t + h) = x(t) + h * u, whose
model description declares no ModelStructure/Outputs dependencies: under FMI 2.0 its output then
depends on every input (as a tool that leaves the attribute out makes it look), though x(t + h)
depends only on the input held over the step before."""
from pythonfmu import Fmi2Causality, Fmi2Initial, Fmi2Slave, Fmi2Variability, Real


class OrchFxLag(Fmi2Slave):
    description = "orchestrator test fixture: forward-Euler integrator that declares no output dependencies"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.x0 = 0.0
        self.u = 0.0
        self.x = 0.0
        self.register_variable(Real("x0", causality=Fmi2Causality.parameter,
                                    variability=Fmi2Variability.fixed))
        self.register_variable(Real("u", causality=Fmi2Causality.input))
        self.register_variable(Real("x", causality=Fmi2Causality.output,
                                    initial=Fmi2Initial.exact))

    def exit_initialization_mode(self):
        self.x = self.x0

    def do_step(self, current_time, step_size):
        self.x = self.x + step_size * self.u
        return True

    def to_xml(self, model_options=dict()):
        root = super().to_xml(model_options)
        for unknown in root.findall("ModelStructure/Outputs/Unknown"):
            unknown.attrib.pop("dependencies", None)
        return root
