"""Compiled model modules: the same Python source of ``plant`` and ``controllers`` built
into C extension modules with mypyc (from mypy), for the building CPython.

The models are plain Python with type annotations (floats and tuples of floats in the
100 Hz path); mypyc turns those annotations into native floats and tuples. Nothing in the
source changes: where no extension is found (another Python version, another platform,
no C compiler, no mypy, or ``--pure``), the same modules run as Python.

* :func:`compile_models` builds the extensions of :data:`MODULES` into a folder laid out as
  the package (``quadfmu/plant/dynamics.<abi>.so`` beside where ``dynamics.py`` goes, plus
  the one shared library ``quadfmu/models__mypyc.<abi>.so`` that mypyc puts the code of
  all of them in). The build of the FMUs copies them into each FMU's ``resources/``, beside
  the ``.py`` files: CPython's import system takes an extension module before a source file
  of the same name, but only an extension with its own ABI tag, so a host with another
  CPython imports the ``.py`` files.
* :func:`ensure_compiled` caches that folder by the content of the sources, the compiler
  and the ABI, next to the FMU cache.
* ``package``: the FMUs carry their modules under a name of their own build
  (``quadfmu_<key>``, see :func:`quadfmu.fmus.build.package_name`), so the build compiles
  the same sources with their ``quadfmu`` imports renamed (:func:`rename_package`) into
  that package; in-process runs use the ``quadfmu`` build.
* :func:`activate` makes this process import the compiled modules (in-process runs, the
  benchmark): a finder for exactly those module names, placed first on ``sys.meta_path``.
  It refuses when a model module has already been imported as Python (a process never
  mixes the two builds) and when ``QUADFMU_PURE=1`` is set.

The C code is compiled with ``-ffp-contract=off`` (no fused multiply-add), so that every
floating-point operation rounds as CPython's does and the compiled models give the same
numbers as the pure ones, bit for bit (tests/test_compiled_models.py). The extensions need
no mypy at run time: only the standard library.

mypyc is used rather than Cython's pure-Python mode because it reads the annotations the
modules carry as they are (no ``.pxd`` files, no ``cython`` imports in the source) and, with
them, compiles the model loop about twice as fast.
"""
from __future__ import annotations

import ast
import hashlib
import importlib.abc
import importlib.machinery
import importlib.metadata
import importlib.util
import os
import re
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

from . import loader as _loader

#: the model modules that are compiled (the 100 Hz path and what it calls)
MODULES = (
    "quadfmu.plant.kinematics",
    "quadfmu.plant.validation",
    "quadfmu.plant.dynamics",
    "quadfmu.controllers.saturation",
    "quadfmu.controllers.position",
    "quadfmu.controllers.attitude",
    "quadfmu.controllers.reference",
    "quadfmu.controllers.baselines",
    "quadfmu.controllers.cascade",
    "quadfmu.controllers.sequence",
)
#: the package the sources are written for
PACKAGE = "quadfmu"
#: mypyc's shared library of the group (all modules' code; each module is a small shim)
GROUP = "quadfmu.models"
SHARED = GROUP + "__mypyc"

_IMPORT = re.compile(r"(?m)^(\s*(?:from|import)\s+)quadfmu(?=[.\s])")


def rename_package(source: str, package: str, where: str = "<source>") -> str:
    """A module's source with every absolute import of ``quadfmu`` (``import quadfmu.x``,
    ``from quadfmu.x import y``, ``from quadfmu import y``) importing ``package`` instead.
    Raises ValueError if an import of ``quadfmu`` is left (one the rewrite does not know)."""
    if package == PACKAGE:
        return source
    out = _IMPORT.sub(lambda m: m.group(1) + package, source)
    for node in ast.walk(ast.parse(out, where)):
        names = [a.name for a in node.names] if isinstance(node, ast.Import) else \
            [node.module or ""] if isinstance(node, ast.ImportFrom) and not node.level else []
        bad = [n for n in names if n == PACKAGE or n.startswith(PACKAGE + ".")]
        if bad:
            raise ValueError(f"{where}: line {node.lineno}: cannot rename the import of {bad[0]}")
    return out


def renamed(module: str, package: str) -> str:
    """``quadfmu.plant.dynamics`` as it is called in ``package``."""
    return package + module[len(PACKAGE):] if module == PACKAGE or module.startswith(PACKAGE + ".") else module
#: C flags: no contraction of a * b + c into an FMA, so results round as in CPython
CFLAGS = "-O2 -ffp-contract=off"
#: the environment variable that keeps a process on the pure-Python models
PURE_ENV = "QUADFMU_PURE"


def _package_dir(package: str) -> Path:
    """The folder of a quadfmu package (``quadfmu.plant`` is ``plant/`` in a clone,
    ``site-packages/quadfmu/plant/`` when installed); packages only, never a model module."""
    spec = importlib.util.find_spec(package)
    if spec is None or not spec.submodule_search_locations:
        raise ImportError(f"{package} is not a package")
    return Path(list(spec.submodule_search_locations)[0])


class CompileUnavailable(Exception):
    """The models cannot be compiled here; the message is one line."""


def abi_suffix() -> str:
    """This interpreter's extension-module suffix, e.g. ``.cpython-311-x86_64-linux-gnu.so``."""
    return importlib.machinery.EXTENSION_SUFFIXES[0]


def source_file(module: str) -> Path:
    """The .py source of a model module (``quadfmu.plant.dynamics`` -> plant/dynamics.py)."""
    package, _, leaf = module.rpartition(".")
    return _package_dir(package) / (leaf + ".py")


#: the other files the type check reads (packages and the gains, which is not compiled)
_READ = {"quadfmu/__init__.py": ("quadfmu", "__init__.py"),
         "quadfmu/paper/__init__.py": ("quadfmu.paper", "__init__.py"),
         "quadfmu/plant/__init__.py": ("quadfmu.plant", "__init__.py"),
         "quadfmu/controllers/__init__.py": ("quadfmu.controllers", "__init__.py"),
         "quadfmu/controllers/gains.py": ("quadfmu.controllers", "gains.py")}


def _read_files() -> dict[str, Path]:
    return {rel: _package_dir(pkg) / name for rel, (pkg, name) in _READ.items()}


def _extension_path(module: str, package: str = PACKAGE) -> str:
    """Where a module's extension goes, relative to the folder that holds the package."""
    return "/".join(renamed(module, package).split(".")) + abi_suffix()


def mypyc_version() -> str | None:
    """The installed mypy (mypyc) version, or None."""
    try:
        spec = importlib.util.find_spec("mypyc")
    except (ImportError, ValueError):
        return None
    if spec is None:
        return None
    try:
        return importlib.metadata.version("mypy")
    except importlib.metadata.PackageNotFoundError:
        return None


def plan(pure: bool = False) -> tuple[bool, str]:
    """Whether the models will be compiled, and a one-line reason when not."""
    if pure:
        return False, "--pure asked for the pure-Python models"
    if sys.implementation.name != "cpython":
        return False, f"mypyc compiles for CPython only (this is {sys.implementation.name})"
    version = mypyc_version()
    if version is None:
        return False, "mypyc is not installed (it comes with mypy: pip install mypy)"
    cc = _loader.compiler()
    if cc is None:
        return False, ("no C compiler (cc, gcc or clang) found" if not os.environ.get("CC")
                       else f"CC={os.environ['CC']!r} is not a command")
    return True, ""


def content_key() -> str:
    """What the extensions depend on: the sources, mypyc's version, the flags, the ABI."""
    h = hashlib.sha256()
    h.update(f"mypyc {mypyc_version()}; {CFLAGS}; {abi_suffix()}; {sys.version}".encode())
    for module in MODULES:
        h.update(module.encode())
        h.update(source_file(module).read_bytes())
    for rel, f in sorted(_read_files().items()):
        h.update(rel.encode())
        h.update(f.read_bytes())
    h.update(Path(__file__).read_bytes())
    return h.hexdigest()[:16]


_SETUP = """\
import sys
from setuptools import setup
from mypyc.build import mypycify
files = sys.argv[sys.argv.index("--files") + 1:]
del sys.argv[sys.argv.index("--files"):]
setup(name="quadfmu-models", ext_modules=mypycify(files, opt_level="3", group_name={group!r}),
      script_args=["build_ext", "--inplace"])
"""


#: the type check: gains.py (construction only, not compiled) is read for its signatures
_MYPY_INI = """\
[mypy]
[mypy-quadfmu.controllers.gains]
ignore_errors = True
"""


def _stage(dest: Path, package: str = PACKAGE) -> list[str]:
    """The package layout mypyc needs (<package>/, paper, plant/, controllers/), imports
    renamed to ``package``; returns the files to compile, relative to dest."""
    copies = _read_files()
    files = []
    for module in MODULES:
        rel = "/".join(module.split(".")) + ".py"
        copies[rel] = source_file(module)
        files.append(package + rel[len(PACKAGE):])
    for rel, src in copies.items():
        target = dest / (package + rel[len(PACKAGE):])
        target.parent.mkdir(parents=True, exist_ok=True)
        target.write_text(rename_package(src.read_text(encoding="utf-8"), package, str(src)), encoding="utf-8")
    return files


def compile_models(out: Path, package: str = PACKAGE) -> Path:
    """Compile :data:`MODULES` into ``out`` (``out/<package>/...``); returns ``out``. Raises
    :class:`CompileUnavailable` with a one-line reason when it cannot."""
    ok, why = plan()
    if not ok:
        raise CompileUnavailable(why)
    out = Path(out)
    with tempfile.TemporaryDirectory(prefix="quadfmu_mypyc_") as tmp:
        work = Path(tmp)
        files = _stage(work, package)
        (work / "setup.py").write_text(_SETUP.format(group=renamed(GROUP, package)))
        (work / "mypy.ini").write_text(_MYPY_INI.replace("[mypy-quadfmu.", f"[mypy-{package}."))
        env = dict(os.environ)
        env["CFLAGS"] = CFLAGS + (" " + env["CFLAGS"] if env.get("CFLAGS") else "")
        env["MYPY_CACHE_DIR"] = str(work / ".mypy_cache")
        if "CC" not in env:
            env["CC"] = " ".join(_loader.compiler() or ["cc"])
        cmd = [sys.executable, "setup.py", "--files", *files]
        try:
            p = subprocess.run(cmd, cwd=work, env=env, capture_output=True, text=True, timeout=900)
        except (OSError, subprocess.TimeoutExpired) as e:
            raise CompileUnavailable(f"mypyc could not run: {e}") from None
        built = [_extension_path(m, package) for m in MODULES + (SHARED,)]
        missing = [b for b in built if not (work / b).is_file()]
        if p.returncode != 0 or missing:
            lines = [l for l in (p.stdout + p.stderr).strip().splitlines() if l.strip()]
            errors = [l for l in lines if "error" in l.lower()] or lines or ["no output"]
            raise CompileUnavailable(f"mypyc failed: {errors[0].strip()}")
        for b in built:
            (out / b).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(work / b, out / b)
    return out


def extensions(folder: Path, package: str = PACKAGE) -> list[tuple[str, Path]]:
    """(path relative to the folder that holds the package, file) of every compiled file."""
    folder = Path(folder)
    rels = [_extension_path(m, package) for m in MODULES + (SHARED,)]
    return [(r, folder / r) for r in rels]


def cache_dir() -> Path:
    from .build import default_cache_dir
    return default_cache_dir() / "models"


def _key(package: str) -> str:
    return content_key() if package == PACKAGE else f"{content_key()}-{package}"


def ensure_compiled(cache: Path | None = None, package: str = PACKAGE) -> tuple[Path | None, str]:
    """The folder of the compiled models for the present sources (compiled once per
    :func:`content_key` and package name), or None and the one-line reason they are not
    there. A failed compilation is remembered in the cache, so it is not retried for the same
    sources."""
    ok, why = plan()
    if not ok:
        return None, why
    base = Path(cache) if cache else cache_dir()
    target = base / _key(package)
    failed = target.with_suffix(".failed")
    if all(f.is_file() for _, f in extensions(target, package)):
        return target, ""
    if failed.is_file():
        return None, failed.read_text().strip()
    base.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix="partial_", dir=base))
    try:
        compile_models(tmp, package)
        try:
            os.replace(tmp, target)              # atomic: a folder is complete or absent
        except OSError:
            pass                                 # another process put it there first
    except CompileUnavailable as e:
        failed.write_text(str(e) + "\n")
        return None, str(e)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    if not all(f.is_file() for _, f in extensions(target, package)):
        return None, f"{target} is incomplete; delete it to compile again"
    return target, ""


def failed_before(package: str = PACKAGE) -> bool:
    """Whether compiling the present sources failed before (remembered in the cache)."""
    return (cache_dir() / _key(package)).with_suffix(".failed").is_file()


# ------------------------------------------------------------------ in-process use

class _CompiledFinder(importlib.abc.MetaPathFinder):
    """Finds exactly the compiled model modules (and mypyc's shared library) in a folder."""

    def __init__(self, folder: Path):
        self.folder = Path(folder)
        self.paths = {name: self.folder / _extension_path(name) for name in MODULES + (SHARED,)}

    def find_spec(self, fullname, path=None, target=None):
        p = self.paths.get(fullname)
        if p is None:
            return None
        loader = importlib.machinery.ExtensionFileLoader(fullname, str(p))
        return importlib.util.spec_from_file_location(fullname, str(p), loader=loader)


def active() -> Path | None:
    """The folder of the compiled models this process imports, or None (pure Python)."""
    for f in sys.meta_path:
        if isinstance(f, _CompiledFinder):
            return f.folder
    return None


def imported_models() -> list[str]:
    """The model modules this process has already imported."""
    return [m for m in MODULES if m in sys.modules]


def activate(folder: Path | None) -> tuple[bool, str]:
    """Make this process import the compiled models from ``folder``; (done, why not)."""
    if active() is not None:
        return True, ""
    if folder is None:
        return False, "no compiled models"
    if os.environ.get(PURE_ENV, "") == "1":
        return False, f"{PURE_ENV}=1 keeps the pure-Python models"
    already = imported_models()
    if already:
        return False, f"the pure-Python models are already imported ({', '.join(already)})"
    if not all(f.is_file() for _, f in extensions(folder)):
        return False, f"{folder} does not hold every compiled module"
    sys.meta_path.insert(0, _CompiledFinder(folder))
    return True, ""


def models_in_use() -> str:
    """'compiled' or 'pure', for the model modules as this process imports them."""
    mod = sys.modules.get("quadfmu.plant.dynamics")
    if mod is None:
        return "compiled" if active() is not None else "pure"
    return "compiled" if str(getattr(mod, "__file__", "")).endswith(abi_suffix()) else "pure"
