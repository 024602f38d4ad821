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
* ``quadfmu.api``: the Python API, which this package root gives by name (below);
* ``quadfmu.cli``: the ``quadfmu`` command line, on top of the API.

The API (docs/api.md)::

    import quadfmu
    sc = quadfmu.load_scenario("lemniscate")        # a file, or a shipped scenario's name
    sc.set("plant.m", 0.6)
    result = quadfmu.run(sc, in_process=True)       # .passed .status .metrics .signals ...
    rows = quadfmu.sweep(sc, grid={"plant.m": [0.5, 0.55, 0.6]}, workers=1)
    fmus = quadfmu.build("out/fmus")

On disk each package is a top-level folder (pyproject.toml maps them): this package root is
``app/``, ``quadfmu.paper`` is ``paper/``, ``quadfmu.plant`` is ``plant/``, and so on. No
folder is called ``quadfmu``, so that running ``python -m quadfmu`` or the tests from a clone
imports the installed package and not a partial copy of it.

This module is bundled inside every FMU: it imports nothing. The API's names are loaded
from ``quadfmu.api`` when first used (a module ``__getattr__``), never by ``import quadfmu``.
"""

__version__ = "0.2.0"

# the API's public names, loaded from quadfmu.api on first use
_API = ("load_scenario", "run", "sweep", "build", "scenarios", "Scenario", "Result", "SweepRows",
        "InputError")

__all__ = ["__version__", *_API]


def __getattr__(name):
    if name in _API:
        import importlib
        value = getattr(importlib.import_module("quadfmu.api"), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'quadfmu' has no attribute {name!r}")


def __dir__():
    return sorted(set(globals()) | set(_API))
