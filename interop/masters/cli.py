"""``quadfmu masters``: its options (:func:`configure`) and the command (:func:`command`),
which checks them, runs :func:`~quadfmu.interop.masters.comparison.agreement_report` and
prints :mod:`~quadfmu.interop.masters.report`'s tables."""
from __future__ import annotations

import math

from . import report
from .comparison import agreement_report
from .engines import ENGINES


def configure(p, default_scenario: str | None = None) -> None:
    """The ``masters`` options; without ``default_scenario`` the scenario must be given."""
    if default_scenario is None:
        p.add_argument("scenario", help="scenario file or name")
    else:
        p.add_argument("scenario", nargs="?", default=default_scenario,
                       help=f"scenario file or name (default: {default_scenario})")
    p.add_argument("--ssp", action="store_true",
                   help="also run each engine from the archive export-ssp writes, loaded by the "
                        "engine with nothing applied, and evaluate the scenario's criteria there")
    p.add_argument("--engines", default=",".join(ENGINES),
                   help="comma-separated engines (default: %(default)s)")
    p.add_argument("--algorithms", default="jacobi,gauss-seidel",
                   help="comma-separated algorithms to compare (default: %(default)s)")
    p.add_argument("--variant", default=None,
                   help="the variant to run, for a scenario that has variants (default: its first)")
    p.add_argument("--step-size", type=float, default=None,
                   help="run the scenario at this step instead of its own (e.g. 0.005 for Jacobi "
                        "coupling, which is unstable at the paper's 100 Hz)")
    p.add_argument("--markdown", action="store_true", help="print Markdown tables")


def command(args, fmus, scenarios=None) -> int:
    """``masters``: ``fmus()`` gives the model name -> .fmu path of the application."""
    from quadfmu.orchestrator import read_scenario
    from quadfmu.orchestrator.command import UsageError, resolve_scenario_path

    engines = [e.strip() for e in args.engines.split(",") if e.strip()]
    algorithms = [a.strip() for a in args.algorithms.split(",") if a.strip()]
    for e in engines:
        if e not in ENGINES:
            raise UsageError(f"--engines: unknown engine {e!r} (one of {', '.join(ENGINES)})")
    for a in algorithms:
        if a not in ("jacobi", "gauss-seidel"):
            raise UsageError(f"--algorithms: unknown algorithm {a!r} (jacobi or gauss-seidel)")
    path = resolve_scenario_path(args.scenario, scenarios)
    sc = read_scenario(path)
    if args.variant is not None and args.variant not in sc.variants:
        raise UsageError(f"{path}: unknown variant {args.variant!r}"
                         + (f" (one of {', '.join(sc.variants)})" if sc.variants else " (it has none)"))
    if args.step_size is not None and not (math.isfinite(args.step_size) and args.step_size > 0):
        raise UsageError(f"--step-size: must be a positive number, got {args.step_size}")
    rep = agreement_report(sc, fmus(), engines=engines, ssp=args.ssp, algorithms=algorithms,
                           variant=args.variant, step_size=args.step_size)
    for line in report.header_lines(rep, path.name):
        print(line)
    if not rep["columns"]:
        return 1
    lines, worst = report.agreement_lines(rep, args.markdown)
    criteria, failed = report.criteria_lines(rep, args.markdown)
    for line in lines + criteria:
        print(line)
    return 0 if worst <= 1e-9 and not failed and not rep["failed"] and not rep["engine_failed"] else 1
