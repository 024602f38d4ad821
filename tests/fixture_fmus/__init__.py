"""The small FMUs the tests build, one pythonfmu script per model in this folder.

* ``orch_fx_*``: the orchestrator's fixtures (a source, a gain, an integrator, an FMU that
  stops the run, one that refuses its parameters, one with Integer and Boolean signals, an
  integrator that declares no output dependencies), for the master, scenario and output tests;
* ``qfx_*``: the compliance checks' fixtures, a well-made FMU and six with one defect each,
  all subclasses of ``qfx_base.QfxBase``;
* ``sweep_fx_*``: the sweep's fixture, a ramp whose parameters make it fail, raise, crash its
  host process or run slowly.

Each model is built at most once per test process, as the project's FMUs are: pythonfmu, then
quadfmu's loader as the Linux binary where a C compiler exists (fmus/loader). Every script has
a unique module name: the Python FMUs of one process share one interpreter, so equal module
names would collide.
"""
from __future__ import annotations

import atexit
import importlib
import shutil
import sys
import tempfile
from pathlib import Path

HERE = Path(__file__).resolve().parent

#: model name -> script (module) name
MODELS = {
    "OrchFxSource": "orch_fx_source",
    "OrchFxGain": "orch_fx_gain",
    "OrchFxIntegrator": "orch_fx_integrator",
    "OrchFxStopper": "orch_fx_stopper",
    "OrchFxPicky": "orch_fx_picky",
    "OrchFxSwitch": "orch_fx_switch",
    "OrchFxLag": "orch_fx_lag",
    "QfxGood": "qfx_good",
    "QfxLeakyState": "qfx_leaky_state",
    "QfxGlobal": "qfx_global",
    "QfxNanThrough": "qfx_nan_through",
    "QfxRaising": "qfx_raising",
    "QfxCrash": "qfx_crash",
    "QfxHang": "qfx_hang",
    "SweepFxProbe": "sweep_fx_probe",
}
ORCHESTRATOR = tuple(m for m in MODELS if m.startswith("OrchFx"))
COMPLIANCE = tuple(m for m in MODELS if m.startswith("Qfx"))
SWEEP = tuple(m for m in MODELS if m.startswith("SweepFx"))
#: modules a script imports from this folder, bundled into its FMU (by family or by script)
_SHARED = {"qfx_": ("qfx_base.py",), "orch_fx_lag": ("orch_fx_integrator.py",)}
#: the compliance fixtures declare FMU-state support, which the state checks exercise
_OPTIONS = {"qfx_": {"canGetAndSetFMUstate": True, "canSerializeFMUstate": True}}

_out: Path | None = None
_built: dict[str, Path] = {}
_loader_so: Path | None | bool = False      # False: not tried yet


def _folder() -> Path:
    global _out
    if _out is None:
        _out = Path(tempfile.mkdtemp(prefix="quadfmu-fixture-fmus-"))
        atexit.register(shutil.rmtree, str(_out), True)
    return _out


def _loader() -> Path | None:
    global _loader_so
    if _loader_so is False:
        from quadfmu.fmus import loader
        try:
            _loader_so = loader.build(_folder() / "fmi2_loader.so")
        except loader.LoaderUnavailable:
            _loader_so = None
    return _loader_so


def fmus(names=None) -> dict[str, Path]:
    """Model name -> .fmu path of the models named (default: all), built on first use."""
    from pythonfmu.builder import FmuBuilder

    from quadfmu.fmus import loader

    wanted = list(MODELS) if names is None else list(names)
    for name in wanted:
        if name in _built:
            continue
        module = MODELS[name]
        family = module[:module.index("_") + 1]
        shared = [HERE / f for f in _SHARED.get(family, ()) + _SHARED.get(module, ())]
        path = Path(FmuBuilder.build_FMU(HERE / f"{module}.py", dest=_folder() / f"{name}.fmu",
                                         project_files=shared, **_OPTIONS.get(family, {})))
        so = _loader()
        if so is not None:
            loader.install(path, so, loader.python_record())
        _built[name] = path
    return {name: _built[name] for name in wanted}


def classes(names=None) -> dict[str, type]:
    """Model name -> Fmi2Slave subclass, from the same scripts, for in-process runs."""
    if str(HERE) not in sys.path:
        sys.path.append(str(HERE))         # the scripts import each other by module name
    wanted = list(MODELS) if names is None else list(names)
    return {name: getattr(importlib.import_module(MODELS[name]), name) for name in wanted}
