"""``quadfmu sim-to-real``: which of the effects of a real vehicle account for the error of
the paper's experiment (Section 6, Table 2)?

    quadfmu sim-to-real [--out docs/sim-to-real.md] [--fig-dir docs/figures/sim-to-real]
                        [--scenario ardrone-experiment] [--in-process | --fmu-dir DIR]

Flies the scenario ``ardrone-experiment`` (the lemniscate of Section 5 through the rotors,
the sensors and the wind) several times: once as the ideal chain (every effect off: the
rotors the identity, the sensors exact, no drag, no wind; the paper's exact-model flight),
once per effect with only that effect on, and once as the scenario stands (all together).
An effect "on" has the value the scenario gives it (or the FMU's default, which is the
model's, with its source in plant/rotors.py, plant/sensors.py, plant/wind.py); "off" is
the model's ideal value (``IDEAL`` of each model, 0 for drag and wind). Nothing else
changes between the runs, and every run uses the same seeds.

The Markdown file holds the RMSE per axis over the steady state (the scenario's metric
``rmse_m``, from 15 s), the largest ||e_p|| there, whether the run completed, and Table 2
of the paper, with the error plots in ``FIG_DIR``: the position error per axis of the
ideal chain, of each effect alone and of all together, and the RMSE per axis as bars
beside Table 2.

Exit code 0 when the document was written (a run that diverges is a result, reported in
the table), 2 on bad input.
"""
from __future__ import annotations

import argparse
import functools
import math
import os
from pathlib import Path

import numpy as np


SCENARIO = "ardrone-experiment"
#: Table 2 of the paper: RMSE of the experiment per axis, m
TABLE2 = (0.0373, 0.0580, 0.0189)
#: the metrics read from each run
RMSE, MAX_STEADY = "rmse_m", "max_error_steady_m"
#: the position controller takes over at 6 s (lemniscate.toml): a touch of the floor from
#: then on is a ground contact after take-off
AIRBORNE_FROM = 6.0


def first_ground_contact(res) -> float | None:
    """The first time from AIRBORNE_FROM at which the plant rests on the ground, or None."""
    try:
        on = res.signal("plant.on_ground")
    except KeyError:
        return None
    hits = np.nonzero((res.time >= AIRBORNE_FROM) & (on > 0.5))[0]
    return float(res.time[hits[0]]) if hits.size else None


def _expand(fmu: str, params: dict) -> dict:
    """{'fmu.var': value} with 3-vectors spread over the FMU's _x, _y, _z variables."""
    out = {}
    for k, v in params.items():
        if isinstance(v, (tuple, list)):
            out.update({f"{fmu}.{k}_{a}": float(x) for a, x in zip("xyz", v)})
        else:
            out[f"{fmu}.{k}"] = v
    return out


@functools.lru_cache(maxsize=None)
def _tables() -> tuple[dict, dict, tuple]:
    """(IDEAL, DEFAULTS, EFFECTS), read from the models when first needed, so that importing
    this module (as the command line does for every command) imports no model module and
    the process can still choose the compiled build of the models.

    IDEAL: the ideal value of every parameter an effect switches (the models' IDEAL, no drag,
    no wind). DEFAULTS: the models' defaults, for a parameter the scenario does not set.
    EFFECTS: (label, the parameters that keep the scenario's values, the rest set to IDEAL[,
    a factor on the kept values: the sensitivity to an assumed figure])."""
    from quadfmu.plant import rotors as rotors_model
    from quadfmu.plant import sensors as sensors_model

    ideal = {
        **_expand("rotors", rotors_model.IDEAL),
        **_expand("sensors", sensors_model.IDEAL),
        **_expand("plant", {"drag": (0.0, 0.0, 0.0)}),
        **_expand("wind", {"b0": (0.0, 0.0, 0.0), "u_mean": (0.0, 0.0, 0.0), "sigma_gust": (0.0, 0.0, 0.0)}),
    }
    defaults = {**_expand("rotors", rotors_model.DEFAULTS), **_expand("sensors", sensors_model.DEFAULTS)}

    def keys(fmu: str, *names: str) -> tuple:
        return tuple(k for k in ideal if any(k == f"{fmu}.{n}" or k.startswith(f"{fmu}.{n}_") for n in names))

    effects = (
        ("motor lag", keys("rotors", "t_motor")),
        ("rotor limits and PWM", keys("rotors", "f_max", "pwm_levels")),
        ("rotors (lag, limits, PWM)", keys("rotors", "t_motor", "f_max", "pwm_levels")),
        ("sensor noise", keys("sensors", "sigma_p", "sigma_att", "sigma_w")),
        ("latency", keys("sensors", "latency", "gyro_latency")),
        ("velocity estimation", keys("sensors", "velocity")),
        ("gyro bias", keys("sensors", "gyro_bias")),
        ("drag", keys("plant", "drag")),
        ("wind", keys("wind", "b0", "u_mean", "sigma_gust")),
        ("motor lag x 0.4", keys("rotors", "t_motor"), 0.4),
        ("motor lag x 0.4 with limits and PWM", keys("rotors", "t_motor", "f_max", "pwm_levels"), 0.4),
        ("drag x 0.5", keys("plant", "drag"), 0.5),
        ("drag x 2", keys("plant", "drag"), 2.0),
    )
    return ideal, defaults, effects


#: Effects the chain leaves out, tried on top of the scenario as it stands: (label, the plant
#: parameters changed). A thrust gain error k (the rotors give k T for the command T) is, for
#: the translational dynamics (2), the plant mass m / k with the controller's m unchanged.
#: The figure: a 3-cell LiPo (the AR.Drone 2.0's 11.1 V pack) sagging from 12.6 V (4.2 V per
#: cell, full) to 12.3 V under load, with rotor thrust ~ V^2 at a fixed PWM duty:
#: (12.3 / 12.6)^2 = 0.953, i.e. about 5 % less thrust than commanded (assumption, no
#: measurement of the experiment's battery); +5 % is the same error of the other sign.
EXTRA_CASES = (
    ("all together, thrust 5 % below command (battery sag)", {"plant.m": 0.55 / 0.95}),
    ("all together, thrust 3 % below command", {"plant.m": 0.55 / 0.97}),
    ("all together, thrust 3 % above command", {"plant.m": 0.55 / 1.03}),
    ("all together, thrust 5 % above command", {"plant.m": 0.55 / 1.05}),
)

#: the parameters a factor scales (the others of an effect's set keep their values)
SCALED = ("rotors.t_motor", "plant.drag_x", "plant.drag_y", "plant.drag_z")


def _with(sc, keep: tuple | None, factor: float = 1.0):
    """The scenario with every IDEAL parameter not in ``keep`` set to its ideal value and the
    kept ones of SCALED multiplied by ``factor`` (``keep=None``: the scenario as it stands)."""
    if keep is None:
        return sc
    IDEAL, DEFAULTS, _ = _tables()
    for key, value in IDEAL.items():
        fmu, var = key.split(".", 1)
        params = sc.fmus[fmu].parameters
        if key not in keep:
            params[var] = value
        elif factor != 1.0 and key in SCALED:
            params[var] = factor * float(params.get(var, DEFAULTS.get(key, 0.0)))
    return sc


def _rows(path: Path, resolver, in_process: bool):
    from quadfmu.orchestrator import read_scenario, run_scenario

    cases = [("ideal chain (every effect off)", (), 1.0)]
    cases += [(f"{e[0]} alone", e[1], e[2] if len(e) > 2 else 1.0) for e in _tables()[2]]
    cases.append(("all together (the scenario)", None, 1.0))
    cases += [(label, changes, 1.0) for label, changes in EXTRA_CASES]
    rows = []
    for label, keep, factor in cases:
        if isinstance(keep, dict):
            sc = read_scenario(path)
            for key, value in keep.items():
                fmu, var = key.split(".", 1)
                sc.fmus[fmu].parameters[var] = value
        else:
            sc = _with(read_scenario(path), keep, factor)
        res = run_scenario(sc, resolver=resolver, in_process=in_process, plots=False)
        m = res.metrics
        status = res.status.value if hasattr(res.status, "value") else str(res.status)
        rmse = list(m[RMSE].components) if RMSE in m else [math.nan] * 3
        peak = m[MAX_STEADY].value if MAX_STEADY in m else math.nan
        print(f"{label:<40} {status:<10} RMSE {', '.join(f'{x:.4g}' for x in rmse)} m", flush=True)
        rows.append({"label": label, "status": status, "rmse": rmse, "peak": peak, "result": res,
                     "message": res.message or "", "ground": first_ground_contact(res)})
    return rows


def _num(x: float) -> str:
    return "—" if not math.isfinite(x) else f"{x:.4f}"


def _error_figure(rows, path: Path) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(3, 1, figsize=(10, 8), sharex=True)
    for row in rows:
        res = row["result"]
        if row["status"] != "completed":
            continue
        strong = row["label"].startswith(("ideal", "all", "drag"))
        for i, a in enumerate("xyz"):
            e = res.signal(f"plant.p_{a}") - res.signal(f"reference.p_d_{a}")
            axes[i].plot(res.time, e, lw=1.2 if strong else 0.6, alpha=1.0 if strong else 0.5,
                         label=row["label"])
    for i, a in enumerate("xyz"):
        axes[i].set_ylabel(f"e_{a} [m]")
        axes[i].set_ylim(-0.2, 0.2)
        axes[i].grid(True, alpha=0.3)
    axes[-1].set_xlabel("time [s]")
    axes[0].set_title("Position error p - p_d per effect (runs that completed; |e| clipped at 0.2 m in the plot)")
    axes[0].legend(fontsize=6, ncol=3, loc="upper right")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _bar_figure(rows, path: Path) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    labels = [r["label"] for r in rows] + ["Table 2 (experiment)"]
    values = np.array([r["rmse"] if r["status"] == "completed" else [np.nan] * 3 for r in rows]
                      + [list(TABLE2)])
    fig, ax = plt.subplots(figsize=(10, 5))
    y = np.arange(len(labels))
    for i, a in enumerate("xyz"):
        ax.barh(y + (i - 1) * 0.27, values[:, i], height=0.27, label=f"RMSE {a}")
    ax.set_yticks(y, labels, fontsize=8)
    ax.invert_yaxis()
    ax.set_xlabel("RMSE from 15 s [m] (a run that diverged has no bar)")
    ax.set_title("Sim-to-real: RMSE per axis with each effect alone, all together, and the experiment")
    ax.legend()
    ax.grid(True, axis="x", alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


BEGIN = "<!-- generated by quadfmu sim-to-real: begin -->"
END = "<!-- generated by quadfmu sim-to-real: end -->"


def _block(rows, sc_name: str, out: Path, figs: list[Path]) -> str:
    """The generated part of the page: the tables and the figures, between BEGIN and END."""
    lines = [BEGIN,
             "| case | RMSE x [m] | RMSE y [m] | RMSE z [m] | max ‖e_p‖ from 15 s [m] | ground contact after take-off | run |",
             "|---|---|---|---|---|---|---|"]
    for r in rows:
        ok = r["status"] == "completed"
        ground = "none" if r.get("ground") is None else f"at {r['ground']:.2f} s"
        cells = [_num(x) if ok else "—" for x in r["rmse"]] + [_num(r["peak"]) if ok else "—", ground]
        run = r["status"] if ok else f"{r['status']}: {r['message']}".replace("|", "\\|")
        lines.append(f"| {r['label']} | " + " | ".join(cells) + f" | {run} |")
    lines.append("| Table 2 (AR.Drone 2.0 experiment) | " + " | ".join(f"{x:.4f}" for x in TABLE2)
                 + " | — | none reported | measured |")
    lines.append("")
    scenario_row = next((r for r in rows if r["label"].startswith("all together (the")), None)
    claims = scenario_row["result"].claims if scenario_row and scenario_row["status"] == "completed" else []
    if claims:
        lines += ["## The paper's claims against the calibrated model", "",
                  f"The scenario as it stands (`quadfmu run scenarios/{sc_name}.toml`): its `[[claims]]`, the",
                  "paper's statements about the hardware, paper against simulation. The calibration targets were",
                  "fitted (`quadfmu calibrate`); every other line is a prediction. Claims never decide the exit code.", "",
                  "| claim | source | paper | simulation | ratio | verdict |", "|---|---|---|---|---|---|"]
        for c in claims:
            ratio = c.ratio if isinstance(c.ratio, float) else float("nan")
            role = "calibrated on it: " if c.role == "calibration" else "prediction: "
            def num(v, fmt="{:.4g}"):
                return ", ".join(fmt.format(x) for x in v) if isinstance(v, list) else fmt.format(v)
            lines.append(f"| {c.name} | {c.source} | {num(c.paper, '{:g}')} | {num(c.value)} | "
                         f"{'—' if not math.isfinite(ratio) else f'{ratio:.3g}'} | {role}{c.verdict} |")
        lines.append("")
    for f in figs:
        rel = os.path.relpath(f.resolve(), out.parent.resolve())
        lines.append(f"![{f.stem}]({Path(rel).as_posix()})")
        lines.append("")
    lines.append(END)
    return "\n".join(lines)


def _document(rows, sc_name: str, out: Path, figs: list[Path], old: str | None = None) -> str:
    """The page: ``old`` with its generated block replaced when it has one (docs/sim-to-real.md
    keeps its text around the table), else a page of its own."""
    block = _block(rows, sc_name, out, figs)
    if old is not None and BEGIN in old and END in old.split(BEGIN, 1)[1]:
        before, rest = old.split(BEGIN, 1)
        return before + block + rest.split(END, 1)[1]
    lines = ["# Sim-to-real: the effects behind the experiment's error", "",
             f"Generated by `quadfmu sim-to-real` from the scenario `scenarios/{sc_name}.toml`: the",
             "lemniscate flight of Section 5 through the QuadRotors, QuadSensors and QuadWind FMUs, with",
             "each effect alone (the others at their ideal values), all together, the ideal chain and the",
             "experiment's Table 2. RMSE per axis over the steady state (from 15 s, the scenario's",
             "`rmse_m`), the largest ||e_p|| from 15 s, and whether the run completed. Where each",
             "effect's figure comes from: docs/sim-to-real.md in the repository.", "", block, ""]
    return "\n".join(lines)


def generate(args, resolver, scenarios_dir) -> int:
    from quadfmu.orchestrator.command import resolve_scenario_path

    path = resolve_scenario_path(args.scenario, scenarios_dir)
    rows = _rows(Path(path), resolver, args.in_process)
    out = Path(args.out)
    fig_dir = Path(args.fig_dir)
    fig_dir.mkdir(parents=True, exist_ok=True)
    figs = [fig_dir / "position_error.png", fig_dir / "rmse.png"]
    _error_figure(rows, figs[0])
    _bar_figure(rows, figs[1])
    out.parent.mkdir(parents=True, exist_ok=True)
    old = out.read_text(encoding="utf-8") if out.is_file() else None
    out.write_text(_document(rows, Path(path).stem, out, figs, old), encoding="utf-8")
    print(f"wrote {out} and the figures in {fig_dir}")
    return 0


def configure(p: argparse.ArgumentParser) -> None:
    p.add_argument("--out", type=Path, default=Path("docs/sim-to-real.md"),
                   help="Markdown file (default docs/sim-to-real.md)")
    p.add_argument("--fig-dir", type=Path, default=Path("docs/figures/sim-to-real"),
                   help="folder for the figures (default docs/figures/sim-to-real)")
    p.add_argument("--scenario", default=SCENARIO, help=f"the scenario to vary (default {SCENARIO})")
    from quadfmu.orchestrator.command import add_model_options
    add_model_options(p)
