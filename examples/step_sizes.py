"""Our law against the componentwise baseline [40] over communication step sizes.

    python examples/step_sizes.py [--step-sizes 0.02 0.01 0.005] [--stop-time S]

Flies the step of Figure 10c (scenarios/step-5-0-0.toml: 5 m along x from hover) with each
step size h, for the paper's law and the componentwise saturation, in-process, and prints
how each run ended and when ||e_p|| reached 5 cm and stayed below (the scenario's
settle_5cm_s). The paper's claim (Fig. 10) is that ours gets there first; at a large h the
sampled attitude loop with the (80) gains is no longer stable, and the run says so.
"""
import argparse
import math

import quadfmu


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--step-sizes", type=float, nargs="+", default=[0.02, 0.01, 0.005])
    parser.add_argument("--stop-time", type=float, default=None, help="default: the scenario's")
    args = parser.parse_args(argv)

    print(f"{'h [s]':>7}  {'variant':<14} {'status':<10} {'settled to 5 cm at [s]':>22}")
    rows = []
    for h in args.step_sizes:
        sc = quadfmu.load_scenario("step-5-0-0", step_size=h)
        if args.stop_time is not None:
            sc.stop_time = args.stop_time
        result = quadfmu.run(sc, in_process=True)
        for variant, r in result.variants.items():
            settle = r.metrics["settle_5cm_s"]
            shown = f"{settle:.3f}" if r.status == "completed" and math.isfinite(settle) else "-"
            print(f"{h:>7g}  {variant:<14} {r.status:<10} {shown:>22}")
            rows.append((h, variant, r.status, settle))
    for h in args.step_sizes:
        settled = {v: s for hh, v, st, s in rows if hh == h and st == "completed" and math.isfinite(s)}
        if {"ours", "componentwise"} <= set(settled):
            ours, base = settled["ours"], settled["componentwise"]
            verdict = "ours first" if ours < base else "the baseline first"
            print(f"h = {h:g} s: {verdict} ({ours:.3f} s against {base:.3f} s)")
        else:
            print(f"h = {h:g} s: not every run completed and settled")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
