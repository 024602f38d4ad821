"""The ``quadfmu`` command line. Every command is listed here, explicitly; each one's work
is done by the package named beside it, which this module hands the application's
context: where the scenarios are, and the FMUs the builder makes (or their slave classes).

    quadfmu run SCENARIO [--out DIR] [--algorithm gauss-seidel|jacobi] [--fmu-dir DIR]
                         [--in-process] [--variant NAME ...] [--no-plots]
    quadfmu sweep SCENARIO [--grid NAME=VALUES ...] [--sample NAME=DIST ...] [--samples N]
                           [--workers N] [--dask ADDRESS|local] [--out DIR] [--resume] ...
    quadfmu list | build --out DIR | bench [--sweep] | report | sim-to-real | check | masters
            | export-ssp | host-env

Exit codes: 0 when the run completed and every criterion and comparison passed; 1 when
one failed or the run failed or diverged; 2 on bad input, reported as one line on stderr.
"""
from __future__ import annotations

import argparse
import importlib
import sys
from pathlib import Path

from quadfmu import __version__, bench
from quadfmu.interop import hostenv, masters, ssp
from quadfmu.interop.compliance import command as compliance
from quadfmu.orchestrator import command as engine
from quadfmu.orchestrator.command import EXIT_OK, Command, UsageError, model_resolver, resolve_scenario_path
from quadfmu.orchestrator.sweep import command as sweep
from quadfmu.report import comparisons, sim_to_real


def scenarios_dir():
    """./scenarios when it exists (a clone of the repository), else the installed ones."""
    local = Path("scenarios")
    if local.is_dir():
        return local
    from importlib import resources
    return resources.files("quadfmu.scenarios")


def _builder():
    """quadfmu.fmus.build, imported when a command first needs FMUs."""
    return importlib.import_module("quadfmu.fmus.build")


def built_fmus(standalone: bool = False):
    """Model name -> .fmu path of the quadfmu FMUs, built once per content (cached), with
    their own Python runtime if ``standalone``. The FMUs run the models they carry (under
    their build's package name); this process's own model modules, for what it runs
    in-process, are the compiled ones when present."""
    b = _builder()
    fmus = _standalone_build(lambda: b.ensure_built(standalone=True)) if standalone else b.ensure_built()
    b.use_compiled_models()
    return fmus


def slave_classes():
    """Model name -> slave class, for in-process runs (compiled models when present)."""
    b = _builder()
    b.use_compiled_models()
    return b.slave_classes()


def _standalone_build(build):
    """Run a build; a standalone runtime that cannot be built here is a usage error (one line)."""
    from quadfmu.fmus.loader.runtime import RuntimeUnavailable
    try:
        return build()
    except RuntimeUnavailable as e:
        raise UsageError(str(e)) from None


def _build(args: argparse.Namespace) -> int:
    extra = {"standalone": True} if args.standalone else {}
    built = _standalone_build(lambda: _builder().build_all(args.out, pure=args.pure, **extra))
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
    args.scenario = str(resolve_scenario_path(args.scenario, scenarios_dir()))
    # every worker process runs the build of the models this process runs: the compiled one
    # when this process could take it (a fresh worker process takes it only when asked)
    b = _builder()
    compiled = b.use_compiled_models() == "compiled"
    return sweep.run(args, _resolver, worker_init=b.use_compiled_models if compiled else None)


COMMANDS: dict[str, Command] = {
    "run": Command("run a scenario and write its results", engine.configure_run,
                   lambda a: engine.run_command(a, _resolver(a), scenarios_dir())),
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
    "check": Command("FMI 2.0 compliance checks of FMUs", compliance.configure,
                     lambda a: compliance.command(a, built_fmus, scenarios_dir())),
    "masters": Command("compare a scenario on libcosim, Ecos and the FMU Container with our runs",
                       lambda p: masters.configure(p, "lemniscate-jacobi"),   # the engines' algorithm
                       lambda a: masters.command(a, built_fmus, scenarios_dir())),
    "export-ssp": Command("write a scenario's system as an SSP 1.0 archive", ssp.configure,
                          lambda a: ssp.command(a, lambda: built_fmus(standalone=a.standalone),
                                                scenarios_dir())),
    "host-env": Command("print the environment a non-Python FMI host needs for these FMUs",
                        hostenv.configure, hostenv.command),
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
