"""Test FMU: the forward-Euler integrator of orch_fx_integrator, x(t + h) = x(t) + h * u, whose
model description declares no ModelStructure/Outputs dependencies: under FMI 2.0 its output then
depends on every input (as a tool that leaves the attribute out makes it look), though x(t + h)
depends only on the input held over the step before."""
from pythonfmu import Fmi2Slave

from orch_fx_integrator import OrchFxIntegrator


class OrchFxLag(OrchFxIntegrator):
    description = "orchestrator test fixture: forward-Euler integrator that declares no output dependencies"

    def to_xml(self, model_options=dict()):
        root = Fmi2Slave.to_xml(self, model_options)
        for unknown in root.findall("ModelStructure/Outputs/Unknown"):
            unknown.attrib.pop("dependencies", None)
        return root
