"""A small Monte Carlo campaign: the lemniscate with a vehicle mass the controller does not know.

    python examples/mass_monte_carlo.py [--samples N] [--workers W] [--out DIR]

Draws the plant's mass from uniform(0.5, 0.6) kg (the position controller keeps the paper's
0.55 kg) and flies the lemniscate once per draw with quadfmu.sweep, through the FMUs. Prints
each run's mass, status and final ||e_p||, sorted by mass, and how many met every criterion:
the integral action absorbs a small mass error (Remark 4), a larger one costs the exact
model's precision (docs/sweeps.md has the 99-run map).
"""
import argparse
from pathlib import Path

import quadfmu


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--samples", type=int, default=12)
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--workers", type=int, default=None, help="default: one per core")
    parser.add_argument("--out", type=Path, default=Path("out/examples/mass-monte-carlo"))
    args = parser.parse_args(argv)

    rows = quadfmu.sweep("lemniscate", sample={"plant.m": "uniform(0.5, 0.6)"}, samples=args.samples,
                         seed=args.seed, workers=args.workers, out=args.out, overwrite=True,
                         plots=False)
    print(f"{'m [kg]':>8}  {'m error':>8}  {'status':<10} {'final ||e_p|| [mm]':>18}  passed")
    for row in sorted(rows, key=lambda r: r["plant.m"]):
        m = row["plant.m"]
        print(f"{m:8.4f}  {100 * (m - 0.55) / 0.55:+7.2f}%  {row['status']:<10} "
              f"{1e3 * row['metric:final_error_m']:18.4f}  {row['passed']}")
    print(f"{rows.passed} of {len(rows)} runs met every criterion; rows in {rows.out / 'runs.csv'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
