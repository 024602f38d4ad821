"""``quadfmu calibrate``: fit one unmeasured parameter of a scenario to the published results
it is calibrated on, by least squares, and say how sharp the fit is.

    quadfmu calibrate [SCENARIO] [--parameter FMU.VAR ...] [--range LO:HI] [--grid N]
                      [--tol T] [--in-process | --fmu-dir DIR]

The targets are the scenario's ``[[claims]]`` with ``role = "calibration"``: each names a
metric (and optionally one component) and the published value. The parameters given with
``--parameter`` (repeatable) all take the one value being fitted, theta. Every evaluation
flies the scenario once with theta set; the residuals are r_i(theta) = simulated_i - paper_i,
and the fit minimises S(theta) = sum r_i^2: a grid of ``--grid`` points over ``--range``,
then a golden-section search in the bracket of the best grid point down to ``--tol``.

Printed: the fitted theta, each target's simulated value, residual and ratio, the RMS
residual; the sensitivities J_i = d simulated_i / d theta by central differences at the fit;
the curvature of S there (2 J^T J, the Gauss-Newton form), the linearised standard error
se = sqrt(S / (n - p) / J^T J) with n targets and p = 1 and its 95 % interval (Student t
with n - p degrees of freedom; 1 and 2 exactly, a normal quantile beyond, said so); and the
theta interval over which the RMS residual stays within 1 mm of its minimum. With two
targets and one parameter there is one degree of freedom: the interval says how far the
two targets disagree with each other about theta.

Defaults: the scenario ``ardrone-experiment``, whose x/y RMSE over the steady state are
calibrated on Table 2 of the paper, and the linear drag of the x and y body axes with the
wind's drag coefficients of the same axes (the same physical coefficient,
plant/wind.py's ``k_drag``): ``plant.drag_x``, ``plant.drag_y``, ``wind.k_drag_x``,
``wind.k_drag_y``, fitted over 0.05 to 0.8 1/s.

Exit code 0 when the fit was made, 1 when a run failed or the minimum lies on the edge of
the range, 2 on bad input (one line).
"""
from __future__ import annotations

import argparse
import math
from pathlib import Path
from typing import Callable, Sequence

SCENARIO = "ardrone-experiment"
PARAMETERS = ("plant.drag_x", "plant.drag_y", "wind.k_drag_x", "wind.k_drag_y")
RANGE = (0.05, 0.8)
GOLDEN = (math.sqrt(5.0) - 1.0) / 2.0


class CalibrationError(Exception):
    """A run of the calibration failed (its message says which theta and why)."""


def targets(scenario) -> list[tuple[str, str, int | None, float]]:
    """(claim name, metric, component, published value) of every calibration claim."""
    out = []
    for c in scenario.claims:
        if c.role != "calibration":
            continue
        values = c.paper if isinstance(c.paper, list) else [c.paper]
        if c.component is not None or len(values) == 1:
            out.append((c.name, c.metric, c.component, float(values[0])))
        else:
            out += [(f"{c.name} [{i}]", c.metric, i, float(v)) for i, v in enumerate(values)]
    return out


def golden_section(f: Callable[[float], float], a: float, b: float, tol: float) -> float:
    """The minimiser of a unimodal ``f`` on [a, b] to within ``tol``."""
    c, d = b - GOLDEN * (b - a), a + GOLDEN * (b - a)
    fc, fd = f(c), f(d)
    while b - a > tol:
        if fc <= fd:
            b, d, fd = d, c, fc
            c = b - GOLDEN * (b - a)
            fc = f(c)
        else:
            a, c, fc = c, d, fd
            d = a + GOLDEN * (b - a)
            fd = f(d)
    return 0.5 * (a + b)


def t_quantile_975(dof: int) -> tuple[float, str]:
    """The 97.5 % quantile of Student's t with ``dof`` degrees of freedom: exact for 1 and 2,
    the normal quantile beyond (with a note)."""
    if dof == 1:
        return math.tan(math.pi * 0.475), ""
    if dof == 2:
        p = 0.975
        return (2 * p - 1) / math.sqrt(2 * p * (1 - p)), ""
    return 1.959964, " (normal quantile)"


class Fit:
    """The scenario as a function of theta, each value flown once (cached)."""

    def __init__(self, path: Path, parameters: Sequence[str], run: Callable):
        from quadfmu.orchestrator import read_scenario

        self.path = path
        self.parameters = list(parameters)
        self.run = run
        sc = read_scenario(path)
        self.targets = targets(sc)
        if not self.targets:
            raise ValueError(f"{path}: no [[claims]] with role = \"calibration\" to fit on")
        for p in self.parameters:
            fmu, _, var = p.partition(".")
            if fmu not in sc.fmus or not var:
                raise ValueError(f"--parameter {p!r}: the scenario has no FMU {fmu!r} "
                                 f"(FMUs: {', '.join(sc.fmus)})")
        self.cache: dict[float, list[float]] = {}

    def simulated(self, theta: float) -> list[float]:
        from quadfmu.orchestrator import read_scenario

        theta = float(theta)
        if theta not in self.cache:
            sc = read_scenario(self.path)
            for p in self.parameters:
                fmu, _, var = p.partition(".")
                sc.fmus[fmu].parameters[var] = theta
            res = self.run(sc)
            status = res.status.value if hasattr(res.status, "value") else str(res.status)
            if status != "completed":
                raise CalibrationError(f"the run at theta = {theta:.6g} {status}: {res.message}")
            vals = []
            for _, metric, comp, _ in self.targets:
                m = res.metrics[metric]
                vals.append(float(m.components[comp if comp is not None else 0]))
            self.cache[theta] = vals
            print(f"  theta = {theta:.5f}: " + ", ".join(f"{v:.5f}" for v in vals), flush=True)
        return self.cache[theta]

    def residuals(self, theta: float) -> list[float]:
        return [s - t[3] for s, t in zip(self.simulated(theta), self.targets)]

    def S(self, theta: float) -> float:
        return sum(r * r for r in self.residuals(theta))


def calibrate(fit: Fit, lo: float, hi: float, n_grid: int, tol: float) -> dict:
    """Grid, golden section, then the sharpness at the minimum (see the module docstring)."""
    grid = [lo + (hi - lo) * i / (n_grid - 1) for i in range(n_grid)]
    values = [fit.S(x) for x in grid]
    k = min(range(n_grid), key=values.__getitem__)
    a, b = grid[max(k - 1, 0)], grid[min(k + 1, n_grid - 1)]
    theta = golden_section(fit.S, a, b, tol)
    on_edge = k in (0, n_grid - 1) and not (a < theta < b and fit.S(theta) < values[k])
    h = max(tol, 0.01 * abs(theta)) if theta != 0 else tol
    up, dn = fit.simulated(theta + h), fit.simulated(theta - h)
    J = [(u - d) / (2 * h) for u, d in zip(up, dn)]
    S = fit.S(theta)
    n, p = len(fit.targets), 1
    JtJ = sum(j * j for j in J)
    out = {"theta": theta, "S": S, "rms": math.sqrt(S / n), "J": J, "curvature": 2 * JtJ,
           "on_edge": on_edge, "grid": list(zip(grid, values)), "n": n}
    if n > p and JtJ > 0:
        se = math.sqrt(S / (n - p) / JtJ)
        tq, note = t_quantile_975(n - p)
        out.update(se=se, ci=(theta - tq * se, theta + tq * se), t=tq, t_note=note, dof=n - p)
    # the interval where the RMS residual stays within 1 mm of its minimum, from the
    # linearised residuals r(theta) = r0 + J (theta - theta0): sum (r0 + J d)^2 = n (rms + 1e-3)^2
    r0 = fit.residuals(theta)
    if JtJ > 0:
        target = n * (out["rms"] + 1e-3) ** 2
        bq = 2 * sum(r * j for r, j in zip(r0, J))
        cq = S - target
        disc = bq * bq - 4 * JtJ * cq
        if disc >= 0:
            w = math.sqrt(disc)
            out["mm_band"] = (theta + (-bq - w) / (2 * JtJ), theta + (-bq + w) / (2 * JtJ))
    return out


def report(fit: Fit, res: dict) -> list[str]:
    theta = res["theta"]
    lines = [f"calibrated {', '.join(fit.parameters)} = {theta:.4f} on "
             + ", ".join(t[0] for t in fit.targets),
             f"  {'target':<40} {'paper':>9} {'simulated':>10} {'residual':>10} {'ratio':>7}"]
    for t, s in zip(fit.targets, fit.simulated(theta)):
        lines.append(f"  {t[0]:<40} {t[3]:>9.5f} {s:>10.5f} {s - t[3]:>+10.5f} {s / t[3]:>7.3f}")
    lines.append(f"  RMS residual {res['rms'] * 1e3:.3f} mm (S = {res['S']:.4g} m^2, {res['n']} targets, "
                 "1 parameter)")
    lines.append("  sensitivity d simulated / d theta: " + ", ".join(f"{j:.5f}" for j in res["J"])
                 + " m per unit of theta")
    lines.append(f"  curvature of S at the fit (2 J^T J): {res['curvature']:.4g} m^2 per unit^2")
    if "se" in res:
        lo, hi = res["ci"]
        lines.append(f"  linearised standard error {res['se']:.4f}; 95 % interval [{lo:.4f}, {hi:.4f}] "
                     f"(t = {res['t']:.3f}, {res['dof']} degree(s) of freedom{res['t_note']})")
    if "mm_band" in res:
        lo, hi = res["mm_band"]
        lines.append(f"  RMS residual within 1 mm of its minimum for theta in [{lo:.4f}, {hi:.4f}]")
    if res["on_edge"]:
        lines.append("  the minimum lies on the edge of the range: widen --range")
    return lines


def generate(args, resolver, scenarios_dir) -> int:
    from quadfmu.orchestrator import run_scenario
    from quadfmu.orchestrator.command import EXIT_BAD_INPUT, resolve_scenario_path

    path = Path(resolve_scenario_path(args.scenario, scenarios_dir))
    try:
        lo, hi = (float(x) for x in args.range.split(":"))
    except ValueError:
        print(f"quadfmu calibrate: --range {args.range!r}: expected LO:HI (numbers)", file=__import__("sys").stderr)
        return EXIT_BAD_INPUT
    if not lo < hi or args.grid < 3 or not args.tol > 0:
        print("quadfmu calibrate: needs LO < HI, --grid >= 3 and --tol > 0", file=__import__("sys").stderr)
        return EXIT_BAD_INPUT
    try:
        fit = Fit(path, args.parameter or PARAMETERS,
                  lambda sc: run_scenario(sc, resolver=resolver, in_process=args.in_process,
                                          algorithm=args.algorithm, plots=False))
    except ValueError as e:
        print(f"quadfmu calibrate: {e}", file=__import__("sys").stderr)
        return EXIT_BAD_INPUT
    print(f"{path.stem}: fitting {', '.join(fit.parameters)} over [{lo:g}, {hi:g}] "
          f"(simulated {', '.join(t[0] for t in fit.targets)})")
    try:
        res = calibrate(fit, lo, hi, args.grid, args.tol)
    except CalibrationError as e:
        print(f"quadfmu calibrate: {e}", file=__import__("sys").stderr)
        return 1
    print("\n".join(report(fit, res)))
    return 1 if res["on_edge"] else 0


def configure(p: argparse.ArgumentParser) -> None:
    p.add_argument("scenario", nargs="?", default=SCENARIO,
                   help=f"scenario with [[claims]] of role 'calibration' (default {SCENARIO})")
    p.add_argument("--parameter", action="append", default=None, metavar="FMU.VAR",
                   help="a parameter set to the fitted value (repeatable; default "
                        + ", ".join(PARAMETERS) + ")")
    p.add_argument("--range", default=f"{RANGE[0]}:{RANGE[1]}", metavar="LO:HI",
                   help=f"where to look for the value (default {RANGE[0]}:{RANGE[1]})")
    p.add_argument("--grid", type=int, default=7, help="points of the first grid (default 7)")
    p.add_argument("--tol", type=float, default=0.002, help="width of the final bracket (default 0.002)")
    from quadfmu.orchestrator.command import add_model_options
    add_model_options(p)
