"""The ``quadfmu`` command line. Every command is listed here, explicitly; each one's work
is done by the package named beside it, which this module hands the application's
context: where the scenarios are, and the FMUs the builder makes (or their slave classes).
``run``, ``sweep`` and ``build`` call the Python API (:mod:`quadfmu.api`), so that a script
and the command line are one code path.

    quadfmu run SCENARIO [--out DIR] [--algorithm gauss-seidel|jacobi] [--fmu-dir DIR]
                         [--in-process] [--variant NAME ...] [--no-plots]
    quadfmu sweep SCENARIO [--grid NAME=VALUES ...] [--sample NAME=DIST ...] [--samples N]
                           [--workers N] [--dask ADDRESS|local] [--out DIR] [--resume] ...
    quadfmu list | build --out DIR | bench [--sweep] | report | sim-to-real | calibrate
            | every-master | check | masters | export-ssp | host-env | counterparts --out DIR [--compare]
            | slot SLOT FILE.fmu [--write FILE [--scenario S]]

Exit codes: 0 when the run completed and every criterion and comparison passed; 1 when
one failed or the run failed or diverged; 2 on bad input, reported as one line on stderr.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Callable

from quadfmu import __version__, api, bench, counterparts, slotmatch
from quadfmu.interop import hostenv, masters, ssp
from quadfmu.interop.compliance import command as compliance
from quadfmu.orchestrator import command as engine
from quadfmu.orchestrator.command import EXIT_BAD_INPUT, EXIT_FAILED, EXIT_OK, Command, model_resolver
from quadfmu.orchestrator.sweep import command as sweep
from quadfmu.report import calibrate, comparisons, every_master, sim_to_real


# The application's context, shared with the Python API (quadfmu.api): where the scenarios
# are, and the FMUs the builder makes (or their slave classes).
scenarios_dir, built_fmus, slave_classes = api.scenarios_dir, api.built_fmus, api.slave_classes


def _bad_input_is_one_line(handler: Callable[[argparse.Namespace], int]) -> Callable[[argparse.Namespace], int]:
    """A handler that calls the API: its InputError is the one line on stderr, exit code 2."""
    def run(args: argparse.Namespace) -> int:
        try:
            return handler(args)
        except api.InputError as e:
            print(str(e), file=sys.stderr)
            return EXIT_BAD_INPUT
    return run


@_bad_input_is_one_line
def _run(args: argparse.Namespace) -> int:
    scenario = api.load_scenario(args.scenario)
    out_dir = args.out if args.out is not None else Path("out") / scenario.name
    result = api.run(scenario, in_process=args.in_process, out=out_dir, algorithm=args.algorithm,
                     variants=args.variant, plots=not args.no_plots, fmu_dir=args.fmu_dir)
    print(result.summary())
    print(f"results in {out_dir}")
    if result.bad_input:
        print(result.bad_input_line, file=sys.stderr)
        return EXIT_BAD_INPUT
    return EXIT_OK if result.passed else EXIT_FAILED


@_bad_input_is_one_line
def _build(args: argparse.Namespace) -> int:
    built = api.build(args.out, pure=args.pure, standalone=args.standalone)
    width = max((len(n) for n in built), default=0)
    for name, path in built.items():
        print(f"{name:<{width}}  {path}")
    return EXIT_OK


def _configure_build(p: argparse.ArgumentParser) -> None:
    p.add_argument("--out", type=Path, required=True, help="folder for the .fmu files")
    p.add_argument("--pure", action="store_true",
                   help="leave the compiled models out: the FMUs carry the Python source only")
    p.add_argument("--standalone", action="store_true",
                   help="each FMU carries this CPython's runtime (libpython, the standard-library "
                        "modules it needs), so a host machine needs no Python (docs/standalone.md)")


def _resolver(args):
    return model_resolver(args, built_fmus, slave_classes)


def _sweep(args: argparse.Namespace) -> int:
    def execute():
        scenario = api.load_scenario(args.scenario)
        if args.out is None:           # known before the runs: an interrupted sweep names it
            args.out = sweep.default_out(scenario)
        return api.sweep(scenario, grid=args.grid, sample=args.sample, samples=args.samples,
                         seed=args.seed, tie=args.tie, workers=args.workers, dask=args.dask,
                         out=args.out, resume=args.resume, overwrite=args.overwrite,
                         plots=not args.no_plots, algorithm=args.algorithm, fmu_dir=args.fmu_dir,
                         map=args.map, color=args.color, progress=True, echo=print).result
    return sweep.run(args, None, execute=execute, one_line=(api.InputError,))


#: the FMUs whose compliance runs replay a scenario's inputs by default: QuadController predicts
#: the plant's response to its own commands, which inputs that ignore them contradict
CLOSED_LOOP = {"QuadController": "lemniscate"}

COMMANDS: dict[str, Command] = {
    "run": Command("run a scenario and write its results", engine.configure_run, _run),
    "sweep": Command("run a scenario over a design of parameter values (grid and random axes)",
                     sweep.configure, _sweep),
    "list": Command("list the available scenarios", lambda p: None,
                    lambda a: engine.list_command(a, scenarios_dir())),
    "build": Command("build all FMUs into a folder", _configure_build, _build),
    "bench": Command("time a scenario through the FMUs and in-process", bench.configure,
                     lambda a: bench.command(a, scenarios_dir())),
    "report": Command("run the comparison scenarios and write the results section (docs/results.md)",
                      comparisons.configure,
                      lambda a: comparisons.generate(a, _resolver(a), scenarios_dir())),
    "sim-to-real": Command("fly the AR.Drone experiment with each effect alone and all together: "
                           "the sim-to-real table (docs/sim-to-real.md)", sim_to_real.configure,
                           lambda a: sim_to_real.generate(a, _resolver(a), scenarios_dir())),
    "calibrate": Command("fit a scenario's unmeasured parameter to the published results it is "
                         "calibrated on (default: the AR.Drone drag on Table 2 x/y)", calibrate.configure,
                         lambda a: calibrate.generate(a, _resolver(a), scenarios_dir())),
    "every-master": Command("fly the paper's scenarios under Gauss-Seidel and Jacobi, against the paper's "
                            "loop, on every engine, and with late measurements (docs/every-master.md)",
                            every_master.configure,
                            lambda a: every_master.generate(a, built_fmus, slave_classes, scenarios_dir())),
    "check": Command("FMI 2.0 compliance checks of FMUs", compliance.configure,
                     lambda a: compliance.command(a, built_fmus, scenarios_dir(), CLOSED_LOOP)),
    "masters": Command("compare a scenario on libcosim, Ecos, the FMU Container and OMSimulator with our runs",
                       lambda p: masters.configure(p, "lemniscate"),
                       lambda a: masters.command(a, api.application_models, scenarios_dir())),
    "export-ssp": Command("write a scenario's system as an SSP 1.0 archive", ssp.configure,
                          lambda a: ssp.command(a, lambda: api.application_models(standalone=a.standalone),
                                                scenarios_dir())),
    "host-env": Command("print the environment a non-Python FMI host needs for these FMUs",
                        hostenv.configure, hostenv.command),
    "slot": Command("match a foreign FMU's variables to a slot of the loop (plant, position, attitude, "
                    "controller, reference, sequencer): what matches, what is missing, what needs the "
                    "conventions adapter; --write: the scenario that flies it", slotmatch.configure,
                    lambda a: slotmatch.command(a, scenarios_dir())),
    "counterparts": Command("build the native C counterparts (a plant and an attitude controller in other "
                            "tools' conventions) into a folder; --compare: their agreement with quadfmu's",
                            counterparts.configure, counterparts.command),
}


def build_parser() -> argparse.ArgumentParser:
    parser = engine.build_parser("quadfmu", "Run the quadfmu FMUs: scenarios, checks, other masters.",
                                 COMMANDS)
    parser.add_argument("--version", action="version", version=f"quadfmu {__version__}")
    return parser


def main(argv: list[str] | None = None) -> int:
    return engine.dispatch(build_parser(), argv, "quadfmu")


if __name__ == "__main__":   # pragma: no cover
    sys.exit(main())
