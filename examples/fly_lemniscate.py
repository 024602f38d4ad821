"""Fly the paper's lemniscate (Section 5) and plot the position error.

    python examples/fly_lemniscate.py [--out DIR]

Runs scenarios/lemniscate.toml in-process (the FMUs' slave classes called directly: the same
numbers as through the FMUs, faster), prints the verdict, the RMSE per axis from 15 s (the
paper's Table 2 reports 0.037, 0.058, 0.019 m for the hardware flight), over each lap and the
final error, and draws e_p = p - p_d per axis into DIR/lemniscate_error.png.
"""
import argparse
from pathlib import Path

import matplotlib
import numpy as np

import quadfmu

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("out/examples"), help="folder for the figure")
    args = parser.parse_args(argv)

    result = quadfmu.run(quadfmu.load_scenario("lemniscate"), in_process=True)
    print(f"lemniscate: {result.status}, every criterion passed: {result.passed}")
    rmse = result.metrics["rmse_m"]
    print("RMSE from 15 s [mm]: " + ", ".join(f"{a} {1e3 * v:.2f}" for a, v in zip("xyz", rmse)))

    m = result.metrics
    print("RMSE over the first lap [mm]: " + ", ".join(f"{1e3 * v:.3f}" for v in m["rmse_lap1_m"]))
    print("RMSE over the second lap [mm]: " + ", ".join(f"{1e3 * v:.3f}" for v in m["rmse_lap2_m"]))
    print(f"final ||e_p||: {1e3 * m['final_error_m']:.4f} mm (the error keeps decaying, Theorem 4)")

    t = result.time
    e = np.column_stack([result.signals[f"plant.p_{a}"] - result.signals[f"reference.p_d_{a}"] for a in "xyz"])
    after = t >= 15.0
    print(f"largest ||e_p|| from 15 s: {1e3 * np.linalg.norm(e[after], axis=1).max():.2f} mm")

    args.out.mkdir(parents=True, exist_ok=True)
    fig, ax = plt.subplots(figsize=(8, 4))
    for i, a in enumerate("xyz"):
        ax.plot(t, e[:, i], label=f"e_p,{a}")
    ax.set_xlabel("t [s]")
    ax.set_ylabel("position error [m]")
    ax.set_ylim(-0.05, 0.05)
    ax.set_title("Lemniscate: position error e_p = p - p_d (the take-off leaves the axis)")
    ax.grid(alpha=0.3)
    ax.legend()
    path = args.out / "lemniscate_error.png"
    fig.savefig(path, dpi=100)
    print(f"figure: {path}")
    return 0 if result.passed else 1


if __name__ == "__main__":
    raise SystemExit(main())
