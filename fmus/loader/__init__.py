"""The clean-environment loader of the quadfmu FMUs (``fmi2_loader.c``), built with the
system C compiler when the FMUs are built.

A pythonfmu FMU's Linux library needs the symbols of libpython but has no dependency
entry on it, so a host that is not Python must preload libpython (``LD_PRELOAD``) and
point the interpreter to its home (``PYTHONHOME``). With the loader as the FMU's
``binaries/linux64/<id>.so`` (pythonfmu's library moves to ``<id>_pythonfmu.so``), the
FMU does that itself from ``resources/quadfmu-python.cfg``, which records the building
Python; ``QUADFMU_PYTHON`` (a Python installation prefix, or a libpython path) overrides
the record, for a machine whose Python lives elsewhere. In a process that already has a
Python (fmpy, libcosimpy, ecospy, this orchestrator) that Python is used, as before.
The loader also finalizes the interpreter at process exit in the order pythonfmu's
library needs, keeps one Python thread state per host thread, and serves the gets and sets
of quadfmu's slaves in C (see the C file and :mod:`quadfmu.fmus.fastpath`). A standalone FMU (``quadfmu build --standalone``) also
carries a Python runtime of its own (:mod:`quadfmu.fmus.loader.runtime`), which the loader
starts when the process has no Python and ``QUADFMU_PYTHON`` is not set.

:func:`install` rewrites a built FMU in place; :func:`build` compiles the loader.
"""
from __future__ import annotations

import os
import shlex
import shutil
import subprocess
import sys
import sysconfig
import zipfile
from pathlib import Path

SOURCE = Path(__file__).resolve().parent / "fmi2_loader.c"
CONFIG = "resources/quadfmu-python.cfg"
ENV_VAR = "QUADFMU_PYTHON"

__all__ = ["SOURCE", "CONFIG", "ENV_VAR", "LoaderUnavailable", "libpython", "compiler", "build",
           "python_record", "install", "add_files", "installed"]


class LoaderUnavailable(Exception):
    """The loader cannot be built here (no C compiler, or it failed); the reason is one line."""


def libpython() -> Path | None:
    """The shared libpython of this interpreter (the soname ``libpython3.X.so.1.0`` first),
    found through sysconfig; None for a Python built without ``--enable-shared``."""
    names = []
    for key in ("INSTSONAME", "LDLIBRARY"):
        v = sysconfig.get_config_var(key)
        if v and v not in names and not v.endswith(".a"):
            names.append(v)
    dirs = [d for d in (sysconfig.get_config_var("LIBDIR"), os.path.join(sys.base_prefix, "lib"),
                        sysconfig.get_config_var("LIBPL")) if d]
    if sys.platform == "darwin" and sysconfig.get_config_var("PYTHONFRAMEWORKPREFIX"):
        dirs.append(sysconfig.get_config_var("PYTHONFRAMEWORKPREFIX"))
    for d in dirs:
        for n in names:
            p = Path(d) / n
            if p.is_file():
                return p
    return None


def compiler() -> list[str] | None:
    """The C compiler command: ``$CC`` if set, else ``cc``, ``gcc`` or ``clang`` on PATH."""
    cc = os.environ.get("CC")
    if cc:
        cmd = shlex.split(cc)
        if cmd and shutil.which(cmd[0]):
            return [shutil.which(cmd[0])] + cmd[1:]
        return None
    for name in ("cc", "gcc", "clang"):
        exe = shutil.which(name)
        if exe:
            return [exe]
    return None


def build(out: Path) -> Path:
    """Compile the loader to ``out``; raises :class:`LoaderUnavailable` with a one-line reason."""
    if not sys.platform.startswith("linux"):
        raise LoaderUnavailable(f"the loader is built for Linux only (this is {sys.platform})")
    cc = compiler()
    if cc is None:
        why = f"CC={os.environ['CC']!r} is not a command" if os.environ.get("CC") else \
            "no C compiler (cc, gcc or clang) found"
        raise LoaderUnavailable(why)
    cmd = cc + ["-std=c99", "-O2", "-shared", "-fPIC", "-fvisibility=hidden", "-o", str(out), str(SOURCE),
                "-ldl", "-pthread", "-Wl,-z,nodelete"]
    try:
        p = subprocess.run(cmd, capture_output=True, text=True, timeout=120)
    except (OSError, subprocess.TimeoutExpired) as e:
        raise LoaderUnavailable(f"{cc[0]} could not compile the loader: {e}") from None
    if p.returncode != 0 or not out.is_file():
        last = (p.stderr.strip().splitlines() or ["no output"])[-1]
        raise LoaderUnavailable(f"{cc[0]} failed to compile the loader: {last}")
    return out


def python_record() -> str:
    """The contents of ``resources/quadfmu-python.cfg``: this Python's version, prefix and
    shared libpython (none when it has no shared libpython)."""
    lib = libpython()
    return ("# The Python that quadfmu's loader (binaries/linux64/<id>.so) embeds in a host that has\n"
            f"# none, recorded by the build. {ENV_VAR}=<prefix or libpython path> overrides it.\n"
            f"version={sys.version_info[0]}.{sys.version_info[1]}\n"
            f"home={sys.base_prefix}\n"
            f"libpython={lib if lib else ''}\n")


def install(fmu: Path, loader: Path, record: str) -> None:
    """Make the loader the FMU's Linux binary: ``binaries/linux64/<id>.so`` becomes
    ``<id>_pythonfmu.so`` and the loader takes its name; the Python record goes to
    ``resources/``. The FMU is rewritten in place."""
    fmu = Path(fmu)
    tmp = fmu.with_name(fmu.name + ".partial")
    with zipfile.ZipFile(fmu) as zin:
        names = zin.namelist()
        libs = [n for n in names if n.startswith("binaries/linux64/") and n.endswith(".so")]
        if len(libs) != 1:
            raise ValueError(f"{fmu}: expected one binaries/linux64/*.so, found {libs}")
        lib = libs[0]
        stem = lib[len("binaries/linux64/"):-3]
        with zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as zout:
            for item in zin.infolist():
                data = zin.read(item.filename)
                if item.filename == lib:
                    moved = zipfile.ZipInfo(f"binaries/linux64/{stem}_pythonfmu.so", item.date_time)
                    moved.external_attr, moved.compress_type = item.external_attr, zipfile.ZIP_DEFLATED
                    zout.writestr(moved, data)
                    own = zipfile.ZipInfo(lib, item.date_time)
                    own.external_attr, own.compress_type = item.external_attr, zipfile.ZIP_DEFLATED
                    zout.writestr(own, loader.read_bytes())
                elif item.filename != CONFIG:
                    zout.writestr(item, data)
            zout.writestr(zipfile.ZipInfo(CONFIG, (2020, 1, 1, 0, 0, 0)), record)
    os.replace(tmp, fmu)


def add_files(fmu: Path, files: list[tuple[str, Path]], record: str) -> None:
    """Add files (path inside the FMU, file) to a built FMU and replace its Python record; the
    FMU is rewritten in place, every member deflated (pythonfmu stores some uncompressed)."""
    fmu = Path(fmu)
    tmp = fmu.with_name(fmu.name + ".partial")
    names = {n for n, _ in files}
    with zipfile.ZipFile(fmu) as zin, zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as zout:
        for item in zin.infolist():
            if item.filename != CONFIG and item.filename not in names:
                zout.writestr(item, zin.read(item.filename), compress_type=zipfile.ZIP_DEFLATED)
        for name, f in files:
            info = zipfile.ZipInfo(name, (2020, 1, 1, 0, 0, 0))
            info.external_attr = (0o755 if f.suffix == ".so" or ".so." in f.name else 0o644) << 16
            info.compress_type = zipfile.ZIP_DEFLATED
            zout.writestr(info, f.read_bytes())
        zout.writestr(zipfile.ZipInfo(CONFIG, (2020, 1, 1, 0, 0, 0)), record)
    os.replace(tmp, fmu)


def installed(fmu: Path) -> bool:
    """True when the FMU's Linux binary is this loader."""
    with zipfile.ZipFile(fmu) as zf:
        return CONFIG in zf.namelist()
