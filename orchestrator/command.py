"""The engine's command-line pieces: the options of ``run``, its bad-input line and ``list``
for any FMUs, and the dispatch that turns a command's outcome into an exit code.

The pieces know no FMU: an application (``quadfmu.cli``) gives them where its scenarios
live and how model names resolve (to .fmu files, or to slave classes for in-process runs).

Exit codes: 0 when a run completed and every criterion and comparison passed; 1 when one
failed or the run failed or diverged; 2 on bad input (scenario errors, an FMU refusing its
parameters at initialization, missing files, a bad option), reported as one line on stderr.
"""
from __future__ import annotations

import argparse
import os
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Iterator, Mapping

from .reader import read_scenario_data
from .schema import ScenarioError

__all__ = ["Command", "UsageError", "LazyModels", "fmu_dir_models", "find_scenarios",
           "resolve_scenario_path", "add_model_options", "model_resolver", "models", "configure_run",
           "bad_input_line", "list_command", "dispatch", "EXIT_OK", "EXIT_FAILED", "EXIT_BAD_INPUT"]

EXIT_OK, EXIT_FAILED, EXIT_BAD_INPUT, EXIT_INTERRUPTED = 0, 1, 2, 130


class UsageError(Exception):
    """Bad input detected by a command: printed as one line, exit code 2."""


@dataclass(frozen=True)
class Command:
    help: str
    configure: Callable[[argparse.ArgumentParser], None]
    handler: Callable[[argparse.Namespace], int]


class LazyModels(Mapping):
    """Model name -> .fmu path or class, asking ``load`` (a builder, say) only when first needed."""

    def __init__(self, load: Callable[[], Mapping[str, Any]]):
        self._load = load
        self._models: Mapping[str, Any] | None = None

    def _get(self) -> Mapping[str, Any]:
        if self._models is None:
            models = self._load()
            # a mapping is kept as it is (it may itself resolve some names only when asked)
            self._models = models if isinstance(models, Mapping) else dict(models)
        return self._models

    def __getitem__(self, name: str) -> Any:
        return self._get()[name]

    def __iter__(self) -> Iterator[str]:
        return iter(self._get())

    def __len__(self) -> int:
        return len(self._get())


def fmu_dir_models(directory: Path) -> dict[str, Path]:
    """Model name -> .fmu file of every FMU in a folder."""
    if not directory.is_dir():
        raise UsageError(f"{directory}: FMU folder not found")
    return {p.stem: p for p in sorted(directory.glob("*.fmu"))}


def find_scenarios(folder) -> list[Any]:
    """The scenario files (``*.toml``) of a folder, by name."""
    return sorted((p for p in folder.iterdir() if p.name.endswith(".toml")), key=lambda p: p.name)


def resolve_scenario_path(arg: str, folder=None) -> Path:
    """The scenario file ``arg`` names: by its name (``lemniscate``, no folder and no
    ``.toml``) a scenario of ``folder`` (an application's shipped scenarios) when it has one,
    else the path ``arg``, whatever folder the command runs in."""
    p = Path(arg)
    if folder is not None and p.suffix != ".toml" and p.name == arg:
        cand = folder / f"{arg}.toml"
        if cand.is_file():
            return Path(str(cand))
    return p


def add_model_options(p: argparse.ArgumentParser) -> None:
    """--algorithm, --fmu-dir and --in-process: how the scenarios' FMUs are run."""
    p.add_argument("--algorithm", choices=("gauss-seidel", "jacobi"), default=None,
                   help="override the co-simulation algorithm of the scenario")
    p.add_argument("--fmu-dir", type=Path, default=None,
                   help="take FMUs by model name from DIR/<name>.fmu instead of building them")
    p.add_argument("--in-process", action="store_true",
                   help="run the pythonfmu slave classes directly in Python instead of the FMUs")


def model_resolver(args: argparse.Namespace, fmus: Callable[[], Mapping[str, Any]],
                   classes: Callable[[], Mapping[str, Any]]) -> Mapping[str, Any]:
    """What the options of :func:`add_model_options` ask for (see :func:`models`)."""
    return models(getattr(args, "in_process", False), getattr(args, "fmu_dir", None), fmus, classes)


def models(in_process: bool, fmu_dir, fmus: Callable[[], Mapping[str, Any]],
           classes: Callable[[], Mapping[str, Any]]) -> Mapping[str, Any]:
    """How model names resolve: to the FMUs of the folder ``fmu_dir``, to the application's
    FMUs (``fmus()``, asked when first needed), or with ``in_process`` to its slave classes."""
    if in_process:
        if fmu_dir is not None:
            raise UsageError("--in-process and --fmu-dir exclude each other")
        return LazyModels(classes)
    if fmu_dir is not None:
        return fmu_dir_models(Path(fmu_dir))
    return LazyModels(fmus)


# --------------------------------------------------------------------------- run, list


def configure_run(p: argparse.ArgumentParser) -> None:
    p.add_argument("scenario", help="scenario file (or the name of a listed scenario)")
    p.add_argument("--out", type=Path, default=None, help="output folder (default: out/<scenario name>)")
    add_model_options(p)
    p.add_argument("--variant", action="append", default=None, metavar="NAME",
                   help="run only this variant (repeatable)")
    p.add_argument("--no-plots", action="store_true", help="do not write the PNG plots")


def bad_input_line(scenario, result) -> str | None:
    """The one line ``run`` prints when an FMU refused its parameters (the first such run
    of a result, naming the scenario file and the FMU), or None when none did."""
    if not result.bad_input:
        return None
    r = next(r for r in result.runs.values() if r.bad_input)
    fmu = r.failure.get("fmu")
    key = f"fmus.{fmu}" if fmu in scenario.fmus else "fmus"
    where = f" (variant {r.variant!r})" if r.variant else ""
    return f"{scenario.file}: {key}: {r.message}{where}"


def list_command(args: argparse.Namespace, scenarios) -> int:
    """``list``: the scenarios of a folder, one line each with its description."""
    items = find_scenarios(scenarios)
    if not items:
        print("no scenarios found")
        return EXIT_OK
    width = max(len(p.name[:-5]) for p in items)
    for p in items:
        try:
            data = read_scenario_data(p, p.name)
            desc = data.get("scenario", {}).get("description", "")
            desc = " ".join(str(desc).split())
        except (ScenarioError, AttributeError) as e:
            desc = f"(unreadable: {' '.join(str(e).split())})"
        print(f"{p.name[:-5]:<{width}}  {desc}")
    return EXIT_OK


# --------------------------------------------------------------------------- dispatch


def build_parser(prog: str, description: str, commands: Mapping[str, Command]) -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog=prog, description=description)
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    sub.required = True
    for name, cmd in commands.items():
        p = sub.add_parser(name, help=cmd.help, description=cmd.help)
        cmd.configure(p)
        p.set_defaults(_handler=cmd.handler)
    return parser


def dispatch(parser: argparse.ArgumentParser, argv: list[str] | None = None, prog: str = "quadfmu") -> int:
    """Parse ``argv`` and run its command; bad input is one line on stderr and exit code 2."""
    args = parser.parse_args(argv)
    try:
        return int(args._handler(args))
    except ScenarioError as e:
        print(str(e), file=sys.stderr)
        return EXIT_BAD_INPUT
    except UsageError as e:
        print(f"{prog}: {e}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except BrokenPipeError:              # `quadfmu list | head`: the reader left, nothing to say
        try:
            os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        except OSError:
            pass
        return EXIT_OK
    except OSError as e:
        where = f"{e.filename}: " if getattr(e, "filename", None) else ""
        print(f"{prog}: {where}{e.strerror or e}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        print(f"{prog}: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
