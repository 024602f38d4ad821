"""The import rules of the layers (docs/design.md, "The layers"), read from the source files.

Each package may import the quadfmu packages listed for it and the third-party packages
listed for it; the standard library is always allowed. Every ``import`` statement counts,
also those inside functions.
"""
from __future__ import annotations

import ast
import importlib.util
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent

#: folder -> the package it is installed as (pyproject.toml's package-dir)
FOLDERS = {"app": "quadfmu", "paper": "quadfmu.paper", "plant": "quadfmu.plant",
           "controllers": "quadfmu.controllers", "fmus": "quadfmu.fmus",
           "orchestrator": "quadfmu.orchestrator", "interop": "quadfmu.interop",
           "report": "quadfmu.report", "scenarios": "quadfmu.scenarios"}

#: the slave scripts and the modules they load inside an FMU: pythonfmu and the standard
#: library only, so that an FMU runs on any Python with nothing installed
FMU_RUNTIME = ("quadfmu.fmus.slave", "quadfmu.fmus.ports", "quadfmu.fmus.quadfmu_")

ALL = "*"
#: layer -> (quadfmu packages it may import, third-party packages it may import)
RULES: dict[str, tuple[set[str] | str, set[str] | str]] = {
    "quadfmu.paper": (set(), set()),
    "quadfmu.scenarios": (set(), set()),
    "quadfmu.plant": ({"quadfmu.paper"}, set()),
    "quadfmu.controllers": ({"quadfmu.paper", "quadfmu.plant"}, set()),
    "quadfmu.fmus": ({"quadfmu", "quadfmu.paper", "quadfmu.plant", "quadfmu.controllers"}, {"pythonfmu"}),
    "quadfmu.orchestrator": (set(), {"numpy", "matplotlib", "fmpy", "pythonfmu", "tomli"}),
    "quadfmu.orchestrator.sweep": ({"quadfmu.orchestrator"},
                                   {"numpy", "matplotlib", "dask", "distributed", "pyarrow"}),
    "quadfmu.interop": ({"quadfmu.orchestrator", "quadfmu.fmus.loader"},
                        {"numpy", "fmpy", "lxml", "hypothesis", "fmu_manipulation_toolbox", "libcosimpy",
                         "ecospy"}),
    "quadfmu.report": ({"quadfmu.paper", "quadfmu.plant", "quadfmu.controllers", "quadfmu.fmus",
                        "quadfmu.orchestrator", "quadfmu.interop"}, {"numpy", "matplotlib", "scipy"}),
    "quadfmu": (ALL, ALL),       # the package root: the command line and its benchmark
}


def _modules():
    """(module name, path) of every source module of the package."""
    for folder, package in FOLDERS.items():
        for path in sorted((ROOT / folder).rglob("*.py")):
            parts = list(path.relative_to(ROOT / folder).with_suffix("").parts)
            if parts[-1] == "__init__":
                parts.pop()
            yield ".".join([package, *parts]), path


def _imports(module: str, path: Path) -> set[str]:
    """Absolute names imported anywhere in the file; ``from a import b`` gives a.b when
    that is a module, else a."""
    package = module if path.name == "__init__.py" else module.rpartition(".")[0]
    out = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"), str(path))):
        if isinstance(node, ast.Import):
            out.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")[:len(package.split(".")) - node.level + 1]
                name = ".".join(base + ([node.module] if node.module else []))
            else:
                name = node.module
            for a in node.names:
                full = f"{name}.{a.name}"
                out.add(full if full.startswith("quadfmu") and _is_module(full) else name)
    return out


def _is_module(name: str) -> bool:
    try:
        return importlib.util.find_spec(name) is not None
    except (ImportError, ValueError):
        return False


def _layer(module: str) -> str:
    for layer in sorted(RULES, key=len, reverse=True):
        if module == layer or module.startswith(layer + "."):
            return layer
    raise AssertionError(f"{module} is in no layer")


def _within(name: str, allowed: set[str]) -> bool:
    return any(name == a or name.startswith(a + ".") for a in allowed)


MODULES = dict(_modules())


def test_every_source_file_is_in_a_layer():
    assert len(MODULES) > 50
    for module in MODULES:
        _layer(module)


def violations(module: str, path: Path) -> list[str]:
    """The imports of the file at ``path``, as module ``module``, that its layer forbids."""
    layer = _layer(module)
    own, third = RULES[layer]
    bad = []
    names = _imports(module, path)
    for name in sorted(names):
        top = name.split(".")[0]
        if top == "quadfmu":
            if own == ALL or _within(name, {layer}) or _within(name, own - {"quadfmu"}) \
                    or (name == "quadfmu" and "quadfmu" in own):      # the root: __version__ only
                continue
            bad.append(name)
        elif top in sys.stdlib_module_names or top == "__future__":
            continue
        elif third != ALL and top not in third:
            bad.append(name)
    if module.startswith(FMU_RUNTIME):
        bad += [n for n in names if n.split(".")[0] not in sys.stdlib_module_names | {"quadfmu", "pythonfmu"}]
    return sorted(set(bad))


@pytest.mark.parametrize("module", sorted(MODULES))
def test_imports_follow_the_layers(module):
    bad = violations(module, MODULES[module])
    assert not bad, f"{module} ({_layer(module)}) imports {bad}"


def test_the_engine_imports_nothing_of_the_quadrotor():
    engine = [m for m in MODULES if m.startswith(("quadfmu.orchestrator", "quadfmu.interop"))]
    assert len(engine) > 15
    for module in engine:
        quad = {n for n in _imports(module, MODULES[module])
                if _within(n, {"quadfmu.paper", "quadfmu.plant", "quadfmu.controllers", "quadfmu.report",
                               "quadfmu.scenarios", "quadfmu.cli", "quadfmu.bench"})
                or _within(n, {"quadfmu.fmus"}) and not _within(n, {"quadfmu.fmus.loader"})}
        assert not quad, f"{module} imports {sorted(quad)}"


def test_nothing_but_the_entry_point_imports_the_command_line():
    users = sorted(m for m in MODULES if m != "quadfmu.__main__"
                   and any(_within(n, {"quadfmu.cli"}) for n in _imports(m, MODULES[m])))
    assert users == []


def test_the_api_stands_on_no_command_line():
    """quadfmu.api builds what it runs from Python values; the command line parses its
    arguments into calls of it, not the other way round."""
    assert "argparse" not in _imports("quadfmu.api", MODULES["quadfmu.api"])


def test_the_rules_can_fail(tmp_path):
    """A plant module that imports the engine and numpy, and an FMU runtime module that
    imports numpy, are each caught."""
    src = tmp_path / "bad.py"
    src.write_text("import math\nimport numpy as np\n\n\ndef f():\n"
                   "    from quadfmu.orchestrator import run_scenario\n    from ..paper import M\n")
    assert violations("quadfmu.plant.bad", src) == ["numpy", "quadfmu.orchestrator"]
    assert violations("quadfmu.fmus.quadfmu_bad", src) == ["numpy", "quadfmu.orchestrator"]
    assert violations("quadfmu.orchestrator.bad", src) == ["quadfmu.paper"]
