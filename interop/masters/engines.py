"""The engines by name: how to run each (:data:`ENGINES`), the co-simulation algorithms it
has (:data:`ENGINE_ALGORITHMS`), and whether it loads here (:func:`engine_available`)."""
from __future__ import annotations

from . import container, ecos, libcosim, omsimulator
from .container import run_container
from .ecos import run_ecos
from .libcosim import run_libcosim
from .omsimulator import run_omsimulator

ENGINES = {"libcosim": run_libcosim, "ecos": run_ecos, "container": run_container,
           "omsimulator": run_omsimulator}
#: the co-simulation algorithms of each engine
ENGINE_ALGORITHMS = {"libcosim": libcosim.ALGORITHMS, "ecos": ecos.ALGORITHMS,
                     "container": container.ALGORITHMS, "omsimulator": omsimulator.ALGORITHMS}
#: engines that run SSP archives only (quadfmu masters --ssp)
SSP_ONLY = ("omsimulator",)


#: how to install an engine that is missing (they come with quadfmu's test extras)
ENGINE_INSTALL = {
    "libcosim": "pip install 'quadfmu[masters]' (or: pip install libcosimpy)",
    "ecos": "pip install 'quadfmu[masters]' (or: pip install ecospy tbb)",
    "container": "pip install 'quadfmu[masters]' (or: pip install fmu-manipulation-toolbox)",
}


def engine_available(engine: str) -> tuple[bool, str]:
    """Whether the engine's Python package and native libraries load here, and why not."""
    try:
        if engine == "libcosim":
            import libcosimpy.CosimExecution  # noqa: F401
            from libcosimpy._internal import libcosimc
            libcosimc()
        elif engine == "ecos":
            from ..native import preload_tbb
            preload_tbb()
            import ecospy.EcosSimulation  # noqa: F401
        elif engine == "container":
            import fmu_manipulation_toolbox.assembly  # noqa: F401
        elif engine == "omsimulator":
            return omsimulator.available()
        else:
            return False, f"unknown engine {engine!r}"
    except (ImportError, OSError) as e:
        hint = f"; install it with: {ENGINE_INSTALL[engine]}" if engine in ENGINE_INSTALL else ""
        return False, f"{type(e).__name__}: {e}{hint}"
    return True, ""
