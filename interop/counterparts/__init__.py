"""Native counterparts: FMUs written in C, not with pythonfmu, that take the place of quadfmu's
own in a slot (docs/swapping.md). They stand for a user's Modelica or Simulink export:

* ``CounterpartPlant`` (plant slot): a quadrotor rigid body with its own integrator
  (Dormand-Prince 5(4)) in ENU/FLU, a scalar-first quaternion, a world-frame velocity,
  Euler angle outputs and four rotor speeds as inputs; array-style names (``r[1]``, ``J[1,1]``);
* ``CounterpartAttitude`` (attitude slot): the paper's attitude law (57)-(73), written again
  in C from the equations, with Simulink-style bus-flattened names (``attitude_cmd.tau[1]``)
  and scalar-first quaternions.

Each is one C file and its ``modelDescription.xml`` in a folder of this package, with the
shared FMI 2.0 co-simulation interface ``fmi2_cosim.h``. :func:`build` compiles them with the
machine's C compiler (``$CC``, else cc, gcc or clang) against the FMI 2.0 headers that fmpy
ships in its package folder (``fmpy/c-code``, 2-clause BSD, Modelica Association) and packs
the ``.fmu``; :func:`ensure_built` caches them by the content of their sources.
``quadfmu counterparts --out DIR`` builds them from the command line.

The counterparts run with no Python in the host: they depend on libc and libm only.
"""
from __future__ import annotations

import argparse
import hashlib
import os
import shutil
import subprocess
import sys
import tempfile
import zipfile
from pathlib import Path

from quadfmu.fmus.loader import compiler

HERE = Path(__file__).resolve().parent
COMMON = HERE / "fmi2_cosim.h"
#: model name -> what it stands for
COUNTERPARTS = {
    "CounterpartPlant": "plant: ENU world, FLU body, scalar-first quaternion, world-frame velocity, Euler "
                        "angles out, four rotor speeds in, its own Dormand-Prince integrator",
    "CounterpartAttitude": "attitude controller: the paper's law (57)-(73) in C, Simulink-style bus-flattened "
                           "names, scalar-first quaternions",
}
#: the slot each counterpart fills
SLOT = {"CounterpartPlant": "plant", "CounterpartAttitude": "attitude"}

__all__ = ["COUNTERPARTS", "SLOT", "CounterpartUnavailable", "headers", "sources", "build", "build_all",
           "ensure_built", "configure", "command"]


class CounterpartUnavailable(Exception):
    """A counterpart cannot be built here (no C compiler, no FMI headers, a compile error); the
    message is one line."""


def headers() -> Path:
    """The folder of the FMI 2.0 C headers (fmpy's ``c-code``)."""
    try:
        import fmpy
    except ImportError:                         # pragma: no cover - fmpy is a dependency
        raise CounterpartUnavailable("fmpy is not installed: its package folder has the FMI 2.0 headers") from None
    folder = Path(fmpy.__file__).resolve().parent / "c-code"
    if not (folder / "fmi2Functions.h").is_file():
        raise CounterpartUnavailable(f"no FMI 2.0 headers in {folder} (fmi2Functions.h)")
    return folder


def sources(name: str) -> tuple[Path, Path]:
    """The C file and the modelDescription.xml of a counterpart."""
    if name not in COUNTERPARTS:
        raise CounterpartUnavailable(f"no counterpart named {name!r} (one of {', '.join(COUNTERPARTS)})")
    folder = HERE / name
    return folder / f"{name}.c", folder / "modelDescription.xml"


def _compile_command(cc: list[str], c_file: Path, out: Path) -> list[str]:
    return cc + ["-std=c99", "-O2", "-shared", "-fPIC", "-fvisibility=hidden", "-ffp-contract=off",
                 "-I", str(HERE), "-I", str(headers()), "-o", str(out), str(c_file), "-lm"]


def build(name: str, out_dir) -> Path:
    """Compile the counterpart ``name`` and pack ``out_dir/<name>.fmu``: the model description,
    the Linux binary and the sources (``sources/``). Raises :class:`CounterpartUnavailable`."""
    if not sys.platform.startswith("linux"):
        raise CounterpartUnavailable(f"the counterparts are built for Linux (binaries/linux64) only; this is "
                                     f"{sys.platform}")
    c_file, md = sources(name)
    cc = compiler()
    if cc is None:
        why = f"CC={os.environ['CC']!r} is not a command" if os.environ.get("CC") else \
            "no C compiler (cc, gcc or clang) found"
        raise CounterpartUnavailable(f"cannot build {name}: {why}")
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix="quadfmu_counterpart_") as tmp:
        so = Path(tmp) / f"{name}.so"
        try:
            p = subprocess.run(_compile_command(cc, c_file, so), capture_output=True, text=True, timeout=120)
        except (OSError, subprocess.TimeoutExpired) as e:
            raise CounterpartUnavailable(f"cannot build {name}: {cc[0]}: {e}") from None
        if p.returncode != 0 or not so.is_file():
            last = (p.stderr.strip().splitlines() or ["no output"])[-1]
            raise CounterpartUnavailable(f"cannot build {name}: {cc[0]} failed: {last}")
        fmu = out / f"{name}.fmu"
        partial = fmu.with_name(fmu.name + ".partial")
        with zipfile.ZipFile(partial, "w", zipfile.ZIP_DEFLATED) as zf:
            zf.write(md, "modelDescription.xml")
            info = zipfile.ZipInfo(f"binaries/linux64/{name}.so", (2020, 1, 1, 0, 0, 0))
            info.external_attr = 0o755 << 16
            info.compress_type = zipfile.ZIP_DEFLATED
            zf.writestr(info, so.read_bytes())
            zf.write(c_file, f"sources/{c_file.name}")
            zf.write(COMMON, f"sources/{COMMON.name}")
        os.replace(partial, fmu)
    return fmu


def build_all(out_dir, names=None) -> dict[str, Path]:
    """Build the counterparts (all, or those named) into ``out_dir``; name -> path."""
    return {n: build(n, out_dir) for n in (names or COUNTERPARTS)}


def _key() -> str:
    h = hashlib.sha256()
    for name in COUNTERPARTS:
        for f in sources(name):
            h.update(f.name.encode())
            h.update(f.read_bytes())
    h.update(COMMON.read_bytes())
    h.update(" ".join(compiler() or ["no compiler"]).encode())
    return h.hexdigest()[:16]


def ensure_built(cache_dir) -> dict[str, Path]:
    """The counterparts for the present sources, built once per content into ``cache_dir/<key>/``."""
    target = Path(cache_dir) / _key()
    paths = {n: target / f"{n}.fmu" for n in COUNTERPARTS}
    if all(p.is_file() for p in paths.values()):
        return paths
    Path(cache_dir).mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix="partial_", dir=cache_dir))
    try:
        build_all(tmp)
        target.mkdir(parents=True, exist_ok=True)
        for n, p in paths.items():
            os.replace(tmp / p.name, p)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    return paths


# --------------------------------------------------------------------------- command line


def configure(p: argparse.ArgumentParser) -> None:
    p.add_argument("--out", type=Path, required=True, help="folder for the .fmu files")
    p.add_argument("names", nargs="*", metavar="NAME",
                   help="counterparts to build (default: all): " + ", ".join(COUNTERPARTS))


def command(args: argparse.Namespace) -> int:
    """``quadfmu counterparts --out DIR [NAME ...]``: 0 when built, 2 (one line) when not."""
    try:
        for n in args.names:
            sources(n)
        built = build_all(args.out, args.names or None)
    except CounterpartUnavailable as e:
        print(f"quadfmu counterparts: {e}", file=sys.stderr)
        return 2
    width = max(len(n) for n in built)
    for n, path in built.items():
        print(f"{n:<{width}}  {path}  ({SLOT[n]} slot: {COUNTERPARTS[n]})")
    return 0
