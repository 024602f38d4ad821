"""Time from fmi2Instantiate to the end of the first fmi2DoStep in a fresh C host process,
run by hand (not a test: timings are never asserted):

    python -m tests.first_step [--repeat 7]

For each of the lemniscate's four FMUs, in the normal build (a clean environment, ``env -i
PATH=/usr/bin:/bin``: the loader loads the recorded Python) and in the standalone build
(every Python of the machine hidden, see tests/hidden_python.py: the loader starts the
bundled one), ``tests/c_host/fmi_first_step.c`` (compiled with gcc) is started ``--repeat``
times; prints the median and the range in milliseconds. The interpreter's start-up is in
the first FMU's time; a second FMU in the same process finds it running.
"""
from __future__ import annotations

import argparse
import shutil
import statistics
import subprocess
import sys
import tempfile
import zipfile
from pathlib import Path

HERE = Path(__file__).resolve().parent
FOUR = ("QuadPlant", "QuadReference", "QuadPositionController", "QuadAttitudeController")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m tests.first_step", description=__doc__.split("\n\n")[0])
    ap.add_argument("--repeat", type=int, default=7, help="fresh processes per FMU and build (default 7)")
    args = ap.parse_args(argv)
    import fmpy
    from fmpy import read_model_description

    from quadfmu.fmus import build
    from tests import hidden_python

    gcc = shutil.which("gcc")
    if gcc is None:
        print("first_step: gcc is not installed", file=sys.stderr)
        return 2
    why = hidden_python.available()
    builds = {"normal": build.ensure_built()}
    if why is None:
        builds["standalone"] = build.ensure_built(standalone=True)
    else:
        print(f"first_step: standalone build left out: {why}")
    with tempfile.TemporaryDirectory(prefix="quadfmu-first-step-") as tmp:
        tmp = Path(tmp)
        exe = tmp / "fmi_first_step"
        subprocess.run([gcc, "-std=c99", "-O2", f"-I{Path(fmpy.__file__).parent / 'c-code'}", "-o", str(exe),
                        str(HERE / "c_host" / "fmi_first_step.c"), "-ldl"], check=True)
        print(f"| FMU | build | median [ms] | min .. max [ms] | runs |")
        print("|---|---|---|---|---|")
        for name in FOUR:
            for kind, fmus in builds.items():
                md = read_model_description(str(fmus[name]), validate=False)
                d = tmp / f"{kind}-{name}"
                with zipfile.ZipFile(fmus[name]) as zf:
                    zf.extractall(d)
                cmd = [str(exe), str(d / "binaries" / "linux64" / f"{md.coSimulation.modelIdentifier}.so"),
                       (d / "resources").as_uri(), md.guid]
                times = []
                for _ in range(args.repeat):
                    if kind == "standalone":
                        p = hidden_python.run(cmd, timeout=120)
                    else:
                        p = subprocess.run(cmd, env={"PATH": "/usr/bin:/bin"}, capture_output=True, text=True,
                                           timeout=120)
                    if p.returncode != 0:
                        print(f"first_step: {kind} {name}: exit {p.returncode}: {p.stdout}{p.stderr}", file=sys.stderr)
                        return 1
                    times.append(float(p.stdout.split("first_step_ms", 1)[1].split()[0]))
                print(f"| {name} | {kind} | {statistics.median(times):.0f} | {min(times):.0f} .. {max(times):.0f} "
                      f"| {len(times)} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
