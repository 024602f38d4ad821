"""FMI 2.0 co-simulation compliance checks (``quadfmu check``).

    quadfmu check [FMU ...] [--scenario FILE] [--steps N] [--checks a,b,...]
                  [--fuzz-examples N] [--jobs J] [--json FILE]

Each FMU argument is a path to an ``.fmu`` file or a model name of the FMU builder;
without one, every FMU the builder makes is checked. One line is printed per FMU
and check; the exit code is 1 when any check failed, 0 otherwise (2 on bad input).

The checks (see :data:`CHECKS`) know only FMI: model descriptions, value
references, call sequences and status codes.

``fmpy-validate``
    ``fmpy.validation.validate_fmu`` reports no problem (schema, variable names,
    model structure, start values, causality/variability combinations).
``fmutool-check``
    ``fmutool -input FMU -check`` of the fmu-manipulation-toolbox exits 0 (its XSD
    and semantic checks of FMI 2.0).
``lifecycle``
    instantiate, setupExperiment, start values, enter/exitInitializationMode, N
    steps, terminate, freeInstance and unloading the library, done twice in one
    process: every call returns fmi2OK or fmi2Warning, the outputs stay finite and
    both runs give bit-identical outputs.
``instances``
    two instances side by side: B is instantiated and initialized while A is half
    way through its run, then both step alternately; each must give the outputs of
    a run on its own, bit for bit.
``reset``
    a full run, fmi2Reset, half a run, fmi2Reset, a full run: the runs after each
    reset repeat the first one bit for bit.
``state``
    at a third of the run fmi2GetFMUstate, then fmi2SerializeFMUstate; the rest of
    the run is recorded. Restoring the state with fmi2SetFMUstate, restoring a
    deserialized copy, and restoring that copy in a second, fresh instance must each
    reproduce the rest of the run bit for bit, and the outputs read right after the
    restore must be those of the saved point. (Skipped when the model description
    does not declare canGetAndSetFMUstate and canSerializeFMUstate.)
``invalid-parameters``
    every Real parameter set to NaN, then to +Inf, one at a time in a fresh
    instance: the FMU must answer with an error, never silently and never with
    fmi2Fatal. Accepted: fmi2Error from fmi2SetReal or fmi2ExitInitializationMode
    with a logged message, or (what an FMU built with pythonfmu can do, whose
    exitInitializationMode can only return fmi2OK or, through an exception,
    fmi2Fatal) a message logged with status fmi2Error during initialization and
    then fmi2Discard or fmi2Error with a message from the first fmi2DoStep.
``nonfinite-inputs``
    at half the run, every Real input in turn set to NaN, +Inf and -Inf for one
    step (the state is restored with fmi2SetFMUstate in between): fmi2SetReal or
    fmi2DoStep must return fmi2Discard or fmi2Error with a logged message, and the
    outputs read afterwards must be finite. After the last one, restoring the state
    and stepping on with the original inputs must reproduce the clean run.
``fuzz``
    hypothesis generates sequences of FMI calls in random order (setup,
    initialization, set/get of every type with NaN/Inf and other edge values,
    doStep with odd times and step sizes, get/set/free/serialize/deserialize
    FMU state, reset, terminate), each on a fresh instance. The host keeps only the
    rules a host must keep: valid value references and pointers, nothing called
    after fmi2FreeInstance or fmi2Fatal. The check fails when the process crashes
    or hangs, or when an FMU answers fmi2Fatal.

``value-references`` (not in the default set; ``--checks value-references``)
    fmi2Get/Set of every type with a value reference the model does not have must
    return fmi2Error (not fmi2Fatal) with a message.

Every check except the two validators runs in its own subprocess, so that a crash
or a hang is reported rather than taking down ``quadfmu check``.

Inputs of the runs: a stimulus per FMU, either generic (start values, and every
Real input excited by a small multisine around its start value) or, with
``--scenario``, replayed from a Jacobi run of that scenario with our orchestrator:
the parameters and events of the instance, and at each step the values its
connections carried. A scenario instance's stimulus is used for an FMU of the same
model, and its inputs and events (not its parameters) for any other FMU that has
inputs of the same names and types.
"""
from __future__ import annotations

from .config import ALL_CHECKS, CHECKS, EXTRA_CHECKS
from .stimuli import Stimulus, generic_stimulus, scenario_stimuli, stimuli_for_scenario
from .suite import CheckResult, format_results, run_checks

__all__ = ["CHECKS", "EXTRA_CHECKS", "ALL_CHECKS", "CheckResult", "Stimulus", "generic_stimulus",
           "scenario_stimuli", "stimuli_for_scenario", "run_checks", "format_results"]
