"""The same flight in every master (docs/every-master.md, ``quadfmu every-master``).

For each of the paper's scenarios this flies the shipped system (QuadController, which
computes its command one step ahead) under quadfmu's Gauss-Seidel and Jacobi masters and
compares them with each other and with the paper's ideal loop (the position and attitude
controllers as two FMUs with direct feedthrough, no prediction, Gauss-Seidel); runs the plain
SSP archive of each on the other engines (libcosim, Ecos, the FMU Container, OMSimulator when a
binary is there) with the scenario's criteria evaluated on their records; and sweeps the
measurement lag of lemniscate-lag. Every figure of the page comes from this command.
"""
from __future__ import annotations

import argparse
import dataclasses
import math
import time
from pathlib import Path

import numpy as np

#: the scenarios of "The same flight in every master"
SCENARIOS = ("lemniscate", "step-2-2-2", "step-5-0-0", "step-0-5-5", "bias-xz", "bias-diagonal", "circle",
             "helix", "armed-yaw-200")
#: the file whose system is a scenario's ideal loop: its FMUs and connections as two controller
#: FMUs with direct feedthrough (the scenario's own settings carried over, as for a variant)
IDEAL_SYSTEM = {"lemniscate": "lemniscate-split.toml"}
DEFAULT_IDEAL_SYSTEM = "base/split.toml"
LAG_SCENARIO = "lemniscate-lag"
LAGS = (0, 1, 2, 3)
P = ("plant.p_x", "plant.p_y", "plant.p_z")
P_D = ("reference.p_d_x", "reference.p_d_y", "reference.p_d_z")


def _ours(sc) -> str | None:
    return "ours" if "ours" in sc.variants else None


def _fly(sc, resolver, in_process: bool, algorithm: str | None, variant: str | None):
    from quadfmu.orchestrator import run_scenario

    out = run_scenario(sc, resolver=resolver, algorithm=algorithm, in_process=in_process, plots=False,
                       variants=[variant] if variant else None)
    return out.variants[variant] if variant else out


def _positions(run) -> np.ndarray:
    return np.column_stack([run.signal(s) for s in P])


def _errors(run) -> np.ndarray:
    return _positions(run) - np.column_stack([run.signal(s) for s in P_D])


def ideal_scenario(sc, scenarios_dir: Path):
    """The scenario with one variant, "ideal": the system of its IDEAL_SYSTEM file (the
    scenario's settings carried over), no criteria."""
    from quadfmu.orchestrator.reader import read_system
    from quadfmu.orchestrator.schema import VariantSpec

    name = IDEAL_SYSTEM.get(sc.name, DEFAULT_IDEAL_SYSTEM)
    system = read_system(Path(scenarios_dir) / name, name)
    fmus = {}
    ours = sc.variants.get("ours")
    if ours is not None:           # the ours variant's own changes (none in the shipped files)
        fmus = {k: v for k, v in ours.fmus.items() if k in system.fmus}
    # the flight sequence at its own points: the scenario's lead = 1 is for QuadController
    for key, spec in system.fmus.items():
        if spec.fmu == "QuadSequencer":
            fmus[key] = {"parameters": {"lead": 0}, "files": frozenset()}
    variant = VariantSpec(name="ideal", label="the paper's loop", description=name, fmus=fmus, system=system)
    return dataclasses.replace(sc, variants={"ideal": variant}, criteria=[], comparisons=[], claims=[],
                               metrics={}, plots=[], summary_metrics=None,
                               record=["plant.*", "reference.*"])


def flights(scenarios_dir: Path, resolver, in_process: bool, names=SCENARIOS) -> list[dict]:
    """Per scenario: QuadController under Gauss-Seidel and Jacobi, and the ideal loop."""
    from quadfmu.orchestrator import read_scenario
    from quadfmu.orchestrator.command import resolve_scenario_path

    rows = []
    for name in names:
        sc = read_scenario(resolve_scenario_path(name, scenarios_dir))
        v = _ours(sc)
        gs = _fly(sc, resolver, in_process, "gauss-seidel", v)
        ja = _fly(sc, resolver, in_process, "jacobi", v)
        ideal = _fly(ideal_scenario(sc, scenarios_dir), resolver, in_process, "gauss-seidel", "ideal")
        row = {"scenario": name, "variant": v}
        for key, run in (("gs", gs), ("jacobi", ja), ("ideal", ideal)):
            row[f"{key}_status"] = run.status
            if run.status == "completed":
                e = np.linalg.norm(_errors(run), axis=1)
                row[f"{key}_rmse"] = float(np.sqrt(np.mean(e * e)))
                row[f"{key}_final"] = float(e[-1])
        for key, run in (("gs", gs), ("jacobi", ja)):
            row[f"{key}_criteria"] = (sum(c.passed for c in run.criteria), len(run.criteria))
            row[f"{key}_failing"] = [c.name for c in run.criteria if not c.passed]
        same = gs.status == ja.status == "completed" and len(gs.time) == len(ja.time)
        row["gs_vs_jacobi"] = float(np.max(np.linalg.norm(_positions(gs) - _positions(ja), axis=1))) \
            if same else math.inf
        row["vs_ideal"] = float(np.max(np.linalg.norm(_positions(gs) - _positions(ideal), axis=1))) \
            if gs.status == ideal.status == "completed" else math.inf
        rows.append(row)
        print(f"{name}: GS {row['gs_criteria'][0]}/{row['gs_criteria'][1]}, Jacobi "
              f"{row['jacobi_criteria'][0]}/{row['jacobi_criteria'][1]} criteria, |p_GS - p_J| = "
              f"{row['gs_vs_jacobi']:.3g} m, |p - p_ideal| = {row['vs_ideal']:.3g} m", flush=True)
    return rows


def engines(scenarios_dir: Path, fmus, names=SCENARIOS, engine_names=None) -> list[dict]:
    """Per scenario and engine: the plain archive's run against ours, and its criteria."""
    from quadfmu.interop.masters.comparison import agreement_report
    from quadfmu.orchestrator import read_scenario
    from quadfmu.orchestrator.command import resolve_scenario_path

    out = []
    for name in names:
        sc = read_scenario(resolve_scenario_path(name, scenarios_dir))
        t = time.perf_counter()
        rep = agreement_report(sc, fmus, engines=engine_names, ssp=True, algorithms=("jacobi", "gauss-seidel"),
                               variant=_ours(sc))
        for col in rep["columns"]:
            if col.source != "SSP":
                continue
            a = max(col.agreement, key=lambda x: x.max_abs / x.scale)
            crit = col.criteria or []
            out.append({"scenario": name, "engine": col.engine, "algorithm": col.algorithm,
                        "relative": a.max_abs / a.scale, "signal": a.signal,
                        "criteria": (sum(c.passed for c in crit), len(crit)),
                        "failing": [c.name for c in crit if not c.passed], "error": ""})
        for label, why in rep["engine_failed"].items():
            engine, algorithm = label.split()[:2]
            if label.endswith("(SSP)"):
                out.append({"scenario": name, "engine": engine, "algorithm": algorithm, "error": why})
        for engine, why in rep["skipped"].items():
            out.append({"scenario": name, "engine": engine, "algorithm": "", "error": f"not run: {why}"})
        print(f"{name}: engines in {time.perf_counter() - t:.0f} s", flush=True)
    return out


def lag_sweep(scenarios_dir: Path, resolver, in_process: bool) -> list[dict]:
    """lemniscate-lag at each lag: QuadController told nothing (horizon 1), QuadController told
    the lag (horizon 1 + lag), and the two controller FMUs."""
    from quadfmu.orchestrator import read_scenario
    from quadfmu.orchestrator.command import resolve_scenario_path

    base = read_scenario(resolve_scenario_path(LAG_SCENARIO, scenarios_dir))
    rows = []
    for lag in LAGS:
        for wiring, variant, horizon in (("ahead", "ahead", 1), ("ahead, told", "ahead", 1 + lag),
                                         ("split", "split", None)):
            if wiring == "ahead, told" and lag == 0:
                continue
            fmus = dict(base.fmus)
            fmus["sensors"] = dataclasses.replace(fmus["sensors"], parameters={
                **fmus["sensors"].parameters, "latency": lag, "gyro_latency": lag})
            if horizon is not None:
                fmus["controller"] = dataclasses.replace(fmus["controller"], parameters={
                    **fmus["controller"].parameters, "horizon": horizon})
            sc = dataclasses.replace(base, fmus=fmus)
            run = _fly(sc, resolver, in_process, None, variant)
            failing = [c.name for c in run.criteria if not c.passed]
            rmse = run.metrics["rmse_m"].value if run.status == "completed" else None
            final = run.metrics["final_error_m"].value if run.status == "completed" else None
            rows.append({"lag": lag, "wiring": wiring, "horizon": horizon, "status": run.status,
                         "message": run.message, "flies": run.status == "completed" and not failing,
                         "criteria": (len(run.criteria) - len(failing), len(run.criteria)),
                         "rmse": rmse, "final": final})
            print(f"lag {lag}, {wiring}: {run.status}, {rows[-1]['criteria'][0]}/{rows[-1]['criteria'][1]}",
                  flush=True)
    return rows


def _g(x, digits: int = 3) -> str:
    if x is None:
        return "–"
    if isinstance(x, float) and not math.isfinite(x):
        return str(x)
    return f"{x:.{digits}g}"


def _mm(x) -> str:
    return "–" if x is None else f"{1e3 * x:.4g}"


def page(flight_rows, engine_rows, lag_rows, command: str) -> str:
    lines = ["# The same flight in every master", "",
             f"Generated by `{command}`; every figure below comes from that command.", "",
             "The shipped scenarios fly `QuadController` (base/quadrotor.toml): the position law and the "
             "attitude law in one FMU whose outputs have no direct feedthrough. In the step [t, t+h) it "
             "commits the command in effect, predicts the vehicle's state at t+h with the nominal model "
             "(2), (5) and the command it has issued, previews the reference there (its Taylor series), "
             "and outputs the command for t+h. A master that exchanges values at communication points "
             "(Jacobi: Simulink's FMU blocks, OMSimulator, libcosim, Ecos) then flies the paper's loop "
             "up to the prediction's error, and so does quadfmu's Gauss-Seidel master, which exchanges a "
             "loop of outputs without feedthrough at the communication points. Why, and what was "
             "measured before: [decisions](decisions.md#the-controller-computes-one-step-ahead); how "
             "to wire it in Simulink and OpenModelica: [hosts](hosts.md).", "",
             "## Gauss-Seidel, Jacobi and the paper's loop", "",
             "Each scenario at its own step (0.01 s) through the FMUs' models: criteria passed under "
             "each master, the largest distance between the two flights' positions, and the RMSE and "
             "final value of ||p - p_d|| over the whole run against the paper's loop (the scenario's "
             "system as the two controller FMUs of base/split.toml, or lemniscate-split.toml for the "
             "lemniscate, under Gauss-Seidel). For a scenario with baseline variants, the `ours` "
             "variant; the baselines keep the split loop with direct feedthrough and fly under "
             "Gauss-Seidel only.", "",
             "| scenario | criteria, Gauss-Seidel | criteria, Jacobi | max \\|p_GS - p_Jacobi\\| [m] | "
             "RMSE [mm] | paper's loop: RMSE [mm] | final \\|e_p\\| [mm] | paper's loop: final [mm] | "
             "max \\|p - p_paper\\| [mm] |",
             "|---|---:|---:|---:|---:|---:|---:|---:|---:|"]
    for r in flight_rows:
        name = r["scenario"] + (f" ({r['variant']})" if r["variant"] else "")
        lines.append(f"| `{name}` | {r['gs_criteria'][0]}/{r['gs_criteria'][1]} | "
                     f"{r['jacobi_criteria'][0]}/{r['jacobi_criteria'][1]} | {_g(r['gs_vs_jacobi'])} | "
                     f"{_mm(r.get('gs_rmse'))} | {_mm(r.get('ideal_rmse'))} | {_mm(r.get('gs_final'))} | "
                     f"{_mm(r.get('ideal_final'))} | {_mm(r['vs_ideal'])} |")
    failing = [(r["scenario"], k, r[f"{k}_failing"]) for r in flight_rows for k in ("gs", "jacobi")
               if r[f"{k}_failing"]]
    lines += [""] + [f"- `{s}` ({'Gauss-Seidel' if k == 'gs' else 'Jacobi'}) fails: {'; '.join(f)}"
                     for s, k, f in failing]
    lines += ["", "## Other engines, from the plain archive", "",
              "`quadfmu export-ssp S` of each scenario, loaded by the engine itself with nothing "
              "injected, at 0.01 s; the scenario's criteria evaluated on what the engine recorded "
              "(`quadfmu masters S --ssp`). `relative` is the largest difference from quadfmu's run of "
              "the same algorithm, over max(1, |x|) per signal. OMSimulator writes 12 significant "
              "digits; it runs when its program is on PATH or named by `OMS_BIN` (no registry has it). "
              "The FMU Container's sequential mode steps the units one after the other in the "
              "archive's order and hands each the fresh outputs of those before it, so a unit that "
              "computes ahead counts a step twice there.", "",
              "| scenario | engine | algorithm | criteria | relative | largest at |",
              "|---|---|---|---:|---:|---|"]
    for r in engine_rows:
        if r.get("error"):
            lines.append(f"| `{r['scenario']}` | {r['engine']} | {r['algorithm']} | {r['error']} | | |")
        else:
            lines.append(f"| `{r['scenario']}` | {r['engine']} | {r['algorithm']} | "
                         f"{r['criteria'][0]}/{r['criteria'][1]} | {r['relative']:.2g} | `{r['signal']}` |")
    lines += ["", "## The margin: late measurements", "",
              "`lemniscate-lag`: the lemniscate with QuadSensors between the plant and the controllers "
              "(no noise, no bias, the true velocity), every measurement delivered `lag` samples late "
              "(`latency = gyro_latency = lag`), Gauss-Seidel. A lag flies when every criterion of the "
              "lemniscate passes. `ahead`: QuadController not told the lag (horizon 1); `ahead, told`: "
              "with `horizon = 1 + lag`, so that it replays the commands of those samples; `split`: the "
              "two controller FMUs. `quadfmu sweep lemniscate-lag` runs the `ahead` and `split` rows.", "",
              "| lag [samples] | wiring | horizon | flies | criteria | RMSE per axis from 15 s [mm] | "
              "final \\|e_p\\| [mm] | status |",
              "|---:|---|---:|---|---:|---|---:|---|"]
    for r in lag_rows:
        rmse = "–" if r["rmse"] is None else ", ".join(f"{1e3 * x:.3g}" for x in r["rmse"])
        status = r["status"] if r["status"] == "completed" else f"{r['status']}: {r['message'][:60]}"
        lines.append(f"| {r['lag']} | {r['wiring']} | {r['horizon'] or '–'} | "
                     f"{'yes' if r['flies'] else 'no'} | {r['criteria'][0]}/{r['criteria'][1]} | {rmse} | "
                     f"{_mm(r['final'])} | {status} |")
    return "\n".join(lines) + "\n"


def configure(p: argparse.ArgumentParser) -> None:
    p.add_argument("--out", type=Path, default=Path("docs/every-master.md"),
                   help="Markdown file (default docs/every-master.md)")
    p.add_argument("--engines", default=None, help="comma-separated engines (default: every one available)")
    p.add_argument("--scenarios", default=",".join(SCENARIOS), help="comma-separated scenarios")
    p.add_argument("--in-process", action="store_true",
                   help="fly quadfmu's own runs with the slave classes in this process (the engines "
                        "always run the FMUs)")


def generate(args, fmus, classes, scenarios_dir) -> int:
    names = [s.strip() for s in args.scenarios.split(",") if s.strip()]
    resolver = classes() if args.in_process else fmus()
    flight_rows = flights(scenarios_dir, resolver, args.in_process, names)
    engine_names = [e.strip() for e in args.engines.split(",")] if args.engines else None
    engine_rows = engines(scenarios_dir, fmus(), names, engine_names)
    lag_rows = lag_sweep(scenarios_dir, resolver, args.in_process)
    command = "quadfmu every-master" + (" --in-process" if args.in_process else "")
    text = page(flight_rows, engine_rows, lag_rows, command)
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(text)
    print(f"wrote {out}")
    ok = all(r["gs_failing"] == [] and r["jacobi_failing"] == [] for r in flight_rows)
    return 0 if ok else 1
