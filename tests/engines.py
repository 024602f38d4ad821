"""The independent co-simulation engines of the agreement tests (libcosim, Ecos, the FMU
Container of fmu-manipulation-toolbox) are test dependencies, native libraries included
(Ecos's libtbb.so.12 comes from the tbb wheel): a test that needs one fails when it does not
load, naming the install command. Setting QUADFMU_ALLOW_MISSING_ENGINES=1 turns that failure
into a skip."""
from __future__ import annotations

import os

import pytest

from quadfmu.interop import masters

OPT_OUT = "QUADFMU_ALLOW_MISSING_ENGINES"
INSTALL = {"libcosim": "pip install '.[test]'",
           "ecos": "pip install '.[test]'",
           "container": "pip install '.[test]'"}


#: engines no package registry has (OMSimulator is built from source): skipped when absent
OPTIONAL = ("omsimulator",)


def require(engine: str) -> None:
    """Fail (or, with the opt-out set, skip) the calling test when ``engine`` does not load;
    skip it when an engine of OPTIONAL is not there."""
    ok, why = masters.engine_available(engine)
    if ok:
        return
    if engine in OPTIONAL:
        pytest.skip(f"{engine} is not available here ({why})")
    if os.environ.get(OPT_OUT, "") == "1":
        pytest.skip(f"{engine} is not available here ({why}); skipped because {OPT_OUT}=1")
    pytest.fail(f"{engine} is a pinned test dependency but does not load here: {why}. "
                f"Install it: {INSTALL.get(engine, INSTALL['libcosim'])}; or set {OPT_OUT}=1 to skip "
                f"the tests that need it.", pytrace=False)
