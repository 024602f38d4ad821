"""Shared fixtures and markers of the suite.

Fixtures (each built once per test session):

* ``quad_fmus``: model name -> .fmu path of the project's FMUs, as ``quadfmu build`` makes
  them (cached by content, see quadfmu.fmus.build);
* ``quad_classes``: model name -> slave class of the same FMUs, for in-process runs;
* ``fx_fmus`` / ``fx_classes``: the orchestrator's fixture FMUs (tests/fixture_fmus);
* ``compliance_fmus``: the compliance checks' fixture FMUs, a good one and one per defect;
* ``sweep_fmus``: the sweep's fixture FMU (``SweepFxProbe``); ``sweep_fmu_dir`` the folder
  that holds it, for ``--fmu-dir``.

Markers (registered in pyproject.toml): ``slow`` for the tests that fly whole scenarios,
``interop`` for those that need another FMI host (libcosim, Ecos, a C compiler, the shared
checkers). ``python -m pytest -m "not slow and not interop"`` is the quick loop.

``require_tool(name, install)`` skips the calling test, with the command that installs it,
when an optional external tool is missing.
"""
from __future__ import annotations

import os
import shutil

import pytest

from tests import fixture_fmus

# The suite tests the models' Python source in its own process (and in the `quadfmu`
# processes it starts): in-process runs here never switch to the compiled models.
# tests/test_compiled_models.py runs the compiled ones, in processes of their own, and
# compares; the FMUs the suite builds carry them for the hosts that load FMUs on their own.
os.environ["QUADFMU_PURE"] = "1"


@pytest.fixture(scope="session")
def quad_fmus():
    from quadfmu.fmus import build
    return build.ensure_built()


@pytest.fixture(scope="session")
def quad_classes():
    from quadfmu.fmus import build
    return build.slave_classes()


@pytest.fixture(scope="session")
def fx_fmus():
    return fixture_fmus.fmus(fixture_fmus.ORCHESTRATOR)


@pytest.fixture(scope="session")
def fx_classes():
    return fixture_fmus.classes(fixture_fmus.ORCHESTRATOR)


@pytest.fixture(scope="session")
def compliance_fmus():
    return fixture_fmus.fmus(fixture_fmus.COMPLIANCE)


def require_tool(name: str, install: str) -> str:
    """The path of the executable ``name``; the calling test is skipped, naming the command
    that installs it, when it is not on PATH."""
    path = shutil.which(name)
    if path is None:
        pytest.skip(f"{name} is not installed (install it: {install})")
    return path


@pytest.fixture(scope="session")
def sweep_fmus():
    return fixture_fmus.fmus(fixture_fmus.SWEEP)


@pytest.fixture(scope="session")
def sweep_fmu_dir(sweep_fmus):
    return sweep_fmus["SweepFxProbe"].parent
