"""quadfmu: the saturated body-frame quadrotor trajectory tracking controller of Madeiras,
Cardeira, Oliveira, Batista and Silvestre (Drones 2024, 8(4), 163) as FMI 2.0 co-simulation
FMUs, with a generic co-simulation orchestrator.

Packages, in layers (each may import only those listed before it; tests/test_architecture.py
enforces it):

* ``quadfmu.paper``: the paper's parameter values (Table 1, Section 5);
* ``quadfmu.plant``: the vehicle (rigid body, kinematics, parameter checks);
* ``quadfmu.controllers``: the paper's laws, the baselines and the reference generator;
* ``quadfmu.fmus``: the pythonfmu adapters of those models and the FMU builder;
* ``quadfmu.orchestrator``: the generic co-simulation engine (knows FMI, not quadrotors);
* ``quadfmu.interop``: compliance checks, other masters, SSP, host environments (generic);
* ``quadfmu.report``: the paper's comparisons and analyses;
* ``quadfmu.cli``: the ``quadfmu`` command line.

On disk each package is a top-level folder (pyproject.toml maps them): this package root is
``app/``, ``quadfmu.paper`` is ``paper/``, ``quadfmu.plant`` is ``plant/``, and so on. No
folder is called ``quadfmu``, so that running ``python -m quadfmu`` or the tests from a clone
imports the installed package and not a partial copy of it.

This module is bundled inside every FMU: it imports nothing.
"""

__version__ = "0.2.0"
