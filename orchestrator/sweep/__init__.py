"""Sweeps and Monte Carlo campaigns over a scenario's parameters.

A design (grid axes, random axes, ties; from a scenario's ``[sweep]`` table or the
command line) gives design points; every point is one run of the scenario with those
start values, and its verdict (status, metrics, criteria) is one row of DIR/runs.csv.
The runs go to a pool of worker processes (default), this process, or a Dask
cluster, each through :func:`run_point`.

    from quadfmu.orchestrator import read_scenario
    from quadfmu.orchestrator.sweep import parse_cli_design, prepare_sweep, run_sweep
    scenario = read_scenario("scenarios/x.toml")
    design = parse_cli_design(grid=["plant.m=0.5:0.6:3"])
    prep = prepare_sweep(scenario, design, resolver={"Model": "Model.fmu"})
    result = run_sweep(prep, "out/x-sweep", workers=2)

It uses the orchestrator (read_scenario, prepare_system, Session, metrics, the model
descriptions it reads), the standard library, numpy and matplotlib, and
dask.distributed and pyarrow when they are installed; nothing of the quadrotor.
"""
from .design import (Axis, Design, DesignError, Point, Tie, check_design, merge_designs,
                     parse_cli_design, parse_file_design, parse_grid_spec, parse_sample_spec)
from .point import SweepJob, WorkerContext, run_point
from .rows import Layout
from .runner import PreparedSweep, SweepResult, prepare_sweep, run_sweep

__all__ = ["Axis", "Design", "DesignError", "Point", "Tie", "check_design", "merge_designs",
           "parse_cli_design", "parse_file_design", "parse_grid_spec", "parse_sample_spec",
           "SweepJob", "WorkerContext", "run_point", "Layout", "PreparedSweep", "SweepResult",
           "prepare_sweep", "run_sweep"]
