"""``python -m quadfmu.report.fidelity``: the implemented law against the paper's analysis.

    python -m quadfmu.report.fidelity [--scenario scenarios/lemniscate-split.toml] [--out FILE]

Prints two Markdown tables (and writes them to FILE with ``--out``):

1. The three forms of K_Delta (the position controller's ``coupling``: "paper", (67) as
   printed; "full", the gradient of V_s1 (A8); "off", 0). Per form: the lemniscate's tracking
   metrics (the scenario flown in-process, bit-identical to the FMU run), the largest
   |V3_dot - (74)| that the form leaves on the lemniscate, -k1 (G - K_Delta)^T R Delta from the
   recorded signals (quadfmu.report.lyapunov), and along the saturated entry of the Lyapunov
   test (tests/test_lyapunov.py: level hover 1.45 m from the reference, commands every 1 ms,
   the angular-acceleration loop of w_d_dot solved exactly) the largest |V3_dot - (74)|, V3_dot
   by central differences along the closed-loop vector field.
2. The stand-in for the vehicle's angular acceleration in w_d_dot (``w_dot_estimate``:
   "previous", the last sample's w_d_dot; "feedforward", R~ w_d_dot - e_w x R~ w_d): its error
   against the angular acceleration the plant actually has under the recorded torque,
   J^-1 (tau - w x J w), on the lemniscate, the tracking metrics, and the largest
   |V3_dot - (74)| along the saturated entry when the law uses that stand-in (full K_Delta).
"""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

from quadfmu.controllers.attitude import BacksteppingAttitudeController
from quadfmu.controllers.position import COUPLINGS, W_DOT_ESTIMATES, SaturatedPositionController
from quadfmu.plant.dynamics import QuadrotorPlant
try:
    from . import lyapunov as L          # integrates V_s1 (A8) with scipy, a test extra
except ModuleNotFoundError as e:
    L, _MISSING = None, e.name

ROOT = Path(__file__).resolve().parent.parent
LEMNISCATE = ROOT / "scenarios" / "lemniscate-split.toml"   # the paper's loop, no prediction


def fly_scenario(path: Path, **position_parameters):
    """The scenario flown in-process with these position-controller parameters changed."""
    from quadfmu.fmus import build
    from quadfmu.orchestrator import read_scenario, run_scenario
    sc = read_scenario(path)
    sc.fmus["controller"].parameters.update(position_parameters)
    run = run_scenario(sc, resolver=build.slave_classes(), in_process=True, plots=False)
    if run.status != "completed":
        raise RuntimeError(f"{path}: {run.status}: {run.message}")
    return sc, run


def _vec(run, name):
    return np.column_stack([run.signal(f"{name}_{a}") for a in "xyz"])


def _quat(run, name):
    return np.column_stack([run.signal(f"{name}_{i}") for i in (1, 2, 3, 4)])


def recorded_samples(run, t0: float):
    """Lyapunov Samples from the recorded rows with t >= t0 (row k: every signal at t_k)."""
    t = run.time
    p, v, q, w = _vec(run, "plant.p"), _vec(run, "plant.v"), _quat(run, "plant.q"), _vec(run, "plant.w")
    p_d, v_d, a_d = _vec(run, "reference.p_d"), _vec(run, "reference.v_d"), _vec(run, "reference.a_d")
    eta, K = _vec(run, "controller.eta"), _vec(run, "controller.K_delta")
    k_min = run.signal("controller.k_min")
    e_q, e_w, q_i = _quat(run, "attitude.e_q"), _vec(run, "attitude.e_w"), _vec(run, "attitude.q_i")
    sigma = run.signal("attitude.sigma")
    return [L.Sample(t=t[k], p=tuple(p[k]), v=tuple(v[k]), q=tuple(q[k]), w=tuple(w[k]), p_d=tuple(p_d[k]),
                     v_d=tuple(v_d[k]), a_d=tuple(a_d[k]), eta=tuple(eta[k]), k_min=k_min[k], K_delta=tuple(K[k]),
                     e_q=tuple(e_q[k]), e_w=tuple(e_w[k]), q_i=tuple(q_i[k]), sigma=sigma[k])
            for k in range(len(t)) if t[k] >= t0]


def tracking(run):
    """RMSE per axis from 15 s, over the second lap, final ||e_p||, largest ||e_p|| after 12 s."""
    m = run.metrics
    return (m["rmse_m"].value, m["rmse_lap2_m"].value, m["final_error_m"].value,
            m["max_error_lemniscate_m"].value, all(c.passed for c in run.criteria))


def entry_gap(coupling: str, exact: bool, w_dot_estimate: str = "previous", duration: float = 2.5,
              h: float = 1e-3) -> tuple[float, float]:
    """(largest |V3_dot - (74)|, largest |(74)|) along the saturated entry of tests/test_lyapunov.py."""
    pos = SaturatedPositionController(coupling=coupling, w_dot_estimate=w_dot_estimate)
    att = BacksteppingAttitudeController()
    plant = QuadrotorPlant(ground=False, p0=(0.0, 0.0, -0.5), substeps=1)
    loop = L.ClosedLoop(plant, pos, att, L.hover((-1.0, -1.0, -0.8)), exact_w_dot=exact)
    f = L.fly(loop, L.Lyapunov(pos, att), duration, h, rate_every=10)
    return float(np.abs(f.rate - f.rate_74).max()), float(np.abs(f.rate_74).max())


def w_dot_errors(sc, run, windows):
    """Per window (t0, t1): (max, median) of ||stand-in - J^-1 (tau - w x J w)||, rad/s^2."""
    P = sc.fmus["plant"].parameters
    J = np.array([[P.get("J_xx", 2.2e-3), P.get("J_xy", 0.0), P.get("J_xz", 0.0)],
                  [P.get("J_xy", 0.0), P.get("J_yy", 2.9e-3), P.get("J_yz", 0.0)],
                  [P.get("J_xz", 0.0), P.get("J_yz", 0.0), P.get("J_zz", 5.3e-3)]])
    form = sc.fmus["controller"].parameters.get("w_dot_estimate", "previous")
    t = run.time
    tau, w = _vec(run, "attitude.tau"), _vec(run, "plant.w")
    wdd, wd, e_w = _vec(run, "controller.w_d_dot"), _vec(run, "controller.w_d"), _vec(run, "attitude.e_w")
    q, q_d = _quat(run, "plant.q"), _quat(run, "controller.q_d")
    true = np.linalg.solve(J, (tau - np.cross(w, w @ J.T)).T).T
    if form == "previous":
        est = np.vstack([np.zeros(3), wdd[:-1]])
    else:
        est = np.empty_like(wdd)
        for k in range(len(t)):
            Rt = L.rotation(q[k]).T @ L.rotation(q_d[k])
            est[k] = Rt @ wdd[k] - np.cross(e_w[k], Rt @ wd[k])
    err = np.linalg.norm(est - true, axis=1)
    out = []
    for t0, t1 in windows:
        sel = (t >= t0) & (t <= t1)
        out.append((float(err[sel].max()), float(np.median(err[sel]))))
    return out


def _g(x, digits=3):
    return f"{x:.{digits}g}"


def _axes(v):
    return ", ".join(f"{1e3 * x:.3g}" for x in v)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m quadfmu.report.fidelity", description=__doc__.split("\n\n")[0])
    ap.add_argument("--scenario", type=Path, default=LEMNISCATE)
    ap.add_argument("--out", type=Path)
    args = ap.parse_args(argv)
    if L is None:
        print(f"{ap.prog}: needs {_MISSING} for the Lyapunov functions' reference integration "
              f"(install it: pip install '.[test]')", file=sys.stderr)
        return 2
    t_start = time.perf_counter()
    lines = ["| coupling (K_Delta) | RMSE from 15 s, x, y, z [mm] | lap-2 RMSE [mm] | final error [mm] | "
             "criteria | lemniscate: max |V3_dot - (74)| | saturated entry: max |V3_dot - (74)| |",
             "|---|---|---|---|---|---|---|"]
    scale = None
    for form in COUPLINGS:
        sc, run = fly_scenario(args.scenario, coupling=form)
        rmse, lap2, final, _, ok = tracking(run)
        pos = SaturatedPositionController(coupling=form)
        lyap = L.Lyapunov(pos, BacksteppingAttitudeController())
        left = max(abs(lyap.coupling_leftover(s)) for s in recorded_samples(run, 6.0))
        gap, sc74 = entry_gap(form, exact=True)
        scale = sc74 if form == "full" else scale
        lines.append(f"| `{form}` | {_axes(rmse)} | {_axes(lap2)} | {1e3 * final:.3g} | "
                     f"{'all pass' if ok else 'FAIL'} | {_g(left)} | {_g(gap)} |")
    lines.append("")
    lines.append(f"Largest |(74)| along the saturated entry (full): {_g(scale)}; on the lemniscate the gap is the "
                 "closed form -k1 (G - K_Delta)^T R Delta over t >= 6 s, on the entry V3_dot is taken by "
                 "central differences with the angular-acceleration loop of w_d_dot solved exactly.")
    lines.append("")
    windows = [(12.0, np.inf), (13.0, np.inf), (12.0 + 64.0 / 3.0, np.inf)]
    lines += ["| w_dot_estimate | error [rad/s^2], 12 s to end: max / median | 13 s to end | second lap | "
              "RMSE from 15 s [mm] | final error [mm] | saturated entry, full K_Delta: max |V3_dot - (74)| |",
              "|---|---|---|---|---|---|---|"]
    for est in W_DOT_ESTIMATES:
        sc, run = fly_scenario(args.scenario, w_dot_estimate=est)
        errs = w_dot_errors(sc, run, windows)
        rmse, _, final, _, ok = tracking(run)
        gap, _ = entry_gap("full", exact=False, w_dot_estimate=est)
        cells = " | ".join(f"{_g(a)} / {_g(b)}" for a, b in errs)
        lines.append(f"| `{est}` | {cells} | {_axes(rmse)} | {1e3 * final:.3g} | {_g(gap)} |")
    gap_exact, _ = entry_gap("full", exact=True)
    lines.append(f"| the true angular acceleration (analysis only) | – | – | – | | | {_g(gap_exact)} |")
    lines.append("")
    lines.append(f"(`python -m quadfmu.report.fidelity`, {time.perf_counter() - t_start:.0f} s)")
    text = "\n".join(lines) + "\n"
    print(text)
    if args.out:
        args.out.write_text(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
