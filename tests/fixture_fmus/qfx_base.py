"""Compliance-check fixtures: the shared part of the small FMUs with one defect each.

Every qfx_*.py script subclasses QfxBase: a parameter k, an input u, outputs y and x, all
Real, with exact start values; each script adds the do_step (and, where its defect needs
it, the exit_initialization_mode) that makes it what it is.
"""
from pythonfmu import Fmi2Slave
from pythonfmu.enums import Fmi2Causality, Fmi2Initial, Fmi2Variability
from pythonfmu.variables import Real


class QfxBase(Fmi2Slave):
    description = "compliance-check fixture"
    author = "quadfmu tests"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.k = 1.0
        self.u = 0.0
        self.y = 0.0
        self.x = 0.0
        self.ready = False
        self.error = None
        self.register_variable(Real("k", causality=Fmi2Causality.parameter,
                                    variability=Fmi2Variability.fixed, start=1.0))
        self.register_variable(Real("u", causality=Fmi2Causality.input, start=0.0))
        self.register_variable(Real("y", causality=Fmi2Causality.output, initial=Fmi2Initial.exact,
                                    start=0.0))
        self.register_variable(Real("x", causality=Fmi2Causality.output, initial=Fmi2Initial.exact,
                                    start=0.0))
