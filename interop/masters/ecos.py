"""Ecos (C++), through ecospy (its ``libtbb.so.12`` comes from the ``tbb`` wheel,
:mod:`quadfmu.interop.native`): a system built in code from a :class:`SystemSpec`, or an SSP
archive that Ecos loads itself. Its fixed-step algorithm is Jacobi; events are set on the
simulation between steps."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from .system import EngineRun, SystemSpec, jacobi_only, split_signal

ALGORITHMS = ("jacobi",)


def run_ecos(spec: SystemSpec, ssp: str | Path | None = None, algorithm: str = "jacobi") -> EngineRun:
    """Run the system on Ecos: built in code from ``spec``, or loaded from ``ssp``.

    Ecos extracts an archive into the temporary folder and leaves it there; the run
    uses a private temporary folder (TMPDIR) that is removed afterwards.
    """
    jacobi_only("ecos", algorithm)
    import os
    import shutil
    import tempfile

    private = tempfile.mkdtemp(prefix="quadfmu-ecos-")
    old = os.environ.get("TMPDIR")
    os.environ["TMPDIR"] = private
    try:
        return _run_ecos(spec, ssp)
    finally:
        if old is None:
            os.environ.pop("TMPDIR", None)
        else:
            os.environ["TMPDIR"] = old
        shutil.rmtree(private, ignore_errors=True)


def _run_ecos(spec: SystemSpec, ssp: str | Path | None) -> EngineRun:
    from ..native import preload_tbb
    preload_tbb()
    from ecospy.EcosSimulation import EcosSimulation
    from ecospy.EcosSimulationStructure import EcosSimulationStructure
    from ecospy.lib import EcosLib

    from ..ssp import PARAMETER_SET

    EcosLib.set_log_level("err")
    notes = ["Ecos fixed-step algorithm (Jacobi)"]
    structure = None
    if ssp is None:
        structure = EcosSimulationStructure()
        for name, path in spec.instances.items():
            structure.add_model(name, str(path))
        connect = {"Real": structure.make_real_connection, "Integer": structure.make_int_connection,
                   "Boolean": structure.make_bool_connection, "String": structure.make_string_connection}
        for i, (src, out, dst, inp) in enumerate(spec.connections):
            factor, offset = spec.transformation(i)
            if (factor, offset) != (1.0, 0.0):         # a modifier on the connection
                structure.make_real_connection(f"{src}::{out}", f"{dst}::{inp}",
                                               lambda v, f=factor, o=offset: v * f + o)
                continue
            connect[spec.connection_type(i)](f"{src}::{out}", f"{dst}::{inp}")
        if spec.converted():
            notes.append(f"{len(spec.converted())} connection(s) with a factor and an offset, through "
                         "Ecos's connection modifiers")
        params = {f"{name}::{var}": value for name, ps in spec.parameters.items() for var, _, value in ps}
        if params:
            structure.add_parameter_set(PARAMETER_SET, params)
        sim = EcosSimulation(structure=structure, step_size=spec.step_size)
    else:
        sim = EcosSimulation(ssp_path=str(ssp), step_size=spec.step_size)
        notes.append("system, start values and connections loaded by Ecos from the SSP archive")
    try:
        has_params = any(spec.parameters.values())
        if not sim.init(spec.start_time, PARAMETER_SET if has_params else None):
            raise RuntimeError(f"Ecos failed to initialize: {EcosLib.get_last_error()}")
        ids = [f"{name}::{var}" for name, var in map(split_signal, spec.record)]
        getters = {"Real": sim.get_real, "Integer": sim.get_integer, "Boolean": sim.get_bool}
        typed = [(getters[spec.record_type(sig)], i) for sig, i in zip(spec.record, ids)]
        n = spec.n_steps
        values = np.empty((n + 1, len(ids)))
        times = np.empty(n + 1)
        values[0] = [get(i) for get, i in typed]
        times[0] = sim.get_time()
        setters = {"Real": sim.set_real, "Integer": sim.set_integer, "Boolean": sim.set_bool,
                   "String": sim.set_string}
        by_step = spec.events_by_step()
        if spec.events:
            notes.append(f"{len(spec.events)} event value(s) set on the simulation between steps")
        for k in range(n):
            for name, var, type_, value in by_step.get(k, ()):
                if k == 0:
                    raise ValueError("Ecos: an event at the start time cannot be applied before "
                                     "initialization; give it as a start value")
                setters[type_](f"{name}::{var}", value)
            sim.step(1)
            values[k + 1] = [get(i) for get, i in typed]
            times[k + 1] = sim.get_time()
        sim.terminate()
    finally:
        sim.free()
        if structure is not None:
            structure.free()
    drift = float(np.max(np.abs(times - (spec.start_time + np.arange(n + 1) * spec.step_size))))
    if drift > 0:
        notes.append(f"Ecos time drifts from t0 + k h by up to {drift:.2g} s (accumulated additions)")
    return EngineRun(engine="ecos", source="system" if ssp is None else str(ssp), names=list(spec.record),
                     time=times, values=values, notes=notes)
