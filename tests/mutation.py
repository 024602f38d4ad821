"""Mutation check of the core math: does the suite tell a wrong law from the right one?

    python -m tests.mutation [--only ID ...] [--list] [--timeout S] [--json FILE]

run from the repository root. Each mutant below is one single-line change of the core math
(a sign, a factor, a dropped term) in the plant, the position law and its saturation, the
attitude law or the baselines, named by the equation it breaks. For each, the tree is copied
to a temporary directory, the line is changed in the copy, the copy is put first on the
import path as ``quadfmu``, and the fast tests that concern that part are run there
(``SUITES``; the in-process lemniscate stands for the FMU flight, with which it is
bit-identical). A mutant is killed when at least one of its tests fails (or the run times
out); the report lists the failing tests of each. Before the mutants, every suite must pass
on the unchanged copy.

Exit code 0 when every mutant is killed, 1 when one survives, 2 when the unchanged tree
fails its own tests or a mutant's line is not found (the list must follow the code). This
check is not part of ``python -m pytest`` (it takes tens of minutes); run it by hand or as
its own CI step.
"""
from __future__ import annotations

import argparse
import json
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
PACKAGES = ("paper", "plant", "controllers", "fmus", "orchestrator", "interop", "report", "scenarios")

FLIGHT = ["tests/test_lemniscate.py::test_thrust_and_usat_bounds_hold_at_every_step",
          "tests/test_lemniscate.py::test_tracking_error_decays_as_an_exact_model_implies",
          "tests/test_lemniscate.py::test_lemniscate_meets_every_criterion[in-process]"]
SUITES = {
    "position": ["tests/test_position_controller.py", "tests/test_remark2.py", "tests/test_lyapunov.py",
                 "tests/test_attitude_controller.py", *FLIGHT],
    "saturation": ["tests/test_position_controller.py", "tests/test_baselines.py", "tests/test_lyapunov.py",
                   *FLIGHT],
    "attitude": ["tests/test_attitude_controller.py", "tests/test_lyapunov.py", *FLIGHT],
    "baselines": ["tests/test_baselines.py"],
    "plant": ["tests/test_plant.py", "tests/test_plant_bias_frame.py", "tests/test_lyapunov.py", *FLIGHT],
    # the Section 6 models, through their own tests and their FMUs
    "rotors": ["tests/test_rotors.py", "tests/test_section6_fmu_parameters.py", "tests/test_sim_to_real.py"],
    "sensors": ["tests/test_sensors.py", "tests/test_section6_fmu_parameters.py", "tests/test_sim_to_real.py"],
    "wind": ["tests/test_wind.py", "tests/test_section6_fmu_parameters.py", "tests/test_sim_to_real.py"],
}


@dataclass(frozen=True)
class Mutant:
    id: str
    file: str          # repository-relative
    line: str          # a substring that identifies the line (unique in the file)
    old: str           # replaced by new everywhere in that line
    new: str
    what: str          # what is broken, in the paper's terms
    suite: str
    regex: bool = False   # old is a regular expression


P, S, A, B, PL = ("controllers/position.py", "controllers/saturation.py", "controllers/attitude.py",
                  "controllers/baselines.py", "plant/dynamics.py")
RO, SE, WI = "plant/rotors.py", "plant/sensors.py", "plant/wind.py"
MUTANTS = [
    # --- position law, extraction and rates: (8)-(9), (32)-(39), (45)-(48), (67)
    Mutant("pos-e_p", P, "e_p = (p[0] - p_d[0]", "p[0] - p_d[0]", "p_d[0] - p[0]",
           "(8) e_p_x with the opposite sign", "position"),
    Mutant("pos-x_v", P, "x_v = (Rv[0] - v_d[0]", "- v_d", "+ v_d", "(9), (A5) x_v = R v + v_d", "position"),
    Mutant("pos-thrust-32", P, "T = m * (u_t3 - u3)", "u_t3 - u3", "u_t3 + u3", "(32) T = m (u_t3 + u3)", "position"),
    Mutant("pos-disc-32", P, "disc = t[0] * t[0]", "- u2 * u2", "+ u2 * u2",
           "(32) ||t||^2 - u1^2 + u2^2 under the root", "position"),
    Mutant("pos-c1-33", P, "c1 = (t[0] - u1)", "(t[0] - u1)", "(t[0] + u1)", "(33) c1 numerator t1 + u_t1", "position"),
    Mutant("pos-c2-33", P, "c2 = (u2 - t[1])", "(u2 - t[1])", "(u2 + t[1])", "(33) c2 numerator u_t2 + t2", "position"),
    Mutant("pos-q_tp-33", P, "q_tp = (c2 * den", "-c1 * c2 * den", "c1 * c2 * den",
           "(33) third component +c1 c2", "position"),
    Mutant("pos-q_d-36", P, "q_d = qmul(q_psi, q_tp)", "qmul(q_psi, q_tp)", "qmul(q_tp, q_psi)",
           "(36) q_d = q_theta_phi_d (x) q_psi_d", "position"),
    Mutant("pos-w_d-psi-39", P, "w = (phi_d - psi_d * sth,", "phi_d - psi_d * sth", "phi_d + psi_d * sth",
           "(39) the psi term of w_d_x with the opposite sign", "position"),
    Mutant("pos-w_d_dot-39", P, "wd = (phi_dd - psi_dd * sth - psi_d * theta_d * cth,",
           " - psi_d * theta_d * cth,", ",", "(39) a product-rule term of w_d_dot_x dropped", "position"),
    Mutant("pos-k_min-48", P, "branch3 = (self.T_max / self.m - n, -nd, -ndd)",
           "(self.T_max / self.m - n,", "(3.4 * (self.T_max / self.m - n),",
           "(48) k_min's thrust branch 3.4 times too large", "position"),
    Mutant("pos-u2-45", P, "s2 = (kap2 * u2[0], kap2 * u2[1], kap2 * u2[2])", "kap2 *", "-kap2 *",
           "(45) the integral term with the opposite sign", "position"),
    Mutant("pos-u1-45", P, "u1 = (k_p * e_p[0] + k_v * x_v[0]", "k_p * e_p[2] + k_v * x_v[2]",
           "k_p * e_p[2] - k_v * x_v[2]", "(45) u1_z = k_p e_p - k_v x_v", "position"),
    Mutant("pos-cc-46", P, "cc = C * k_v / k_p - B", "- B", "+ B", "(46) the s1 coefficient c k_v / k_p + b",
           "position"),
    Mutant("pos-y-46", P, "y = (A * s1[0] - B * x_v[0]", "- B * x_v", "+ B * x_v", "(46) M (a s1 + b x_v)",
           "position"),
    Mutant("pos-eta-46", P, "eta_dot = (k_v * My[0] + cc * s1[0] + C * x_v[0],", "+ C * x_v[0]",
           "- C * x_v[0]", "(46) the c x_v term with the opposite sign", "position"),
    Mutant("pos-x_v_dot", P, "x_v_d = (-Tm * Re3[0] - a_d[0]", "g - Tm * Re3[2]", "g + Tm * Re3[2]",
           "the thrust's acceleration in x_v_dot with the opposite sign (z)", "position"),
    Mutant("pos-u_sat_dot", P, "u_satd = (Rt_usld[0] - wxu[0]", "- wxu", "+ wxu",
           "d/dt R^T = -[w x] R^T with the opposite sign", "position"),
    Mutant("pos-T_dot-32", P, "Tmd = u_t3d - u_satd[2]", "u_t3d - u_satd[2]", "u_t3d + u_satd[2]",
           "d/dt (32) with the opposite sign of u3_dot", "position"),
    Mutant("pos-K_delta-67", P, "            return K, Kd", "return K, Kd", "return tuple(-x for x in K), Kd",
           "(67) K_Delta returned with the opposite sign", "position"),
    Mutant("pos-K_delta-full", P, "return ((K[0] + k_v * My[0], K[1] + k_v * My[1]", "K[0] + k_v * My[0]",
           "K[0] - k_v * My[0]", "the M term of the gradient of (A8) with the opposite sign", "position"),
    Mutant("pos-K_delta_dot", P, "K_delta_dot = (Rt_kdd[0] - wxK[0]", "- wxK", "+ wxK",
           "d/dt of the body-frame K_Delta with the opposite rotation term", "position"),
    # --- saturation (44), (47)
    Mutant("sat-kappa-44", S, "return math.pow(1.0 + rho, -1.0 / p), rho / (1.0 + rho), r", "-1.0 / p",
           "-2.0 / p", "(44) kappa = (1 + ||x||^p/k^p)^(-2/p) in the linear branch", "saturation"),
    Mutant("sat-M-47", S, "f = beta * (x[0] * y[0]", "f = beta *", "f = 0.5 * beta *",
           "(47) half the radial term of M in mul_jacobian", "saturation"),
    Mutant("sat-M_dot", S, "beta_d = p * beta * (1.0 - beta) * gamma", "(1.0 - beta)", "(1.0 + beta)",
           "d/dt beta of (47) in mul_jacobian_dot", "saturation"),
    Mutant("sat-s_dot-44", S, "return (kap * (xd[0] - bg * x[0]), kap * (xd[1]", "- bg *", "+ bg *",
           "d/dt (44) with the opposite radial term", "saturation"),
    Mutant("sat-s_ddot-44", S, "cx = bg * bg - p * beta", " - beta * gamma_d", "",
           "d2/dt2 (44) without the gamma_dot term", "saturation"),
    # --- attitude law (57)-(73)
    Mutant("att-e_q-57", A, "return qmul(qconj(q_d), q)", "qmul(qconj(q_d), q)", "qmul(q, qconj(q_d))",
           "(57) as printed, q (x) q_d^-1", "attitude"),
    Mutant("att-e_w-58", A, "e_w = (w[0] - Rwd[0]", "- Rwd", "+ Rwd", "(58) e_w = w + R~ w_d", "attitude"),
    Mutant("att-q_ve_dot-59", A, "q_ve_d = (0.5 * (q4e * e_w[0] + qxe[0])", "+ qxe", "- qxe",
           "(59) q_ve_dot = 1/2 (q4e I - [q_ve x]) e_w", "attitude"),
    Mutant("att-c-69", A, "c = (2 * k1 * c0[0], 2 * k1 * c0[1], 2 * k1 * c0[2])", "2 * k1", "-2 * k1",
           "(69), (70) the coupling term c with the opposite sign", "attitude"),
    Mutant("att-c_dot", A, "c_d = (2.0 * k1 * (a1[0] + a2[0]), 2.0 * k1 * (a1[1]", "2.0 * k1", "-2.0 * k1",
           "d/dt c in tau_n with the opposite sign", "attitude"),
    Mutant("att-theta-29", A, "theta = matTvec(R, (-a_d[0], -a_d[1], g - a_d[2]))",
           "(-a_d[0], -a_d[1], g - a_d[2])", "(a_d[0], a_d[1], a_d[2] - g)",
           "(29) theta = R^T (g e3 - p_d_ddot) with the opposite sign", "attitude"),
    Mutant("att-theta_dot", A, "theta_d = (-wxt[0] - Rtj[0]", "- Rtj", "+ Rtj",
           "theta_dot = -[w x] theta + R^T p_d_dddot", "attitude"),
    Mutant("att-tau_n-k_i", A, "tau_n = (sigma * (-c_d[0] - (1.0 + k_i[0]) * q_ve[0]", "(1.0 + k_i[0]) * q_ve[0]",
           "k_i[0] * q_ve[0]",
           "tau_n with K_i q_ve instead of (I + K_i) q_ve", "attitude"),
    Mutant("att-tau_n-no-integral", A, "tau_n = (sigma * (-c_d[0] - q_ve[0] - k_q[0]", "- q_ve[0]",
           "- (1.0 + k_i[0]) * q_ve[0]", "tau_n keeping K_i q_ve without the integral", "attitude"),
    Mutant("att-x3-70", A, "x3 = (sigma * e_w[0] + c[0] + k_q[0] * q_ve[0] + k_i[0]", " + c[0]", "",
           "(70) x3 without the coupling term", "attitude"),
    Mutant("att-ff-61", A, "inner = (tau_n[0] - ewxRwd[0] + Rwdd[0]", "- ewxRwd", "+ ewxRwd",
           "(61) the feed-forward e_w x R~ w_d with the opposite sign", "attitude"),
    Mutant("att-w_d_dot-61", A, "inner = (tau_n[0] - ewxRwd[0] + Rwdd[0]", r" \+ Rwdd\[\d\]", "",
           "(61) the w_d_dot term dropped", "attitude", regex=True),
    Mutant("att-gyro-61", A, "tau = (wJw[0] + Ji[0]", "wJw[", "-wJw[", "(61) -w x J w", "attitude"),
    Mutant("att-integrator-64", A, "self.q_i = (qi[0] + h * qv[0]", "+ h *", "- h *", "(64) q_i_dot = -q_ve",
           "attitude"),
    # --- baselines (Section 5)
    Mutant("base-nested-inner", B, "NESTED_INNER_RATIO = 0.5", "0.5", "0.25",
           "nested law's inner bound k_1/4 instead of k_1/2", "baselines"),
    Mutant("base-nested-sum", B, "y = (kv * x_v[0] + jin[0][0] * a[0]", "+ jin", "- jin",
           "nested law's inner term with the opposite sign", "baselines"),
    Mutant("base-bound-sqrt3", B, "c = share / SQRT3", "share / SQRT3", "share / 1.5",
           "per-axis bound eps k_min / 1.5 instead of / sqrt(3)", "baselines"),
    Mutant("base-robust-integral", B, "self._eta_dot = ctx[\"u1\"]", "ctx[\"u1\"]",
           "tuple(0.5 * x for x in ctx[\"u1\"])", "robust law's integral (10) at half rate", "baselines"),
    Mutant("base-sigma-44", B, "return math.pow(1.0 + rho, -1.0 / p), beta, beta / x", "-1.0 / p", "-1.0 / (2 * p)",
           "scalar (44) with the exponent -1/(2p)", "baselines"),
    # --- plant (2), (5)
    Mutant("plant-gravity-2", PL, "return (b[0], b[1], self.g + b[2])", "self.g + b[2]", "self.g - b[2]",
           "(2) the bias b_z with the opposite sign", "plant"),
    Mutant("plant-thrust-2", PL, "az = vx * wy - vy * wx + r13 * Gx + r23 * Gy + r33 * Gz - aT", "- aT", "+ aT",
           "(2) thrust along +e3 of the body", "plant"),
    Mutant("plant-body-bias", PL, "            ax += bx", "ax += bx", "ax -= bx",
           "a body-frame bias b_x entering (2) with the opposite sign", "plant"),
    # --- the Section 6 models: rotors, sensors, wind
    Mutant("rot-mixer-yaw", RO, "tuple(-kappa * s for s in spin))", "-kappa", "kappa",
           "the rotors' yaw torque with the opposite sign", "rotors"),
    Mutant("rot-mixer-roll", RO, "tuple(-y for _, y in pos),", "-y for", "y for",
           "the roll torque with the opposite sign (tau_x = -sum y_i f_i)", "rotors"),
    Mutant("rot-pwm-quadratic", RO, "return self.f_min + self._span * (d * d)", "(d * d)", "(d)",
           "the quadratic PWM law's levels spaced linearly", "rotors"),
    Mutant("rot-lag-end", RO, "return math.exp(-x), -math.expm1(-x) / x", "math.exp(-x),", "math.exp(-2.0 * x),",
           "the motor lag's decay e^(-2h/t_motor) over a step", "rotors"),
    Mutant("rot-lag-mean", RO, "return math.exp(-x), -math.expm1(-x) / x", ", -math.expm1(-x) / x",
           ", math.exp(-x)", "the realised thrust as the end value instead of the mean over the step", "rotors"),
    Mutant("rot-clip-upper", RO, "c = tuple(lo if x < lo else (hi if 0.0 < hi < x else x) for x in c)",
           "(hi if 0.0 < hi < x else x)", "x", "no upper rotor limit", "rotors"),
    Mutant("sens-latency", SE, "z, new = buf[0], True", "buf[0], True", "buf[-1], True",
           "the motion-capture sample of the wrong end of the latency buffer", "sensors"),
    Mutant("sens-gyro-bias", SE, "wm = (w[0] + b[0] + sw * n[6]", "w[1] + b[1]", "w[1] - b[1]",
           "the gyro bias subtracted on y", "sensors"),
    Mutant("sens-v-filter", SE, "a = math.exp(-self._wc * gap) if self._wc > 0.0 else 0.0", "-self._wc * gap",
           "-0.5 * self._wc * gap", "the velocity low-pass at half its cutoff", "sensors"),
    Mutant("sens-v-body", SE, "2.0 * (xy - wz_) * vx + (ww - xx + yy - zz) * vy", "2.0 * (xy - wz_) * vx",
           "2.0 * (xy + wz_) * vx", "the velocity estimate rotated by R instead of R^T (y row)", "sensors"),
    Mutant("wind-gust-decay", WI, "a = math.exp(-V * h / L[i])", "-V * h / L[i]", "-2.0 * V * h / L[i]",
           "Dryden gusts correlated over L / (2 V)", "wind"),
    Mutant("wind-drag", WI, "self.b = (bs[0] + k[0] * self.u[0]", "bs[1] + k[1] * self.u[1]",
           "bs[1] - k[1] * self.u[1]", "the wind's drag push on y with the opposite sign", "wind"),
    Mutant("plant-coriolis-2", PL, "vy * wz - vz * wy + r11 * Gx", "vy * wz - vz * wy", "vz * wy - vy * wz",
           "(2) -[w x] v with the opposite sign (x)", "plant"),
    Mutant("plant-gyro-5", PL, "cx = tx - (wy * hz - wz * hy)", "tx - (", "tx + (", "(5) +w x J w (x)", "plant"),
    Mutant("plant-qdot-5", PL, "0.5 * (qw * wx + qy * wz - qz * wy),", "+ qy * wz - qz * wy", "- qy * wz + qz * wy",
           "(5) q_dot with the inertial instead of the body rate (x)", "plant"),
]


# --------------------------------------------------------------------------- running

def _copy_tree(src: Path, dest: Path) -> None:
    """Copy the sources of ``src`` to ``dest`` and make ``dest/_import/quadfmu`` the package
    built from them (what pip's package-dir mapping does for an installed tree)."""
    ignore = shutil.ignore_patterns(".git", "__pycache__", ".pytest_cache", ".hypothesis", "out", "*.png",
                                    "*.fmu", "*.egg-info", "build", "dist", "_import", "_cache")
    shutil.copytree(src, dest, ignore=ignore, symlinks=True)
    pkg = dest / "_import" / "quadfmu"
    pkg.mkdir(parents=True)
    for module in (dest / "app").glob("*.py"):      # the package root: __init__, cli, bench
        (pkg / module.name).symlink_to(module)
    for name in PACKAGES:
        (pkg / name).symlink_to(dest / name, target_is_directory=True)


def mutate(m: Mutant, text: str) -> str:
    """The text of m.file with the mutant's line changed; ValueError if that line is not
    exactly once in the text or the change does not apply."""
    lines = text.split("\n")
    hits = [i for i, ln in enumerate(lines) if m.line in ln]
    if len(hits) != 1:
        raise ValueError(f"{m.id}: {len(hits)} lines of {m.file} contain {m.line!r}")
    i = hits[0]
    pattern = m.old if m.regex else re.escape(m.old)
    new, n = re.subn(pattern, lambda _: m.new, lines[i])
    if n == 0 or new == lines[i]:
        raise ValueError(f"{m.id}: {m.old!r} does not occur in line {i + 1} of {m.file}")
    lines[i] = new
    return "\n".join(lines)


def run_tests(tree: Path, tests: list[str], timeout: float) -> tuple[str, list[str], float]:
    """('passed' | 'failed' | 'timeout' | 'error', failing test ids, seconds)."""
    env = dict(os.environ)
    env["PYTHONPATH"] = str(tree / "_import") + os.pathsep + env.get("PYTHONPATH", "")
    env["QUADFMU_CACHE"] = str(tree / "_cache")
    env["PYTHONDONTWRITEBYTECODE"] = "1"
    cmd = [sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", "--tb=no", "-rfE", *tests]
    t0 = time.perf_counter()
    try:
        r = subprocess.run(cmd, cwd=tree, env=env, capture_output=True, text=True, timeout=timeout)
    except subprocess.TimeoutExpired:
        return "timeout", [], time.perf_counter() - t0
    dt = time.perf_counter() - t0
    failed = [ln.split(" ", 1)[1].split(" - ")[0] for ln in r.stdout.splitlines()
              if ln.startswith(("FAILED ", "ERROR "))]
    if r.returncode == 0:
        return "passed", [], dt
    if r.returncode == 1 and failed:
        return "failed", failed, dt
    return "error", failed or [f"pytest exit {r.returncode}: " + (r.stdout + r.stderr).strip()[-300:]], dt


def _imports_the_copy(tree: Path) -> bool:
    env = dict(os.environ, PYTHONPATH=str(tree / "_import"))
    out = subprocess.run([sys.executable, "-c", "import quadfmu.controllers.position as m; print(m.__file__)"],
                         cwd=tree, env=env, capture_output=True, text=True).stdout.strip()
    return out.startswith(str(tree))


def _short(test: str) -> str:
    return test.replace("tests/", "").replace(".py::", "::")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m tests.mutation", description=__doc__.split("\n\n")[0])
    ap.add_argument("--only", nargs="+", metavar="ID", help="run these mutants only")
    ap.add_argument("--list", action="store_true", help="list the mutants and exit")
    ap.add_argument("--timeout", type=float, default=600.0, help="seconds per test run (a timeout kills)")
    ap.add_argument("--json", type=Path, help="write the results there")
    args = ap.parse_args(argv)
    mutants = [m for m in MUTANTS if not args.only or m.id in args.only]
    if args.list:
        for m in mutants:
            print(f"{m.id:24s} {m.file:26s} {m.what}")
        return 0
    if args.only and len(mutants) != len(set(args.only)):
        print(f"unknown mutant id among {args.only}", file=sys.stderr)
        return 2
    t_start = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="quadfmu-mutation-") as tmp:
        base = Path(tmp) / "base"            # the tree as it is now: every mutant starts from it
        _copy_tree(ROOT, base)
        if not _imports_the_copy(base):
            print("the copy of the tree is not the quadfmu that gets imported", file=sys.stderr)
            return 2
        for m in mutants:                     # every line must be found before anything runs
            try:
                mutate(m, (base / m.file).read_text())
            except ValueError as e:
                print(e, file=sys.stderr)
                return 2
        for suite in sorted({m.suite for m in mutants}):
            status, failed, dt = run_tests(base, SUITES[suite], args.timeout)
            print(f"unchanged tree, {suite} tests: {status} ({dt:.0f} s)", flush=True)
            if status != "passed":
                print("  " + "\n  ".join(failed), file=sys.stderr)
                return 2
        results = []
        for n, m in enumerate(mutants, 1):
            tree = Path(tmp) / f"m{n}"
            _copy_tree(base, tree)
            (tree / m.file).write_text(mutate(m, (tree / m.file).read_text()))
            status, failed, dt = run_tests(tree, SUITES[m.suite], args.timeout)
            shutil.rmtree(tree)
            killed = status != "passed"
            results.append({"id": m.id, "file": m.file, "what": m.what, "suite": m.suite,
                            "killed": killed, "status": status, "tests": failed, "seconds": round(dt, 1)})
            by = ", ".join(_short(f) for f in failed[:4]) + (f" (+{len(failed) - 4} more)" if len(failed) > 4 else "")
            print(f"[{n:2d}/{len(mutants)}] {'KILLED  ' if killed else 'SURVIVED'} {m.id:24s} {dt:5.0f} s  "
                  f"{m.what}" + (f"\n        by {by}" if by else ""), flush=True)
    wall = time.perf_counter() - t_start
    killed = sum(r["killed"] for r in results)
    print(f"\n{killed} / {len(results)} mutants killed in {wall / 60:.1f} min")
    for r in results:
        if not r["killed"]:
            print(f"  survived: {r['id']} ({r['file']}): {r['what']}")
    if args.json:
        args.json.write_text(json.dumps({"killed": killed, "total": len(results), "wall_s": round(wall, 1),
                                         "mutants": results}, indent=1) + "\n")
    return 0 if killed == len(results) else 1


if __name__ == "__main__":
    sys.exit(main())
