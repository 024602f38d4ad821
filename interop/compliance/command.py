"""``quadfmu check``: the command line of the compliance checks."""
from __future__ import annotations

import argparse
import importlib
import json
from pathlib import Path
from typing import Sequence

from quadfmu.orchestrator.command import UsageError, resolve_scenario_path

from .config import ALL_CHECKS, CHECKS, DEFAULT_FUZZ_EXAMPLES, DEFAULT_STEPS, EXTRA_CHECKS, WORKER_TIMEOUT_S
from .stimuli import stimuli_for_scenario
from .suite import format_results, run_checks

#: check -> (the module it imports, the distribution that brings it): the check extra
TOOLS = {"fmutool-check": ("fmu_manipulation_toolbox", "fmu-manipulation-toolbox"),
         "fuzz": ("hypothesis", "hypothesis")}
INSTALL_TOOLS = "pip install 'quadfmu[check]'"


def missing_tools(checks: Sequence[str]) -> dict[str, str]:
    """Check -> distribution, for each of ``checks`` whose tool does not import here."""
    missing = {}
    for c in checks:
        if c in TOOLS:
            module, distribution = TOOLS[c]
            try:
                importlib.import_module(module)
            except ImportError:
                missing[c] = distribution
    return missing


def configure(p: argparse.ArgumentParser) -> None:
    p.add_argument("fmus", nargs="*", metavar="FMU",
                   help="an .fmu file or a model name of the FMU builder (default: every built FMU)")
    p.add_argument("--scenario", default=None,
                   help="replay the inputs of this scenario's instances (a Jacobi run) into the FMUs")
    p.add_argument("--variant", default=None, help="the scenario variant to replay")
    p.add_argument("--steps", type=int, default=DEFAULT_STEPS,
                   help=f"communication steps of each run (default {DEFAULT_STEPS})")
    p.add_argument("--checks", default=",".join(CHECKS),
                   help="comma-separated checks (default: %(default)s; extra: "
                        + ", ".join(EXTRA_CHECKS) + ")")
    p.add_argument("--fuzz-examples", type=int, default=DEFAULT_FUZZ_EXAMPLES,
                   help="call sequences generated per FMU by the fuzz check")
    p.add_argument("--jobs", type=int, default=None, help="checks run in parallel")
    p.add_argument("--timeout", type=float, default=WORKER_TIMEOUT_S,
                   help="seconds after which a check's host process counts as hung")
    p.add_argument("--json", type=Path, default=None, help="also write the results to this file")


def _resolve_fmus(args_fmus: Sequence[str], fmus) -> dict[str, Path]:
    """Label -> .fmu path of each argument (a file, or a model name of ``fmus()``); all of
    ``fmus()`` without arguments."""
    built = None
    out: dict[str, Path] = {}
    for a in args_fmus:
        p = Path(a)
        if a.lower().endswith(".fmu") or p.exists():
            if not p.is_file():
                raise UsageError(f"{a}: FMU file not found")
            out[p.stem if p.stem not in out else str(p)] = p
            continue
        if built is None:
            built = fmus()
        if a not in built:
            raise UsageError(f"unknown FMU model {a!r} (known: {', '.join(sorted(built))})")
        out[a] = Path(built[a])
    if not args_fmus:
        out = {k: Path(v) for k, v in fmus().items()}
    return out


def command(args: argparse.Namespace, fmus, scenarios=None, closed_loop=None) -> int:
    """``check``: ``fmus()`` gives the model name -> .fmu path of the application.
    ``closed_loop`` maps a model name to the scenario whose inputs its runs replay when no
    ``--scenario`` is given: a unit whose outputs predict a plant's response to them (a
    controller that computes ahead) is only defined with a plant in the loop, not for inputs
    that ignore its outputs."""

    checks = [c.strip() for c in args.checks.split(",") if c.strip()]
    bad = [c for c in checks if c not in ALL_CHECKS]
    if bad:
        raise UsageError(f"unknown check(s) {', '.join(bad)} (known: {', '.join(ALL_CHECKS)})")
    if args.steps < 2:
        raise UsageError("--steps must be at least 2")
    missing = missing_tools(checks)
    if missing:
        needs = ", ".join(f"{c} needs {d}" for c, d in missing.items())
        others = ",".join(c for c in checks if c not in missing) or "lifecycle"
        raise UsageError(f"{needs} (not installed): {INSTALL_TOOLS}, or leave "
                         f"{'it' if len(missing) == 1 else 'them'} out with --checks {others}")
    paths = _resolve_fmus(args.fmus, fmus)
    if args.scenario:
        stimuli = stimuli_for_scenario(paths, resolve_scenario_path(args.scenario, scenarios), args.variant,
                                       args.steps, fmus)
    else:
        stimuli = {}
        for model, scenario in (closed_loop or {}).items():
            mine = {label: p for label, p in paths.items() if label == model}
            if mine:
                stimuli.update(stimuli_for_scenario(mine, resolve_scenario_path(scenario, scenarios), None,
                                                    args.steps, fmus))
    results = run_checks(paths, checks, stimuli, n_steps=args.steps, fuzz_examples=args.fuzz_examples,
                         jobs=args.jobs, timeout=args.timeout)
    print(format_results(results))
    failed = [r for r in results if r.status == "fail"]
    counts = {s: sum(r.status == s for r in results) for s in ("pass", "fail", "skip")}
    print(f"{len(paths)} FMU(s), {len(results)} checks: {counts['pass']} passed, "
          f"{counts['fail']} failed, {counts['skip']} skipped")
    if args.json is not None:
        args.json.write_text(json.dumps([r.as_dict() for r in results], indent=1))
    return 1 if failed else 0
