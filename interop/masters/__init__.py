"""Running a scenario's system on three independent co-simulation engines.

* libcosim (Open Simulation Platform, C++), through libcosimpy;
* Ecos (C++), through ecospy (needs Debian's ``libtbb12``);
* the FMU Container of fmu-manipulation-toolbox (a C runtime that assembles FMUs into
  one FMU, run here through fmpy), in its Jacobi mode and in its sequential mode, which
  steps the embedded FMUs one after another in the listed order (Gauss-Seidel).

Each engine runs either a system built in code from the scenario (instances,
start values, connections) or an SSP archive written by
:func:`quadfmu.interop.ssp.export_ssp`, which the engine loads itself.

What the engines do, and what they cannot express:

* libcosim and Ecos step every instance over [t, t + h) with the inputs of the
  previous communication point, then transfer the outputs: the Jacobi algorithm of our
  orchestrator. Neither has a Gauss-Seidel (sequential) algorithm; the container has
  both. The container is built with the toolbox's Python API from the system (or from
  the contents of our SSP archive: the toolbox's own SSP reader skips parameter
  bindings, so the start values are passed to it from the archive), with the event
  variables as container inputs and the recorded outputs as container outputs; the
  components are listed in the order :func:`quadfmu.interop.ssp.component_order`
  gives. It initializes the embedded FMUs in that order and ignores
  ``dependencies=""`` (it warns of a "loop of links"): in sequential mode, where the
  order must be the stepping order, a unit listed before the sources of its inputs is
  initialized without their values, so the first row can differ there (it is reported
  and not compared); in Jacobi mode units without feedthrough are listed first.
* Neither has timed events in its system description, nor does SSP 1.0. The
  scenario's events are applied from Python between steps instead: at the
  communication point of the event, before the step that starts there (libcosim:
  the override manipulator, which keeps forcing the value afterwards, as nothing
  else writes these variables; Ecos: setting the value on the simulation).
* Time as the FMUs see it in doStep(t, h): our orchestrator passes t0 + k h and h.
  libcosim counts time in integer nanoseconds (a step size must be a whole number of
  them) and passes t = k h converted to seconds and h as the difference of two such
  converted time points: for the lemniscate (h = 0.01 s) t differs from k * 0.01 in
  the last bit at 735 of 5467 steps and h from 0.01 by up to 5e-15 s at nearly every
  step. Ecos passes h exactly but adds it to its time at every step, so t drifts
  from t0 + k h by rounding (2.3e-12 s after 5467 steps). These are the sources of
  the differences between the engines and our orchestrator.

Values are read after initialization (row 0) and after each step; the rows are
the communication points t0 + k h, k = 0 .. N, as in our orchestrator.

The modules: :mod:`.system` (what an engine runs and returns), one module per engine
(:mod:`.libcosim`, :mod:`.ecos`, :mod:`.container`), :mod:`.engines` (the engines by name,
whether they load), :mod:`.capture` (what a C library prints), :mod:`.comparison` (our runs
against the engines'), :mod:`.report` (the tables) and :mod:`.cli` (``quadfmu masters``).
"""
from __future__ import annotations

from .cli import command, configure
from .comparison import Agreement, Column, agreement_report, compare, engine_criteria
from .container import run_container
from .ecos import run_ecos
from .engines import ENGINE_ALGORITHMS, ENGINE_INSTALL, ENGINES, engine_available
from .libcosim import run_libcosim
from .system import EngineRun, SystemSpec, system_from_scenario, system_from_ssp

__all__ = ["SystemSpec", "EngineRun", "system_from_scenario", "system_from_ssp", "run_libcosim",
           "run_ecos", "run_container", "compare", "ENGINES", "ENGINE_ALGORITHMS", "engine_available",
           "ENGINE_INSTALL", "Agreement", "Column", "engine_criteria", "agreement_report", "configure",
           "command"]
