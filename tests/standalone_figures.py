"""The figures of docs/standalone.md, run by hand (not a test: timings are never asserted):

    python -m tests.standalone_figures [--repeat 7]

Sizes: each standalone FMU's size, and how its compressed bytes split into the bundled
libpython, the standard-library zip, the extension modules (lib-dynload/ and deps/), the
models (the build's quadfmu package, source and compiled) and the rest (pythonfmu's
binaries, its Python package, the loader, the model description).

Start-up: the time from fmi2Instantiate to the end of the first fmi2DoStep in a fresh C
host process. For four of the lemniscate's FMUs (FOUR), in the normal build (a clean environment, ``env -i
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
FOUR = ("QuadPlant", "QuadReference", "QuadPositionController", "QuadAttitudeController")  # the first-step timings


def sizes(fmu: Path) -> dict[str, int]:
    """Compressed bytes of a standalone FMU by part (see the module's doc)."""
    from quadfmu.fmus.loader import runtime
    out = dict.fromkeys(("libpython", "zip", "extensions", "models", "rest"), 0)
    folder = f"resources/{runtime.FOLDER}/"
    with zipfile.ZipFile(fmu) as zf:
        for item in zf.infolist():
            n = item.filename
            if n.startswith(folder + "libpython"):
                key = "libpython"
            elif n.startswith(folder) and n.endswith(".zip"):
                key = "zip"
            elif n.startswith(folder + "lib-dynload/") or n.startswith(folder + "deps/"):
                key = "extensions"
            elif n.startswith("resources/quadfmu_") and "/" in n[len("resources/"):]:
                key = "models"
            else:
                key = "rest"
            out[key] += item.compress_size
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m tests.standalone_figures", description=__doc__.split("\n\n")[0])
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
    if "standalone" in builds:
        print("| FMU | size [MB] | libpython | stdlib zip | extension modules | models | rest |")
        print("|---|---|---|---|---|---|---|")
        for name, path in builds["standalone"].items():
            parts = sizes(path)
            print(f"| {name} | {path.stat().st_size / 1e6:.2f} | " +
                  " | ".join(f"{parts[k] / 1e6:.2f}" for k in ("libpython", "zip", "extensions", "models", "rest")) +
                  " |")
        print()
    with tempfile.TemporaryDirectory(prefix="quadfmu-first-step-") as tmp:
        tmp = Path(tmp)
        exe = tmp / "fmi_first_step"
        subprocess.run([gcc, "-std=c99", "-O2", f"-I{Path(fmpy.__file__).parent / 'c-code'}", "-o", str(exe),
                        str(HERE / "c_host" / "fmi_first_step.c"), "-ldl"], check=True)
        print("| FMU | build | fmi2Instantiate to first doStep, median [ms] | min .. max [ms] | runs |")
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
