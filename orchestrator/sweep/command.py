"""``quadfmu sweep``: run a scenario over a design of parameter values.

    quadfmu sweep SCENARIO [--grid NAME=VALUES ...] [--sample NAME=DIST ...]
                  [--samples N] [--seed S] [--tie TARGET=SOURCE ...] [--out DIR]
                  [--resume | --overwrite] [--workers N] [--dask ADDRESS|local]
                  [--algorithm gauss-seidel|jacobi] [--fmu-dir DIR]
                  [--map X,Y] [--color METRIC] [--no-plots]

:func:`configure` adds the options to a parser; :func:`run` runs the command and
returns its exit code: 0 when every run of the design has a verdict (whatever the
pass rate), 1 when runs could not be executed (a worker died twice on one, a worker
could not start, the Dask scheduler went away), 2 on bad input (the scenario, the design, the FMUs, an unreachable
Dask scheduler, --dask without dask installed), 130 on Ctrl-C. Bad input is one line
on stderr and nothing runs.

``resolver_factory(args)`` gives the resolver of the scenario's model names (model
name -> .fmu path); it may read ``args.fmu_dir``.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any, Callable

from quadfmu.orchestrator import ScenarioError, load_scenario

from .design import DesignError, merge_designs, parse_cli_design, parse_file_design
from .engines import DaskLost, DaskUnavailable, DaskUnreachable, EngineError, import_dask
from .rows import RowFileError
from .runner import OutputExists, default_workers, prepare_sweep, run_sweep

__all__ = ["configure", "run", "execute", "sweep_scenario", "default_out", "finish", "bad_input_line",
           "read_file_design"]

EXIT_OK, EXIT_NOT_EXECUTED, EXIT_BAD_INPUT, EXIT_INTERRUPTED = 0, 1, 2, 130


def configure(p: argparse.ArgumentParser) -> None:
    p.add_argument("scenario", help="scenario file (its [sweep] table is the default design)")
    g = p.add_argument_group("design (added to the scenario's [sweep]; an axis of the same name replaces it)")
    g.add_argument("--grid", action="append", default=[], metavar="NAME=VALUES",
                   help="grid axis: FMU.PARAMETER or variant = FROM:TO:N, log:FROM:TO:N, "
                        "[v1,v2,...] or one value (repeatable)")
    g.add_argument("--sample", action="append", default=[], metavar="NAME=DIST",
                   help="random axis: uniform(lo,hi), normal(mu,sigma), loguniform(lo,hi), "
                        "choice(a,b,...) (repeatable)")
    g.add_argument("--samples", type=int, default=None, metavar="N",
                   help="random draws, crossed with the grid (each grid point gets the same N draws)")
    g.add_argument("--seed", type=int, default=None, metavar="S", help="seed of the draws (default 0)")
    g.add_argument("--tie", action="append", default=[], metavar="TARGET=SOURCE",
                   help="give parameter TARGET the value of axis SOURCE at every point (repeatable)")
    p.add_argument("--out", type=Path, default=None, help="output folder (default: out/<scenario>-sweep)")
    mode = p.add_mutually_exclusive_group()
    mode.add_argument("--resume", action="store_true",
                      help="keep the rows of DIR/runs.csv and run only the points not there")
    mode.add_argument("--overwrite", action="store_true", help="start DIR/runs.csv again")
    p.add_argument("--workers", type=int, default=None, metavar="N",
                   help=f"worker processes (default: one per core, here {default_workers()}); "
                        "1 runs in this process")
    p.add_argument("--dask", default=None, metavar="ADDRESS",
                   help="run the points as tasks on the Dask scheduler at ADDRESS; 'local' "
                        "starts a LocalCluster of --workers processes (needs quadfmu[sweep])")
    p.add_argument("--algorithm", choices=("gauss-seidel", "jacobi"), default=None,
                   help="override the co-simulation algorithm of the scenario")
    p.add_argument("--fmu-dir", type=Path, default=None,
                   help="take FMUs by model name from DIR/<name>.fmu instead of building them")
    p.add_argument("--map", default=None, metavar="X,Y", help="the two axes of the pass/fail map")
    p.add_argument("--color", default=None, metavar="METRIC", help="the metric shown as the map's colour")
    p.add_argument("--no-plots", action="store_true", help="do not write the PNG plots")


def read_file_design(scenario) -> Any:
    """The design of the scenario's [sweep] table, with what the file ``extends`` merged in
    (an empty design without one)."""
    from .design import Design
    table = (scenario.source or {}).get("sweep")
    if table is None:
        return Design()
    return parse_file_design(table, scenario.file)


def _err(message: str) -> int:
    print(message, file=sys.stderr)
    return EXIT_BAD_INPUT


def bad_input_line(e: BaseException) -> str | None:
    """The one line ``run`` prints for the bad input ``e`` (exit code 2), or None when ``e``
    is not bad input."""
    if isinstance(e, ScenarioError):
        return str(e)
    if isinstance(e, (DesignError, OutputExists, RowFileError, DaskUnreachable, DaskUnavailable)):
        return f"quadfmu sweep: {e}"
    if isinstance(e, OSError):
        where = f"{e.filename}: " if getattr(e, "filename", None) else ""
        return f"quadfmu sweep: {where}{e.strerror or e}"
    return None


def execute(args: argparse.Namespace, resolver_factory: Callable[[argparse.Namespace], Any],
            worker_init: Callable[[], Any] | None = None, scenario=None,
            echo: Callable[[str], None] | None = print, progress: bool = True):
    """The sweep that ``args`` (this command's options) describes, run by
    :func:`sweep_scenario`: its ``SweepResult``. ``scenario`` is the scenario to sweep
    (default: read from ``args.scenario``). Raises as :func:`sweep_scenario` does; sets
    ``args.out`` to the output folder before the runs."""
    if scenario is None:
        scenario = load_scenario(args.scenario)
    design = parse_cli_design(grid=args.grid, sample=args.sample, tie=args.tie, samples=args.samples,
                              seed=args.seed, map_axes=args.map, color=args.color)
    if args.out is None:
        args.out = default_out(scenario)
    return sweep_scenario(scenario, design, lambda: resolver_factory(args), out=args.out,
                          workers=args.workers, dask=args.dask, resume=args.resume,
                          overwrite=args.overwrite, plots=not args.no_plots, algorithm=args.algorithm,
                          worker_init=worker_init, echo=echo, progress=progress)


def default_out(scenario) -> Path:
    """Where a sweep of ``scenario`` writes by default: out/<scenario name>-sweep."""
    return Path("out") / f"{scenario.name}-sweep"


def sweep_scenario(scenario, design, resolver_factory: Callable[[], Any], *, out=None,
                   workers: int | None = None, dask: str | None = None, resume: bool = False,
                   overwrite: bool = False, plots: bool = True, algorithm: str | None = None,
                   worker_init: Callable[[], Any] | None = None,
                   echo: Callable[[str], None] | None = None, progress: bool = True):
    """Sweep ``scenario`` over the design of its [sweep] table with ``design`` on top (an
    axis of the same name replaces the file's): its ``SweepResult``. ``resolver_factory()``
    gives the resolver of the model names (asked once the design is known to be good);
    ``out`` is the output folder (default: :func:`default_out`); ``echo`` gets the lines
    about the design before the runs. Raises on bad input (see :func:`bad_input_line`)
    before anything runs, EngineError when runs could not be started, KeyboardInterrupt."""
    if workers is not None and workers < 1:
        raise DesignError("--workers", f"must be >= 1, got {workers}")
    if design.seed is not None and design.seed < 0:
        raise DesignError("--seed", f"must be >= 0, got {design.seed}")
    design = merge_designs(read_file_design(scenario), design)
    if not design.axes:
        raise DesignError(scenario.file, "no design: give --grid or --sample, or a [sweep] "
                                         "table in the scenario")
    if dask is not None:
        import_dask()           # the install hint before the FMUs are built
    prep = prepare_sweep(scenario, design, resolver_factory(), algorithm=algorithm)
    out = Path(out) if out is not None else default_out(scenario)
    if echo is not None:
        echo(f"{scenario.file}: {len(prep.points)} runs")
        for line in prep.design.describe():
            echo(f"  {line}")
    return run_sweep(prep, out, workers=workers, dask=dask, resume=resume, overwrite=overwrite,
                     plots=plots, worker_init=worker_init, progress=progress)


def run(args: argparse.Namespace, resolver_factory: Callable[[argparse.Namespace], Any],
        worker_init: Callable[[], Any] | None = None,
        execute: Callable[[], Any] | None = None, one_line: tuple = ()) -> int:
    """The command: the sweep of ``args`` (or what ``execute()`` returns, a
    ``SweepResult``; exceptions of the types ``one_line`` are bad input whose ``str()`` is
    the line to print), its report and exit code."""
    given_out = args.out
    try:
        result = execute() if execute is not None else _execute(args, resolver_factory, worker_init)
    except one_line as e:
        return _err(str(e))
    except EngineError as e:
        print(f"quadfmu sweep: {e}", file=sys.stderr)
        return EXIT_NOT_EXECUTED
    except DaskLost as e:
        out = args.out if args.out is not None else given_out
        where = f" in {out / 'runs.csv'}" if out is not None else ""
        print(f"quadfmu sweep: {e}; the rows so far are{where}, --resume continues", file=sys.stderr)
        return EXIT_NOT_EXECUTED
    except KeyboardInterrupt:
        out = args.out if args.out is not None else given_out
        where = f" in {out / 'runs.csv'}" if out is not None else ""
        print(f"quadfmu sweep: interrupted; the rows so far are{where}, --resume continues",
              file=sys.stderr)
        return EXIT_INTERRUPTED
    except Exception as e:
        line = bad_input_line(e)
        if line is None:
            raise
        return _err(line)
    return finish(result)


_execute = execute


def finish(result) -> int:
    """Print the outcome of a sweep (its counts and files) and return the exit code."""
    n = len(result.rows)
    rate = f"{100.0 * result.passed / n:.1f}%" if n else "-"
    st = result.summary["status"]
    print(f"{n} runs: {result.passed} passed ({rate}); completed {st['completed']}, failed "
          f"{st['failed']}, diverged {st['diverged']}"
          + (f"; {result.skipped} resumed from runs.csv" if result.skipped else ""))
    print(f"rows in {result.out_dir / 'runs.csv'}"
          + (" and runs.parquet" if result.parquet else " (no runs.parquet: pyarrow is not installed)"))
    print(f"summary in {result.out_dir / 'summary.md'}")
    if result.not_executed:
        print(f"quadfmu sweep: {result.not_executed} runs could not be executed "
              "(executed = false in runs.csv; --resume tries them again)", file=sys.stderr)
        return EXIT_NOT_EXECUTED
    return EXIT_OK
