"""quadfmu's FMI 2.0 host in C (``fmi_host.c``): it loads FMUs with dlopen and drives them
as Simulink or OpenModelica do, from a plan file that :mod:`.plan` writes for a scenario's
system (or for one FMU alone). ``quadfmu bench --hosts`` times it; the tests run it in a
clean environment, in several threads and with each FMU's folder deleted before the next.

:func:`compile_host` compiles it with the system C compiler against the FMI 2.0 headers
that fmpy ships (``fmpy/c-code``), once per source, into a folder (the command line's: the
FMU cache's ``c-host/``).
"""
from __future__ import annotations

import hashlib
import os
import subprocess
import tempfile
from pathlib import Path

from .plan import write_plan, write_single_plan

SOURCE = Path(__file__).resolve().parent / "fmi_host.c"
#: the environment of a host that knows nothing of Python (what ``env -i`` leaves, plus PATH)
CLEAN_ENV = {"PATH": "/usr/bin:/bin"}
#: what the host is compiled with: warnings are errors
FLAGS = ["-std=c99", "-O2", "-Wall", "-Wextra", "-Werror"]

__all__ = ["SOURCE", "CLEAN_ENV", "HostUnavailable", "headers", "compile_host", "write_plan",
           "write_single_plan"]


class HostUnavailable(Exception):
    """The C host cannot be compiled here; the message is one line."""


def headers() -> Path:
    """The folder of the FMI 2.0 C headers (fmpy's ``c-code``)."""
    import fmpy
    folder = Path(fmpy.__file__).resolve().parent / "c-code"
    if not (folder / "fmi2Functions.h").is_file():
        raise HostUnavailable(f"fmpy's FMI 2.0 headers are missing: no {folder / 'fmi2Functions.h'}")
    return folder


def compile_host(folder: Path) -> Path:
    """The host compiled into ``folder/<key>/fmi_host``, ``<key>`` a digest of the source, the
    compiler and its flags (compiled only when it is not there yet). Raises
    :class:`HostUnavailable` without a C compiler or when the compilation fails."""
    from quadfmu.fmus.loader import compiler

    cc = compiler()
    if cc is None:
        raise HostUnavailable("no C compiler (cc, gcc or clang) found")
    include = headers()
    key = hashlib.sha256(SOURCE.read_bytes() + " ".join(cc + FLAGS).encode()).hexdigest()[:16]
    dest = Path(folder) / key / "fmi_host"
    if dest.is_file():
        return dest
    dest.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix="fmi_host_", dir=dest.parent) as tmp:
        exe = Path(tmp) / "fmi_host"
        p = subprocess.run(cc + FLAGS + [f"-I{include}", "-o", str(exe), str(SOURCE), "-ldl", "-pthread"],
                           capture_output=True, text=True, timeout=120)
        if p.returncode != 0 or not exe.is_file():
            last = (p.stderr.strip().splitlines() or ["no output"])[-1]
            raise HostUnavailable(f"{cc[0]} failed to compile {SOURCE.name}: {last}")
        os.replace(exe, dest)
    return dest
