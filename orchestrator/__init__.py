"""A generic FMI 2.0 co-simulation engine built on fmpy.

It knows FMUs, variables, connections, events and signals, and nothing about the models
it runs: a scenario file (TOML) names the FMUs, connects their variables, schedules
events, and defines what to record, metrics, pass/fail criteria, plots and variants.

    from quadfmu.orchestrator import run_scenario
    result = run_scenario("scenarios/x.toml", resolver={"Model": "path/Model.fmu"},
                          out_dir="out/x")

Modules: ``schema`` (what a scenario describes), ``reader`` (TOML into the schema),
``resolve`` (the schema bound to model descriptions), ``ordering`` (the stepping order),
``fmi2`` (the FMI 2.0 binding), ``units`` (one FMU instance as the master drives it),
``master`` (the stepping loop), ``results``, ``metrics``, ``outputs`` (files and plots),
``command`` (command-line pieces).
"""
from .master import Plan, Session, prepare_system, run_scenario, run_system
from .ordering import stepping_order
from .reader import read_scenario, parse_scenario
from .results import RunResult, RunStatus, VariantsResult
from .schema import ScenarioSpec, ScenarioError

__all__ = ["ScenarioError", "ScenarioSpec", "read_scenario", "parse_scenario", "RunResult", "RunStatus",
           "VariantsResult", "Plan", "Session", "run_scenario", "stepping_order", "prepare_system",
           "run_system"]
