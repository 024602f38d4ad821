"""The ``quadfmu`` command line.

    quadfmu run SCENARIO [--out DIR] [--algorithm gauss-seidel|jacobi] [--fmu-dir DIR]
                         [--in-process] [--variant NAME ...] [--no-plots]
    quadfmu list
    quadfmu build --out DIR

Exit codes: 0 when the run completed and every criterion and comparison passed;
1 when one failed or the run failed or diverged; 2 on bad input (scenario errors,
an FMU refusing its parameters at initialization, missing files). Bad input is
reported as one line on stderr.

Subcommands live in :data:`COMMANDS` (name -> :class:`Command`); another module adds
one with :func:`register_command` before calling :func:`main`, or by listing itself
in :data:`PLUGIN_MODULES` (each such module's ``register(commands)`` is called when the
parser is built; a module that cannot be imported is skipped).
"""
from __future__ import annotations

import argparse
import importlib
import sys
try:
    import tomllib
except ModuleNotFoundError:      # Python 3.10
    import tomli as tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Iterator, Mapping

from .scenario import ScenarioError

__all__ = ["main", "build_parser", "register_command", "Command", "COMMANDS", "UsageError",
           "PLUGIN_MODULES", "find_scenarios", "resolve_scenario_path"]

EXIT_OK, EXIT_FAILED, EXIT_BAD_INPUT = 0, 1, 2


class UsageError(Exception):
    """Bad input detected by a command: printed as one line, exit code 2."""


@dataclass
class Command:
    help: str
    configure: Callable[[argparse.ArgumentParser], None]
    handler: Callable[[argparse.Namespace], int]


COMMANDS: dict[str, Command] = {}
PLUGIN_MODULES: list[str] = ["quadfmu.orchestrator.bench", "quadfmu.results.report",
                             "quadfmu.orchestrator.check", "quadfmu.orchestrator.ssp",
                             "quadfmu.orchestrator.hostenv", "quadfmu.orchestrator.masters"]


def register_command(name: str, help: str, configure: Callable[[argparse.ArgumentParser], None],
                     handler: Callable[[argparse.Namespace], int]) -> None:
    COMMANDS[name] = Command(help, configure, handler)


# --------------------------------------------------------------------------- helpers


def _build_module():
    try:
        return importlib.import_module("quadfmu.fmus.build")
    except ImportError as e:
        raise UsageError(f"the FMU builder quadfmu.fmus.build is not available ({e})") from None


class LazyModels(Mapping):
    """Model name -> .fmu path or class, asking the builder only when first needed."""

    def __init__(self, load: Callable[[], Mapping[str, Any]]):
        self._load = load
        self._models: Mapping[str, Any] | None = None

    def _get(self) -> Mapping[str, Any]:
        if self._models is None:
            self._models = dict(self._load())
        return self._models

    def __getitem__(self, name: str) -> Any:
        return self._get()[name]

    def __iter__(self) -> Iterator[str]:
        return iter(self._get())

    def __len__(self) -> int:
        return len(self._get())


def fmu_dir_models(directory: Path) -> dict[str, Path]:
    if not directory.is_dir():
        raise UsageError(f"{directory}: FMU folder not found")
    return {p.stem: p for p in sorted(directory.glob("*.fmu"))}


def scenarios_dir() -> Path | Any:
    local = Path("scenarios")
    if local.is_dir():
        return local
    from importlib import resources
    return resources.files("quadfmu.scenarios")


def find_scenarios() -> list[Any]:
    d = scenarios_dir()
    return sorted((p for p in d.iterdir() if p.name.endswith(".toml")), key=lambda p: p.name)


def resolve_scenario_path(arg: str) -> Path:
    """A path, or the name of a scenario in ./scenarios or the installed package."""
    p = Path(arg)
    if p.is_file() or p.suffix == ".toml" or "/" in arg:
        return p
    d = scenarios_dir()
    cand = d / f"{arg}.toml"
    if cand.is_file():
        return Path(str(cand))
    return p


# --------------------------------------------------------------------------- commands


def add_model_options(p: argparse.ArgumentParser) -> None:
    """--algorithm, --fmu-dir and --in-process: how the scenarios' FMUs are run."""
    p.add_argument("--algorithm", choices=("gauss-seidel", "jacobi"), default=None,
                   help="override the co-simulation algorithm of the scenario")
    p.add_argument("--fmu-dir", type=Path, default=None,
                   help="take FMUs by model name from DIR/<name>.fmu instead of building them")
    p.add_argument("--in-process", action="store_true",
                   help="run the pythonfmu slave classes directly in Python instead of the FMUs")


def _configure_run(p: argparse.ArgumentParser) -> None:
    p.add_argument("scenario", help="scenario file (or the name of a listed scenario)")
    p.add_argument("--out", type=Path, default=None, help="output folder (default: out/<scenario name>)")
    add_model_options(p)
    p.add_argument("--variant", action="append", default=None, metavar="NAME",
                   help="run only this variant (repeatable)")
    p.add_argument("--no-plots", action="store_true", help="do not write the PNG plots")


def _run(args: argparse.Namespace) -> int:
    from . import report
    from .master import run_scenario
    from .scenario import load_scenario

    path = resolve_scenario_path(args.scenario)
    scenario = load_scenario(path)
    if args.in_process:
        if args.fmu_dir is not None:
            raise UsageError("--in-process and --fmu-dir exclude each other")
        resolver: Mapping[str, Any] = LazyModels(lambda: _build_module().slave_classes())
    elif args.fmu_dir is not None:
        resolver = fmu_dir_models(args.fmu_dir)
    else:
        resolver = LazyModels(lambda: _build_module().ensure_built())
    out_dir = args.out if args.out is not None else Path("out") / scenario.name
    result = run_scenario(scenario, resolver=resolver, out_dir=out_dir, algorithm=args.algorithm,
                          in_process=args.in_process, variants=args.variant,
                          plots=not args.no_plots)
    print(report.format_summary(scenario, result))
    print(f"results in {out_dir}")
    if result.bad_input:
        runs = result.variants.values() if hasattr(result, "variants") else [result]
        r = next(r for r in runs if r.bad_input)
        fmu = r.failure.get("fmu")
        key = f"fmus.{fmu}" if fmu in scenario.fmus else "fmus"
        where = f" (variant {r.variant!r})" if r.variant else ""
        print(f"{scenario.file}: {key}: {r.message}{where}", file=sys.stderr)
        return EXIT_BAD_INPUT
    return EXIT_OK if result.passed else EXIT_FAILED


def _configure_list(p: argparse.ArgumentParser) -> None:
    pass


def _list(args: argparse.Namespace) -> int:
    items = find_scenarios()
    if not items:
        print("no scenarios found")
        return EXIT_OK
    width = max(len(p.name[:-5]) for p in items)
    for p in items:
        try:
            data = tomllib.loads(p.read_text(encoding="utf-8"))
            desc = data.get("scenario", {}).get("description", "")
            desc = " ".join(str(desc).split())
        except (OSError, tomllib.TOMLDecodeError, UnicodeDecodeError, AttributeError) as e:
            desc = f"(unreadable: {' '.join(str(e).split())})"
        print(f"{p.name[:-5]:<{width}}  {desc}")
    return EXIT_OK


def _configure_build(p: argparse.ArgumentParser) -> None:
    p.add_argument("--out", type=Path, required=True, help="folder for the .fmu files")


def _build(args: argparse.Namespace) -> int:
    built = _build_module().build_all(args.out)
    width = max((len(n) for n in built), default=0)
    for name, path in built.items():
        print(f"{name:<{width}}  {path}")
    return EXIT_OK


def _sweep_resolver(args: argparse.Namespace) -> Mapping[str, Any]:
    if args.fmu_dir is not None:
        return fmu_dir_models(args.fmu_dir)
    return LazyModels(lambda: _build_module().ensure_built())


def _configure_sweep(p: argparse.ArgumentParser) -> None:
    from .sweep import command
    command.configure(p)


def _sweep(args: argparse.Namespace) -> int:
    from .sweep import command
    args.scenario = str(resolve_scenario_path(args.scenario))
    return command.run(args, _sweep_resolver)


register_command("run", "run a scenario and write its results", _configure_run, _run)
register_command("sweep", "run a scenario over a design of parameter values", _configure_sweep, _sweep)
register_command("list", "list the available scenarios", _configure_list, _list)
register_command("build", "build all FMUs into a folder", _configure_build, _build)


# --------------------------------------------------------------------------- main


def build_parser(commands: Mapping[str, Command] | None = None) -> argparse.ArgumentParser:
    for mod in PLUGIN_MODULES:
        try:
            importlib.import_module(mod).register(COMMANDS)
        except ImportError:
            pass
    commands = COMMANDS if commands is None else commands
    parser = argparse.ArgumentParser(prog="quadfmu", description="Run FMI co-simulation scenarios.")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    sub.required = True
    for name, cmd in commands.items():
        p = sub.add_parser(name, help=cmd.help, description=cmd.help)
        cmd.configure(p)
        p.set_defaults(_handler=cmd.handler)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args._handler(args))
    except ScenarioError as e:
        print(str(e), file=sys.stderr)
        return EXIT_BAD_INPUT
    except UsageError as e:
        print(f"quadfmu: {e}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except OSError as e:
        where = f"{e.filename}: " if getattr(e, "filename", None) else ""
        print(f"quadfmu: {where}{e.strerror or e}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        print("quadfmu: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":   # pragma: no cover
    sys.exit(main())
