"""Building the quadfmu FMUs with pythonfmu.

Each FMU carries, in its ``resources/`` folder, its slave script (a unique
module name per FMU, because all Python FMUs of a process share one
interpreter), pythonfmu's Python package (pythonfmu bundles it) and the
``quadfmu`` modules the slave scripts import, found by following their imports
(:func:`runtime_modules`): the models of ``plant`` and ``controllers`` and the
adapters of ``fmus``, nothing else (not this builder). They need only the
standard library, so the host needs a CPython >= 3.10 with a shared libpython
and no packages (or none at all: ``standalone``). Every FMU carries the same set.
Inside the FMUs the package is called ``quadfmu_<key>`` (:func:`package_name`, a key of
the bundled code) and the slave scripts ``<script>_<key>``, their imports rewritten at
build time (the sources in the repository are unchanged): all Python FMUs of a process
share one interpreter, and FMUs of different builds each import their own modules.

With ``standalone`` (``quadfmu build --standalone``) each FMU also carries this
CPython's runtime (:mod:`quadfmu.fmus.loader.runtime`, docs/standalone.md), which the
loader starts, isolated, in a host process that has no Python.

With a C compiler on the build machine, each FMU's Linux binary is quadfmu's
loader (:mod:`quadfmu.fmus.loader`), which loads libpython itself, so that a
host that is not Python needs no environment; without one the build says so on
one line and the FMUs have pythonfmu's binary, as before.

With a C compiler and mypyc (which comes with mypy), the model modules are also
compiled (:mod:`quadfmu.fmus.compile`) and each FMU carries the extension modules in
``resources/`` beside the ``.py`` files: a host whose CPython has the building
Python's ABI imports the compiled models, any other host the same modules as Python.
The build says in one line which it produced; ``pure=True`` (``quadfmu build
--pure``) leaves the extensions out.

``ensure_built`` caches the FMUs by the content of every file that goes into
them (plus the pythonfmu and Python versions, the recorded Python and the choice
of compiled or pure models), so an edited model is rebuilt and an unchanged one
is reused.
"""
from __future__ import annotations

import ast
import hashlib
import importlib
import importlib.util
import os
import shutil
import sys
import tempfile
from pathlib import Path

from . import compile as _compile
from . import loader as _loader
from .loader import runtime as _runtime

#: model name -> slave script in this folder
SLAVES = {
    "QuadPlant": "quadfmu_plant.py",
    "QuadReference": "quadfmu_reference.py",
    "QuadPositionController": "quadfmu_position.py",
    "QuadAttitudeController": "quadfmu_attitude.py",
    "QuadPositionNested": "quadfmu_nested.py",
    "QuadPositionComponentwise": "quadfmu_componentwise.py",
    "QuadPositionComponentwiseRobust": "quadfmu_componentwise_robust.py",
    "QuadRotors": "quadfmu_rotors.py",
    "QuadSensors": "quadfmu_sensors.py",
    "QuadWind": "quadfmu_wind.py",
    "QuadSequencer": "quadfmu_sequencer.py",
    "QuadController": "quadfmu_controller.py",
    "QuadConventions": "quadfmu_conventions.py",
}

#: the packages whose modules may run inside an FMU (tools such as this builder never do)
_PACKAGES = ("plant", "controllers", "fmus")
_NOT_RUNTIME = ("quadfmu.fmus.build", "quadfmu.fmus.interface", "quadfmu.fmus.loader",
                "quadfmu.fmus.compile")
_HERE = Path(__file__).resolve().parent


def _module_file(module: str) -> Path | None:
    """The source of a quadfmu module that may run inside an FMU (``quadfmu``,
    ``quadfmu.paper``, ``quadfmu.<plant|controllers|fmus>[.<name>]``), or None."""
    parts = module.split(".")
    if parts[0] != "quadfmu" or module.startswith(_NOT_RUNTIME):
        return None
    if len(parts) > 1 and parts[1] not in _PACKAGES + ("paper",):
        return None
    # a model module: its source, without importing it (the process may still choose the
    # compiled build); a name inside a module (``from m import X``) is not a module, and
    # find_spec would import m to look for it
    if module in _compile.MODULES:
        return _compile.source_file(module)
    parent = module.rpartition(".")[0]
    if parent:
        pf = _module_file(parent)
        if pf is not None and pf.name != "__init__.py":
            return None
    try:
        spec = importlib.util.find_spec(module)
    except (ImportError, ValueError):          # ``from quadfmu import __version__``: not a module
        return None
    if spec is None or not spec.origin or not spec.origin.endswith(".py"):
        return None
    return Path(spec.origin)


def _bundle_path(module: str, path: Path) -> str:
    """Where a module goes inside the FMU's resources: quadfmu/<pkg>/<name>.py."""
    parts = module.split(".")
    if path.name == "__init__.py":
        return "/".join(parts + ["__init__.py"])
    return "/".join(parts[:-1] + [parts[-1] + ".py"])


def imported_modules(path: Path, module: str, is_package: bool) -> set[str]:
    """Absolute names of every module an ``import`` or ``from ... import`` in the file may
    load (anywhere in it, functions included); for ``from m import x`` both m and m.x."""
    out: set[str] = set()
    package = module if is_package else module.rpartition(".")[0]
    for node in ast.walk(ast.parse(path.read_bytes(), str(path))):
        if isinstance(node, ast.Import):
            out.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")
                base = base[:len(base) - (node.level - 1)]
                name = ".".join(base + ([node.module] if node.module else []))
            else:
                name = node.module or ""
            out.add(name)
            out.update(f"{name}.{a.name}" for a in node.names)
    return out


def runtime_modules() -> dict[str, Path]:
    """Module name -> source of every quadfmu module that the slave scripts import,
    directly or through each other, with the packages that contain them."""
    todo = []
    for script in SLAVES.values():
        path = _HERE / script
        for dep in imported_modules(path, Path(script).stem, False):
            f = _module_file(dep)
            if f is not None:
                todo.append((dep, f))
    found: dict[str, Path] = {}
    while todo:
        name, path = todo.pop()
        if name in found:
            continue
        found[name] = path
        parts = name.split(".")
        for k in range(1, len(parts)):          # the packages on the way: quadfmu, quadfmu.<pkg>
            pkg = ".".join(parts[:k])
            f = _module_file(pkg)
            if f is not None and pkg not in found:
                todo.append((pkg, f))
        for dep in imported_modules(path, name, path.name == "__init__.py"):
            f = _module_file(dep)
            if f is not None and dep not in found:
                todo.append((dep, f))
    return found


def _sources() -> list[tuple[str, Path]]:
    """(path inside the FMU's resources, as in the repository's package ``quadfmu/``, source)
    of the runtime modules."""
    return sorted((_bundle_path(name, path), path) for name, path in runtime_modules().items())


def _code_digest() -> str:
    """The SHA-256 of the code that runs inside the FMUs: the runtime modules and slave scripts."""
    h = hashlib.sha256()
    for rel, path in _sources():
        h.update(rel.encode())
        h.update(path.read_bytes())
    for slave in SLAVES.values():
        h.update(slave.encode())
        h.update((_HERE / slave).read_bytes())
    return h.hexdigest()


def module_key() -> str:
    """A key of the code that runs inside the FMUs: the runtime modules and slave scripts."""
    return _code_digest()[:12]


def package_name() -> str:
    """The name of the ``quadfmu`` package inside the FMUs of this build: ``quadfmu_<key>``.

    All Python FMUs of a process share one interpreter and one ``sys.modules``, so FMUs of
    different builds (another version, a patched model) would otherwise run the modules of
    whichever was loaded first. Under a name of its own build each FMU imports its own
    modules; FMUs of one build share them. The slave scripts get the key too
    (``quadfmu_plant_<key>``), since pythonfmu runs each as a top-level module of its name."""
    return f"{_compile.PACKAGE}_{module_key()}"


#: what each slave script runs before its imports (see :func:`own_modules_first`)
_OWN_MODULES = '''
def _quadfmu_own_modules(module, file, package):
    # quadfmu build: this FMU's modules resolve from its own folder. The FMUs of one build
    # share the package {package!r}, which the first of them imported from its folder; a
    # host may have deleted that folder since (fmpy.simulate_fmu, OMSimulator), so the
    # package (and pythonfmu, if it came from a folder that is gone) look here first.
    import os, sys
    root = sys.path[0] if sys.path else ""
    if not os.path.isfile(os.path.join(root, module + ".py")):    # not imported by pythonfmu
        root = os.path.dirname(os.path.abspath(file))
    for name, mod in list(sys.modules.items()):
        top = name.partition(".")[0]
        if top != package and top != "pythonfmu":
            continue
        paths = getattr(mod, "__path__", None)
        own = os.path.join(root, *name.split("."))
        if paths is None or not os.path.isdir(own):
            continue
        alive = [p for p in paths if p != own and os.path.isdir(p)]
        if top == package:
            mod.__path__ = [own] + alive
        elif len(alive) < len(list(paths)):
            mod.__path__ = alive + [own]


_quadfmu_own_modules(__name__, __file__, {package!r})
del _quadfmu_own_modules
'''


def own_modules_first(source: str, package: str) -> str:
    """A slave script's source with, after its docstring, the code that makes the modules
    of ``package`` (and pythonfmu's, when they came from a folder that is gone) resolve from
    this FMU's own ``resources/`` folder: all FMUs of a build share one package, and a host
    may delete an FMU's folder before it loads the next (the function takes no name from
    the module's scope: pythonfmu executes the script again, with separate locals, at
    every instantiation)."""
    tree = ast.parse(source)
    first = tree.body[0] if tree.body else None
    docstring = (isinstance(first, ast.Expr) and isinstance(first.value, ast.Constant)
                 and isinstance(first.value.value, str))
    lines = source.splitlines(keepends=True)
    at = first.end_lineno if docstring else 0
    return "".join(lines[:at]) + _OWN_MODULES.format(package=package) + "".join(lines[at:])


def _loader_plan() -> tuple[bool, str]:
    """Whether the loader will be built here (a C compiler exists on Linux), and why not."""
    if not sys.platform.startswith("linux"):
        return False, f"the clean-environment loader is built for Linux only (this is {sys.platform})"
    if _loader.compiler() is None:
        return False, ("no C compiler (cc, gcc or clang) found" if not os.environ.get("CC")
                       else f"CC={os.environ['CC']!r} is not a command")
    return True, ""


def _models_plan(pure: bool) -> tuple[bool, str]:
    """Whether the FMUs will carry compiled models (see :func:`quadfmu.fmus.compile.plan`;
    not when compiling these sources failed before)."""
    ok, why = _compile.plan(pure)
    if ok and _compile.failed_before(package_name()):
        return False, "compiling them failed before"
    return ok, why


def content_hash(pure: bool = False, standalone: bool = False) -> str:
    import pythonfmu
    h = hashlib.sha256()
    h.update(f"pythonfmu {pythonfmu.__version__}; python {sys.version_info[:2]}".encode())
    h.update(_code_digest().encode())
    h.update(_OWN_MODULES.encode())
    with_loader, _ = _loader_plan()
    if with_loader:
        h.update(_loader.SOURCE.read_bytes())
        h.update(_loader.python_record().encode())
    else:
        h.update(b"no loader")
    compiled, _ = _models_plan(pure)
    h.update(f"package {package_name()}".encode())
    h.update(f"models compiled {_compile.content_key()}".encode() if compiled else b"models pure")
    if standalone:
        h.update(b"standalone")
        h.update(_runtime.BOOT_SOURCE.read_bytes())
        h.update(Path(_runtime.__file__).read_bytes())
        lib = _loader.libpython()
        h.update(f"{sys.version} {lib} {lib.stat().st_mtime_ns if lib else ''}".encode())
    return h.hexdigest()[:16]


def _stage(dest: Path, package: str) -> Path:
    """Copy the runtime modules into dest/<package>/, the real package layout, with their
    imports of ``quadfmu`` renamed to ``package``."""
    for rel, path in _sources():
        target = dest / (package + rel[len(_compile.PACKAGE):])
        target.parent.mkdir(parents=True, exist_ok=True)
        target.write_text(_compile.rename_package(path.read_text(encoding="utf-8"), package, str(path)),
                          encoding="utf-8")
        shutil.copystat(path, target)
    return dest / package


def _compiled_files(package: str, pure: bool) -> tuple[list[tuple[str, Path]], str]:
    """(path inside the FMU, file) of the compiled models of ``package`` (none when ``pure``,
    or when they cannot be had here), and the one line that says which models the FMUs carry."""
    folder, why = (None, "--pure") if pure else _compile.ensure_compiled(package=package)
    if folder is None:
        return [], f"quadfmu build: the FMUs carry pure-Python models ({why})"
    return ([("resources/" + rel, f) for rel, f in _compile.extensions(folder, package)],
            f"quadfmu build: the FMUs carry compiled models (mypyc {_compile.mypyc_version()}, "
            f"*{_compile.abi_suffix()}) beside the Python source, which any other Python imports")


def _add_stored(fmu: Path, files: list[tuple[str, Path]]) -> None:
    """Append files to a built FMU, stored as pythonfmu stores its project files."""
    import zipfile
    with zipfile.ZipFile(fmu, "a") as zf:
        for name, f in files:
            zf.write(f, name)


def build_all(out_dir, names=None, loader: bool = True, pure: bool = False,
              standalone: bool = False) -> dict[str, Path]:
    """Build the FMUs (all, or those named) into ``out_dir``; returns name -> path.

    With ``loader`` (the default) and a C compiler, each FMU gets the clean-environment
    loader as its Linux binary; otherwise one line on stderr says why not. With a C
    compiler and mypyc, and not ``pure``, each FMU carries the compiled models too; one
    line on stderr says which models the FMUs carry. With ``standalone`` each FMU also
    carries this CPython's runtime (:mod:`quadfmu.fmus.loader.runtime`); when that cannot
    be built here, :class:`~quadfmu.fmus.loader.runtime.RuntimeUnavailable` says why in one
    line."""
    from pythonfmu.builder import FmuBuilder

    if standalone:
        ok, why = _runtime.plan()
        if not ok:
            raise _runtime.RuntimeUnavailable(f"cannot build standalone FMUs: {why}")
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    built = {}
    with tempfile.TemporaryDirectory(prefix="quadfmu_build_") as tmp:
        tmp = Path(tmp)
        loader_so = None
        if loader:
            try:
                loader_so = _loader.build(tmp / "fmi2_loader.so")
            except _loader.LoaderUnavailable as e:
                print(f"quadfmu build: {e}; the FMUs keep pythonfmu's binary, so a non-Python host "
                      f"needs the environment that `quadfmu host-env` prints", file=sys.stderr)
        record = _loader.python_record()
        package = package_name()
        pkg = _stage(tmp / "stage", package)
        # the compiled models go into each FMU after pythonfmu has built it: the builder
        # imports the slave script in this process, which must not load them (an extension
        # module cannot be loaded again once it has been dropped from sys.modules)
        compiled, line = _compiled_files(package, pure)
        print(line, file=sys.stderr)
        scripts = tmp / "scripts"
        scripts.mkdir()
        key = package[len(_compile.PACKAGE) + 1:]
        for name, script in SLAVES.items():
            if names is not None and name not in names:
                continue
            own = scripts / f"{Path(script).stem}_{key}.py"
            own.write_text(own_modules_first(_compile.rename_package(
                (_HERE / script).read_text(encoding="utf-8"), package, str(_HERE / script)), package),
                encoding="utf-8")
            # the builder imports the script by module name: it must see the staged package
            sys.path.insert(0, str(pkg.parent))
            try:
                path = FmuBuilder.build_FMU(own, dest=out / f"{name}.fmu",
                                            project_files=[pkg],
                                            canGetAndSetFMUstate=True, canSerializeFMUstate=True)
            finally:
                sys.path.remove(str(pkg.parent))
                for m in [m for m in sys.modules if m == own.stem or m == package or m.startswith(package + ".")]:
                    del sys.modules[m]           # the staged copy is deleted after the build
            _add_stored(Path(path), compiled)
            if loader_so is not None:
                _loader.install(Path(path), loader_so, record)
            built[name] = Path(path)
        if standalone:
            if loader_so is None:
                raise _runtime.RuntimeUnavailable("cannot build standalone FMUs without quadfmu's loader "
                                                  "(it needs a C compiler)")
            _add_runtime(built, tmp, record)
    return built


def _add_runtime(built: dict[str, Path], tmp: Path, record: str) -> None:
    """Put one runtime, made for what all the built FMUs import, into each of them."""
    import zipfile
    resources = []
    for name, path in built.items():
        d = tmp / "unpacked" / name
        with zipfile.ZipFile(path) as zf:
            zf.extractall(d)
        resources.append(d / "resources")
    summary = _runtime.build_runtime(tmp / "runtime", resources)
    lines = record + _runtime.record_lines(summary, tmp / "runtime")
    files = _runtime.files(tmp / "runtime")
    for path in built.values():
        _loader.add_files(path, files, lines)
    sizes = summary["sizes"]
    print(f"quadfmu build: each FMU carries CPython {sys.version_info[0]}.{sys.version_info[1]}'s runtime "
          f"(libpython {sizes['libpython'] / 1e6:.1f} MB stripped, {summary['modules']} standard-library "
          f"modules in a {sizes['zip'] / 1e6:.1f} MB zip, {len(summary['extensions'])} extension modules; "
          f"needs glibc >= {summary['glibc']})", file=sys.stderr)


def default_cache_dir() -> Path:
    base = os.environ.get("QUADFMU_CACHE")
    if base:
        return Path(base)
    return Path(os.environ.get("XDG_CACHE_HOME", Path.home() / ".cache")) / "quadfmu" / "fmus"


def ensure_built(cache_dir=None, pure: bool = False, standalone: bool = False) -> dict[str, Path]:
    """The FMUs for the current sources (with compiled models unless ``pure``, with their own
    Python runtime if ``standalone``), built once per content hash."""
    cache = Path(cache_dir) if cache_dir else default_cache_dir()
    if not pure:
        _compile.ensure_compiled(package=package_name())   # first, so that the key says what the FMUs carry
    target = cache / content_hash(pure, standalone)
    paths = {name: target / f"{name}.fmu" for name in SLAVES}
    if all(p.exists() for p in paths.values()):
        return paths
    cache.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix="partial_", dir=cache))
    try:
        build_all(tmp, pure=pure, standalone=standalone)
        target.mkdir(parents=True, exist_ok=True)
        for name, p in paths.items():
            os.replace(tmp / p.name, p)      # atomic per file: concurrent runs stay consistent
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    return paths


def use_compiled_models() -> str:
    """Make this process import the compiled models (compiling them once per content) when
    they can be had and no model module has been imported yet; ``QUADFMU_PURE=1`` keeps it on
    the pure-Python ones. Returns ``"compiled"`` or ``"pure"``, what the process now uses.
    (An FMU that a Python master loads into its own process runs the modules it carries,
    under its build's package name: compiled where it carries them for this CPython.)"""
    if os.environ.get(_compile.PURE_ENV, "") != "1" and not _compile.imported_models():
        folder, _ = _compile.ensure_compiled()
        _compile.activate(folder)
    return _compile.models_in_use()


def slave_classes() -> dict[str, type]:
    """model name -> Fmi2Slave subclass, for in-process runs without FMI (the models as
    this process imports them: see :func:`use_compiled_models`)."""
    classes = {}
    for name, script in SLAVES.items():
        module = importlib.import_module(f"quadfmu.fmus.{Path(script).stem}")
        classes[name] = getattr(module, name)
    return classes
