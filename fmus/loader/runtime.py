"""The Python runtime a standalone FMU carries (``quadfmu build --standalone``).

A standalone FMU runs on a Linux x86-64 machine that has no Python at all: besides the
loader (see :mod:`quadfmu.fmus.loader`) it carries, in ``resources/quadfmu-runtime/``,

* ``libpython3.X.so.1.0``: the building CPython's shared library, stripped (``strip
  --strip-unneeded`` on a copy);
* ``python3X.zip``: the standard-library modules the FMUs' code imports, as bytecode
  (``.pyc``, no source), stored uncompressed (zipimport reads deflated members only with
  zlib, which is an extension module of its own); found by importing every slave module in a
  ``python -I -S`` process with the FMU's ``resources/`` on the path (what the module imports
  at load time, through pythonfmu and the compiled models too), plus every standard-library
  module that an ``import`` anywhere in the FMU's own modules names (imports inside
  functions included), plus the interpreter's start-up modules and the whole ``encodings``
  package (the host's locale picks one);
* ``lib-dynload/``: the extension modules among those (``math``, ``_struct``, ...), and in
  ``deps/`` the shared libraries they need beyond glibc (zlib, ...), which the runtime loads
  first;
* ``boot.so`` (``boot.c`` compiled against the building CPython's headers), which starts
  the interpreter isolated, with that zip and folder as its whole module path;
* ``LICENSE.txt``: CPython's licence (the standard library's own), and the copyright files
  of the libraries in ``deps/`` where the system has them.

The record (``resources/quadfmu-python.cfg``) gains ``runtime=`` (the folder), ``runtime_lib=``
(the libpython's name) and ``glibc=``, the newest glibc symbol version any of those files
needs; the loader compares it with the host's ``gnu_get_libc_version()`` before it loads
anything.
"""
from __future__ import annotations

import ast
import importlib.machinery
import importlib.util
import json
import marshal
import os
import re
import shutil
import subprocess
import sys
import sysconfig
import zipfile
from pathlib import Path

from . import compiler, libpython

BOOT_SOURCE = Path(__file__).resolve().parent / "boot.c"
FOLDER = "quadfmu-runtime"
#: the libraries that glibc provides (never bundled: the loader checks the host's version)
_GLIBC = re.compile(r"^(linux-vdso|ld-linux|libc|libm|libdl|libpthread|librt|libutil|libresolv|libmvec)\b")

__all__ = ["FOLDER", "RuntimeUnavailable", "plan", "stdlib_modules", "build_runtime", "record_lines"]


class RuntimeUnavailable(Exception):
    """A standalone runtime cannot be built here; the message is one line."""


def _stdlib() -> Path:
    return Path(sysconfig.get_paths()["stdlib"])


def _dynload() -> Path:
    d = sysconfig.get_config_var("DESTSHARED")
    return Path(d) if d else _stdlib() / "lib-dynload"


def plan() -> tuple[bool, str]:
    """Whether a standalone runtime can be built here, and a one-line reason when not."""
    if not sys.platform.startswith("linux"):
        return False, f"standalone FMUs are built on Linux only (this is {sys.platform})"
    if sys.implementation.name != "cpython":
        return False, f"a standalone FMU carries CPython (this is {sys.implementation.name})"
    if libpython() is None:
        return False, (f"this Python ({sys.base_prefix}) has no shared libpython; build with a CPython "
                       f"configured --enable-shared (pyenv: PYTHON_CONFIGURE_OPTS=--enable-shared)")
    if compiler() is None:
        return False, "no C compiler (cc, gcc or clang) found"
    include = Path(sysconfig.get_paths()["include"]) / "Python.h"
    if not include.is_file():
        return False, f"no {include} (apt-get install python3-dev, or a Python with its headers)"
    if shutil.which("strip") is None:
        return False, "no strip command (apt-get install binutils)"
    return True, ""


# ------------------------------------------------------------------ which stdlib modules

def _imported_names(path: Path, module: str, is_package: bool) -> set[str]:
    """The modules an import in the file may load (the builder's reading of imports); a file
    this Python cannot parse (a test's sample of another version's syntax) names none."""
    from quadfmu.fmus.build import imported_modules
    try:
        return imported_modules(path, module, is_package)
    except SyntaxError:
        return set()


_PROBE = r"""
import importlib, json, sys
resources, names = sys.argv[1], sys.argv[2:]
sys.path.insert(0, resources)
slaves = open(resources + "/slavemodule.txt").read().split()
for m in slaves:
    importlib.import_module(m)
for m in names:
    try:
        importlib.import_module(m)
    except Exception:
        pass
print(json.dumps(sorted(sys.modules)))
"""


def stdlib_modules(resources: list[Path]) -> set[str]:
    """Top-level-and-dotted names of the standard-library modules the FMUs whose unpacked
    ``resources/`` folders are given may import (see the module's doc)."""
    stdlib = sys.stdlib_module_names
    wanted: set[str] = {"encodings", "codecs", "io", "abc", "_collections_abc", "os", "stat",
                        "posixpath", "genericpath", "_sitebuiltins", "zipimport", "warnings",
                        "traceback", "linecache", "tokenize"}
    for res in resources:
        own = set()
        for f in res.rglob("*.py"):
            parts = list(f.relative_to(res).with_suffix("").parts)
            own.add(".".join(parts[:-1] if parts[-1] == "__init__" else parts))
        named = set()
        for f in res.rglob("*.py"):
            parts = list(f.relative_to(res).with_suffix("").parts)
            is_pkg = parts[-1] == "__init__"
            name = ".".join(parts[:-1] if is_pkg else parts)
            for dep in _imported_names(f, name, is_pkg):
                if dep and dep.split(".")[0] in stdlib:
                    named.add(dep)
        p = subprocess.run([sys.executable, "-I", "-S", "-c", _PROBE, str(res), *sorted(named)],
                           capture_output=True, text=True, timeout=300)
        if p.returncode != 0:
            last = (p.stderr.strip().splitlines() or ["no output"])[-1]
            raise RuntimeUnavailable(f"importing the slave of {res} in an isolated Python failed: {last}")
        loaded = json.loads(p.stdout)
        wanted |= {m for m in loaded if m.split(".")[0] in stdlib and m not in own}
        wanted |= {m for m in named if m.split(".")[0] in stdlib}
    return wanted


def _source_of(module: str) -> tuple[str, Path] | None:
    """("py" | "ext", file) of a standard-library module, None when it is built in, frozen
    only, a name inside a module, or absent on this platform."""
    parts = module.split(".")
    base = _stdlib().joinpath(*parts)
    if (base / "__init__.py").is_file():
        return "py", base / "__init__.py"
    if base.with_suffix(".py").is_file():
        return "py", base.with_suffix(".py")
    if len(parts) == 1:
        for suffix in importlib.machinery.EXTENSION_SUFFIXES:
            f = _dynload() / (module + suffix)
            if f.is_file():
                return "ext", f
    return None


def _pyc(source: Path, name_in_zip: str) -> bytes:
    """A module's bytecode as a timestamp ``.pyc`` whose date and size are 0: zipimport
    reads it without a source beside it, so nothing is compared."""
    code = compile(source.read_bytes(), name_in_zip, "exec", dont_inherit=True, optimize=0)
    return importlib.util.MAGIC_NUMBER + b"\0\0\0\0" + b"\0\0\0\0" + b"\0\0\0\0" + marshal.dumps(code)


def _needed(lib: Path) -> list[str]:
    """The DT_NEEDED entries of an ELF file (``ldd``, which lists them resolved)."""
    p = subprocess.run(["ldd", str(lib)], capture_output=True, text=True, timeout=60)
    out = []
    for line in p.stdout.splitlines():
        parts = line.split()
        if len(parts) >= 3 and parts[1] == "=>":
            out.append((parts[0], parts[2]))
    return out


def _copyright(lib: str) -> str | None:
    """The Debian copyright file of the package that holds a library, if there is one."""
    try:
        p = subprocess.run(["dpkg", "-S", os.path.realpath(lib)], capture_output=True, text=True, timeout=30)
    except OSError:
        return None
    if p.returncode != 0 or ":" not in p.stdout:
        return None
    pkg = p.stdout.split(":")[0].strip()
    f = Path("/usr/share/doc") / pkg / "copyright"
    return f.read_text(errors="replace") if f.is_file() else None


_GLIBC_VERSION = re.compile(rb"GLIBC_(2\.[0-9]+(?:\.[0-9]+)?)\0")


def _glibc_needed(files: list[Path]) -> str:
    """The newest GLIBC_2.x symbol version the files' dynamic string tables name."""
    best = (2, 0)
    for f in files:
        for m in _GLIBC_VERSION.finditer(f.read_bytes()):
            v = tuple(int(x) for x in m.group(1).decode().split("."))[:2]
            best = max(best, v)
    return f"{best[0]}.{best[1]}"


def _copy_stripped(src: Path, dest: Path) -> None:
    """A copy of a shared library without its symbol and debug tables (``strip --strip-unneeded``)."""
    shutil.copyfile(src, dest)
    p = subprocess.run(["strip", "--strip-unneeded", str(dest)], capture_output=True, text=True)
    if p.returncode != 0:
        raise RuntimeUnavailable(f"strip failed on {dest}: {p.stderr.strip()}")


def build_runtime(out: Path, resources: list[Path]) -> dict:
    """Write the runtime folder into ``out`` (``out`` becomes ``quadfmu-runtime/``'s
    contents) for the FMUs whose unpacked ``resources/`` are given; returns a summary
    (file sizes, glibc, the libpython's name). Raises :class:`RuntimeUnavailable`."""
    ok, why = plan()
    if not ok:
        raise RuntimeUnavailable(why)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    lib = libpython()
    v = sys.version_info
    # libpython, stripped
    lib_out = out / lib.name
    _copy_stripped(lib, lib_out)
    # the standard library zip and the extension modules
    modules = stdlib_modules(resources)
    zip_name = f"python{v[0]}{v[1]}.zip"
    dyn = out / "lib-dynload"
    dyn.mkdir(exist_ok=True)
    exts: list[Path] = []
    packages = set()
    for m in sorted(modules):
        parts = m.split(".")
        packages.update(".".join(parts[:k]) for k in range(1, len(parts)))
    if (_stdlib() / "encodings").is_dir():
        modules |= {f"encodings.{f.stem}" for f in (_stdlib() / "encodings").glob("*.py")
                    if f.stem != "__init__"}
    entries = {}
    for m in sorted(modules | packages):
        found = _source_of(m)
        if found is None:
            continue
        kind, f = found
        if kind == "ext":
            _copy_stripped(f, dyn / f.name)
            exts.append(dyn / f.name)
            continue
        rel = f.relative_to(_stdlib()).with_suffix(".pyc").as_posix()
        entries[rel] = _pyc(f, f"<quadfmu-runtime>/{f.relative_to(_stdlib()).as_posix()}")
    with zipfile.ZipFile(out / zip_name, "w", zipfile.ZIP_STORED) as zf:
        for rel in sorted(entries):
            zf.writestr(zipfile.ZipInfo(rel, (2020, 1, 1, 0, 0, 0)), entries[rel])
    # what the extension modules need beyond glibc
    deps = out / "deps"
    deps.mkdir(exist_ok=True)
    licences = []
    seen = set()
    for ext in exts:
        for soname, path in _needed(ext):
            if _GLIBC.match(soname) or soname in seen:
                continue
            seen.add(soname)
            _copy_stripped(Path(os.path.realpath(path)), deps / soname)
            text = _copyright(path)
            if text:
                licences.append((soname, text))
    # boot.so against this Python's headers
    include = sysconfig.get_paths()["include"]
    cmd = compiler() + ["-std=c99", "-O2", "-shared", "-fPIC", "-fvisibility=hidden", f"-I{include}",
                        "-o", str(out / "boot.so"), str(BOOT_SOURCE), "-ldl"]
    p = subprocess.run(cmd, capture_output=True, text=True, timeout=120)
    if p.returncode != 0:
        last = (p.stderr.strip().splitlines() or ["no output"])[-1]
        raise RuntimeUnavailable(f"compiling {BOOT_SOURCE.name} failed: {last}")
    # licences
    text = (_stdlib() / "LICENSE.txt").read_text(errors="replace") if (_stdlib() / "LICENSE.txt").is_file() else ""
    if not text:
        raise RuntimeUnavailable(f"{_stdlib() / 'LICENSE.txt'} is missing: CPython's licence must go with it")
    for soname, lic in licences:
        text += f"\n\n{'=' * 72}\n{soname} (in deps/), from its Debian package's copyright file:\n\n{lic}"
    (out / "LICENSE.txt").write_text(text)
    elf = [lib_out, out / "boot.so", *exts, *sorted(deps.iterdir())]
    return {"libpython": lib.name, "zip": zip_name, "glibc": _glibc_needed(elf),
            "sizes": {"libpython": lib_out.stat().st_size, "zip": (out / zip_name).stat().st_size,
                      "lib-dynload": sum(f.stat().st_size for f in exts),
                      "deps": sum(f.stat().st_size for f in deps.iterdir())},
            "modules": len(entries), "extensions": sorted(f.name for f in exts)}


def fnv1a64(path: Path) -> int:
    """FNV-1a, 64 bit, of a file's bytes (what the loader checks before it loads the runtime)."""
    h = 0xcbf29ce484222325
    for b in Path(path).read_bytes():
        h = ((h ^ b) * 0x100000001b3) & 0xFFFFFFFFFFFFFFFF
    return h


def record_lines(summary: dict, folder: Path) -> str:
    """The lines the runtime adds to ``resources/quadfmu-python.cfg``: where it is, the glibc
    it needs and the size and hash of each of its files."""
    first = {summary["libpython"]: 0, summary["zip"]: 1, "boot.so": 2}
    listed = sorted(files(folder), key=lambda rf: (first.get(rf[1].name, 3), rf[0]))
    checked = "".join(f"file={rel[len('resources/' + FOLDER) + 1:]} {f.stat().st_size} {fnv1a64(f):016x}\n"
                      for rel, f in listed)
    return ("# the bundled runtime (quadfmu build --standalone): used when no Python runs in the\n"
            "# process and QUADFMU_PYTHON is not set; it needs this glibc or newer\n"
            f"runtime={FOLDER}\n"
            f"runtime_lib={summary['libpython']}\n"
            f"runtime_zip={summary['zip']}\n"
            f"glibc={summary['glibc']}\n" + checked)


def files(folder: Path) -> list[tuple[str, Path]]:
    """(path inside the FMU, file) of every file of a built runtime folder."""
    folder = Path(folder)
    return sorted((f"resources/{FOLDER}/{f.relative_to(folder).as_posix()}", f)
                  for f in folder.rglob("*") if f.is_file())
