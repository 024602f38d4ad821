"""The environment a non-Python FMI host needs for the quadfmu FMUs, and the
``quadfmu host-env`` subcommand.

    quadfmu host-env [--format sh|json|lines] [--preload] [--packages a,b]

A quadfmu FMU runs its slave in a CPython (>= 3.10, with a shared libpython) of the
process that loads it; its Python code needs only the standard library (its models and
pythonfmu's runtime are inside the FMU).

FMUs built with a C compiler have quadfmu's loader as their Linux binary (see
``quadfmu.fmus.loader``): in a host that is not Python it loads the libpython that the
build recorded, so on the build machine such a host needs no environment at all. On
another machine, where that Python is not installed at the same place, one variable
points the loader to a Python:

``QUADFMU_PYTHON``
    the installation prefix (``sys.base_prefix``) of a CPython >= 3.10 with a shared
    libpython, or the path of that libpython.

FMUs built without a C compiler have pythonfmu's own binary, which has no dependency
entry on libpython. A host that is not Python then needs (``--preload``):

``LD_PRELOAD``
    the shared libpython (``libpython3.X.so.1.0``), loaded globally before the FMU (on
    macOS, ``DYLD_INSERT_LIBRARIES``);
``PYTHONHOME``
    that Python's installation prefix (``sys.base_prefix``), where the embedded
    interpreter finds its standard library;
``PYTHONPATH``
    only for packages named with ``--packages`` that live outside that installation (the
    quadfmu FMUs need none).

These are printed for the Python running ``quadfmu host-env``. They must be in the host's
environment when it starts (LD_PRELOAD is read by the dynamic loader at program start),
e.g. in the shell that launches MATLAB or OMEdit.
"""
from __future__ import annotations

import argparse
import importlib.util
import json
import os
import shlex
import sys
import sysconfig
from dataclasses import dataclass, field
from pathlib import Path

__all__ = ["HostEnv", "HostEnvError", "host_env", "libpython", "configure", "command", "DEFAULT_PACKAGES", "LOADER_VAR"]

#: Python packages the FMUs import beyond the standard library and what they bundle: none.
DEFAULT_PACKAGES: tuple[str, ...] = ()
LOADER_VAR = "QUADFMU_PYTHON"


class HostEnvError(Exception):
    """This Python cannot host the FMUs in another program (e.g. no shared libpython)."""


def libpython() -> Path:
    """The shared libpython of this interpreter, found through sysconfig."""
    from quadfmu.fmus.loader import libpython as find

    lib = find()
    if lib is None:
        why = "it was built without --enable-shared" if not sysconfig.get_config_var("Py_ENABLE_SHARED") \
            else "its shared library file was not found"
        raise HostEnvError(f"this Python ({sys.executable}) has no shared libpython: {why}; a host "
                           f"that is not Python cannot load FMUs with it")
    return lib


def _package_dirs(packages) -> tuple[list[str], list[str]]:
    """The folders that hold the packages (in order, unique), and the missing packages."""
    dirs: list[str] = []
    missing: list[str] = []
    for name in packages:
        spec = importlib.util.find_spec(name)
        if spec is None:
            missing.append(name)
            continue
        if spec.submodule_search_locations:
            d = Path(list(spec.submodule_search_locations)[0]).resolve().parent
        elif spec.origin:
            d = Path(spec.origin).resolve().parent
        else:
            missing.append(name)
            continue
        if str(d) not in dirs:
            dirs.append(str(d))
    return dirs, missing


def _home_site_dirs() -> set[str]:
    """The site-packages folders an interpreter with PYTHONHOME = base prefix searches itself."""
    out = set()
    for scheme_key in ("purelib", "platlib"):
        try:
            p = sysconfig.get_path(scheme_key, vars={"base": sys.base_prefix, "platbase": sys.base_prefix})
        except KeyError:
            continue
        if p:
            out.add(str(Path(p).resolve()))
    return out


@dataclass
class HostEnv:
    python: str
    version: str
    libpython: str
    pythonhome: str
    pythonpath: list[str]
    packages: dict[str, str] = field(default_factory=dict)     # name -> version
    preload: bool = False
    preload_var: str = "LD_PRELOAD"

    def variables(self) -> dict[str, str]:
        if not self.preload:
            return {LOADER_VAR: self.pythonhome}
        env = {self.preload_var: self.libpython, "PYTHONHOME": self.pythonhome}
        if self.pythonpath:
            env["PYTHONPATH"] = os.pathsep.join(self.pythonpath)
        return env

    def apply(self, env: dict[str, str] | None = None) -> dict[str, str]:
        """A copy of ``env`` (default os.environ) with these settings."""
        out = dict(os.environ if env is None else env)
        out.update(self.variables())
        return out


def host_env(packages=DEFAULT_PACKAGES, preload: bool = False) -> HostEnv:
    lib = libpython()
    dirs, missing = _package_dirs(packages)
    if missing:
        raise HostEnvError(f"this Python ({sys.executable}) lacks {', '.join(missing)} "
                           f"(pip install {' '.join(missing)})")
    home_dirs = _home_site_dirs()
    path = [d for d in dirs if d not in home_dirs]
    versions = {}
    for name in packages:
        try:
            from importlib.metadata import version
            versions[name] = version(name)
        except Exception:
            versions[name] = "?"
    return HostEnv(python=sys.executable, version=".".join(map(str, sys.version_info[:3])),
                   libpython=str(lib), pythonhome=sys.base_prefix, pythonpath=path, packages=versions,
                   preload=preload,
                   preload_var="DYLD_INSERT_LIBRARIES" if sys.platform == "darwin" else "LD_PRELOAD")


# --------------------------------------------------------------------------- CLI


def configure(p: argparse.ArgumentParser) -> None:
    p.add_argument("--format", choices=("sh", "json", "lines"), default="sh",
                   help="sh: export lines for a shell (default); json; lines: NAME=VALUE")
    p.add_argument("--preload", action="store_true",
                   help="the variables for FMUs built without quadfmu's loader (no C compiler at build "
                        "time): LD_PRELOAD and PYTHONHOME")
    p.add_argument("--packages", default=",".join(DEFAULT_PACKAGES),
                   help="Python packages the FMUs import beyond the standard library (the quadfmu FMUs: "
                        "none); with --preload their folders go to PYTHONPATH")


def command(args: argparse.Namespace) -> int:
    """``host-env``."""
    from quadfmu.orchestrator.command import UsageError

    packages = [p.strip() for p in args.packages.split(",") if p.strip()]
    try:
        env = host_env(packages, preload=args.preload)
    except HostEnvError as e:
        raise UsageError(str(e)) from None
    variables = env.variables()
    if args.format == "json":
        print(json.dumps({"python": env.python, "version": env.version, "libpython": env.libpython,
                          "packages": env.packages, "environment": variables}, indent=2))
    elif args.format == "lines":
        for k, v in variables.items():
            print(f"{k}={v}")
    else:
        if env.preload:
            print("# For FMUs with pythonfmu's binary (built without a C compiler), in a non-Python FMI host")
        else:
            print("# For FMUs with quadfmu's loader, in a non-Python FMI host on a machine where the Python")
            print("# the build recorded is not installed (on the build machine nothing is needed)")
        print(f"# Python {env.version} ({env.python}), libpython {env.libpython}")
        for k, v in variables.items():
            print(f"export {k}={shlex.quote(v)}")
    return 0

