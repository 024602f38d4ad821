"""What runs inside a built FMU needs the standard library only.

Each built FMU is unpacked and every Python file in its ``resources/`` is parsed (ast):
none imports numpy or scipy anywhere, and following the imports from the FMU's slave
module (``slavemodule.txt``) through the modules the FMU carries reaches nothing but
those modules and the standard library. The bundled ``quadfmu`` package holds exactly
the modules some slave reaches. The import walk here is written independently of the
builder's.
"""
from __future__ import annotations

import ast
import re
import sys
import zipfile
from pathlib import Path

import pytest

from quadfmu.fmus import build, loader

FORBIDDEN = {"numpy", "scipy"}


@pytest.fixture(scope="module")
def unpacked(quad_fmus, tmp_path_factory):
    out = {}
    for name, path in quad_fmus.items():
        d = tmp_path_factory.mktemp(name)
        with zipfile.ZipFile(path) as zf:
            zf.extractall(d)
        out[name] = d / "resources"
    return out


def _modules(resources: Path) -> dict[str, Path]:
    """Dotted name -> file of every module under resources/ (top-level scripts and packages)."""
    out = {}
    for f in resources.rglob("*.py"):
        parts = list(f.relative_to(resources).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
        out[".".join(parts)] = f
    return out


def _imports(path: Path, name: str) -> list[tuple[str, tuple[str, ...]]]:
    """(module, imported names) for every import statement in the file, relative ones made
    absolute."""
    is_pkg = path.name == "__init__.py"
    package = name if is_pkg else name.rpartition(".")[0]
    out = []
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            out += [(a.name, ()) for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            mod = node.module or ""
            if node.level:
                base = package.split(".")[:len(package.split(".")) - node.level + 1]
                mod = ".".join([p for p in base if p] + ([mod] if mod else []))
            out.append((mod, tuple(a.name for a in node.names)))
    return out


def _reach(resources: Path) -> tuple[set[str], set[str]]:
    """Modules of the FMU reached from its slave module, and imports reached that are
    neither the FMU's modules nor the standard library."""
    mods = _modules(resources)
    start = (resources / "slavemodule.txt").read_text().strip()
    assert start in mods, start
    seen, foreign, todo = set(), set(), [start]
    while todo:
        name = todo.pop()
        if name in seen:
            continue
        seen.add(name)
        for mod, names in _imports(mods[name], name):
            parts = mod.split(".")
            # the packages on the way are imported too
            targets = [".".join(parts[:k]) for k in range(1, len(parts) + 1)]
            targets += [f"{mod}.{n}" for n in names if f"{mod}.{n}" in mods]
            for t in targets:
                if t in mods:
                    todo.append(t)
            if mod not in mods and parts[0] not in sys.stdlib_module_names and parts[0] != "__future__":
                foreign.add(mod)
    return seen, foreign


def test_no_module_in_any_fmu_imports_numpy_or_scipy(unpacked):
    for name, resources in unpacked.items():
        files = list(resources.rglob("*.py"))
        assert len(files) > 10, name
        for f in files:
            for mod, _ in _imports(f, ".".join(f.relative_to(resources).with_suffix("").parts)):
                assert mod.split(".")[0] not in FORBIDDEN, f"{name}: {f.relative_to(resources)} imports {mod}"


def test_the_slaves_reach_only_bundled_modules_and_the_standard_library(unpacked):
    for name, resources in unpacked.items():
        seen, foreign = _reach(resources)
        assert not foreign, f"{name}: the slave reaches {sorted(foreign)}"
        assert "pythonfmu.fmi2slave" in seen and any(m.startswith(build.package_name() + ".") for m in seen), \
            sorted(seen)


def test_every_fmu_bundles_exactly_the_quadfmu_modules_some_slave_reaches(unpacked):
    package = build.package_name()
    reached = set()
    bundles = {}
    for name, resources in unpacked.items():
        seen, _ = _reach(resources)
        reached |= {m for m in seen if m.split(".")[0] == package}
        bundles[name] = {m for m in _modules(resources) if m.split(".")[0] == package}
    first = next(iter(bundles.values()))
    assert all(b == first for b in bundles.values()), "the FMUs carry different quadfmu modules"
    assert first == reached, (sorted(first - reached), sorted(reached - first))
    assert f"{package}.fmus.build" not in first and f"{package}.fmus.interface" not in first


def test_each_fmu_imports_its_modules_under_its_builds_name_only(unpacked):
    """FMUs of different builds share one interpreter in a process: no module inside an FMU
    imports ``quadfmu`` (whichever was loaded first), only the package of its own build, whose
    name carries a key of the bundled code; the slave module carries the same key."""
    package = build.package_name()
    assert re.fullmatch(r"quadfmu_[0-9a-f]{12}", package), package
    for name, resources in unpacked.items():
        tops = {p.name for p in resources.iterdir() if p.is_dir() and p.name.startswith("quadfmu")}
        assert tops == {package}, (name, tops)
        slave = (resources / "slavemodule.txt").read_text().strip()
        assert slave.endswith("_" + package.split("_", 1)[1]), (name, slave)
        for f in resources.rglob("*.py"):
            for mod, _ in _imports(f, ".".join(f.relative_to(resources).with_suffix("").parts)):
                top = mod.split(".")[0]
                assert top != "quadfmu", f"{name}: {f.relative_to(resources)} imports {mod}"
                assert not top.startswith("quadfmu_") or top == package or f.parent == resources, (name, f, mod)


def test_the_only_binaries_in_resources_are_compiled_models_beside_their_source(unpacked):
    """Compiled models (quadfmu build with a C compiler and mypyc) are extension modules for
    the building CPython, each beside the .py it was compiled from (what any other Python
    imports), plus mypyc's one shared library; nothing else in resources/ is not Python."""
    from quadfmu.fmus import compile as _compile
    suffix = _compile.abi_suffix()
    package = build.package_name()
    expected = {"/".join(_compile.renamed(m, package).split(".")) + suffix for m in _compile.MODULES + (_compile.SHARED,)}
    for name, resources in unpacked.items():
        other = sorted(str(f.relative_to(resources)) for f in resources.rglob("*")
                       if f.is_file() and f.suffix not in (".py", ".txt", ".cfg")
                       and "pythonfmu" not in f.relative_to(resources).parts)
        assert other in ([], sorted(expected)), (name, other)
        for rel in other:
            if not rel.startswith("/".join(_compile.renamed(_compile.SHARED, package).split("."))):
                assert (resources / (rel[:-len(suffix)] + ".py")).is_file(), (name, rel)


def test_the_build_records_this_python_for_the_loader():
    path = build.ensure_built()["QuadPlant"]
    if not loader.installed(path):
        pytest.skip("the FMUs were built without quadfmu's loader (no C compiler)")
    with zipfile.ZipFile(path) as zf:
        record = zf.read(loader.CONFIG).decode()
        names = zf.namelist()
    values = dict(l.split("=", 1) for l in record.splitlines() if l and not l.startswith("#"))
    assert values["home"] == sys.base_prefix
    assert values["version"] == f"{sys.version_info[0]}.{sys.version_info[1]}"
    assert Path(values["libpython"]).is_file() and Path(values["libpython"]) == loader.libpython()
    assert {"binaries/linux64/QuadPlant.so", "binaries/linux64/QuadPlant_pythonfmu.so"} <= set(names)


def test_without_a_c_compiler_the_build_says_so_and_keeps_pythonfmus_binary(tmp_path, monkeypatch, capfd):
    import pythonfmu
    monkeypatch.setenv("CC", str(tmp_path / "no-such-cc"))
    built = build.build_all(tmp_path / "out", names=["QuadReference"])
    err = capfd.readouterr().err
    lines = [l for l in err.splitlines() if l.startswith("quadfmu build:")]
    # one line for the loader, one for the models: both say why
    assert len(lines) == 2, err
    assert "no-such-cc" in lines[0] and "quadfmu host-env" in lines[0], err
    assert "pure-Python models" in lines[1] and "no-such-cc" in lines[1], err
    path = built["QuadReference"]
    assert not loader.installed(path)
    original = Path(pythonfmu.__file__).parent / "resources" / "binaries" / "linux64" / "libpythonfmu-export.so"
    with zipfile.ZipFile(path) as zf:
        assert zf.read("binaries/linux64/QuadReference.so") == original.read_bytes()
        assert "binaries/linux64/QuadReference_pythonfmu.so" not in zf.namelist()
        assert not [n for n in zf.namelist() if n.startswith("resources/") and n.endswith(".so")]
