"""What `pip install .` gives a user: ranges, no test tool, and a package whose every module
(but the few that belong to an extra) imports without the extras' packages; and what the
editable install of docs/tests.md gives a contributor: the working tree, edits seen at once."""
from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

if sys.version_info >= (3, 11):
    import tomllib
else:                                   # pragma: no cover
    import tomli as tomllib

ROOT = Path(__file__).resolve().parent.parent
PYPROJECT = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))

#: the test tools and the checkers' tools: extras, never the main install
TOOLS = {"pytest", "hypothesis", "fmu-manipulation-toolbox"}
#: the packages only the extras bring
EXTRA_ONLY = ["hypothesis", "fmu_manipulation_toolbox", "pytest", "scipy", "dask", "distributed", "pyarrow",
              "libcosimpy", "ecospy"]
#: the modules that are an extra's own, imported only by the command that needs the extra:
#: the Dask engine of `quadfmu sweep --dask` (sweep), the fidelity report's integrator (scipy)
EXTRA_MODULES = {"quadfmu.orchestrator.sweep.dask_tasks": "distributed",
                 "quadfmu.report.fidelity": "scipy", "quadfmu.report.lyapunov": "scipy"}


def _name(requirement: str) -> str:
    return re.sub(r"[-_.]+", "-", re.match(r"[A-Za-z0-9_.-]+", requirement).group(0)).lower()


def test_the_main_install_pins_nothing_exactly_and_brings_no_test_tool():
    deps = PYPROJECT["project"]["dependencies"]
    assert not [d for d in deps if "==" in d], deps
    assert not {_name(d) for d in deps} & TOOLS, deps
    # the model compiler stays, so that the first command flies compiled models, as a range
    [mypy] = [d for d in deps if _name(d) == "mypy"]
    assert "[mypyc]" in mypy and ">=" in mypy and "<" in mypy.replace("<=", ""), mypy
    extras = PYPROJECT["project"]["optional-dependencies"]
    assert {"hypothesis", "fmu-manipulation-toolbox"} <= {_name(d) for d in extras["check"]}
    assert {"hypothesis", "fmu-manipulation-toolbox", "pytest", "tbb"} <= {_name(d) for d in extras["test"]}
    # quadfmu masters' engines are an extra of their own, and the tests have each of them
    masters = {_name(d) for d in extras["masters"]}
    assert {"libcosimpy", "ecospy", "tbb", "fmu-manipulation-toolbox"} <= masters
    assert masters <= {_name(d) for d in extras["test"]}


_IMPORT_ALL = """
import importlib, importlib.abc, pkgutil, sys
BLOCKED = set(sys.argv[1].split(","))
class Blocker(importlib.abc.MetaPathFinder):
    def find_spec(self, name, path=None, target=None):
        if name.partition(".")[0] in BLOCKED:
            raise ImportError(f"No module named {name!r} (not installed)")
        return None
sys.meta_path.insert(0, Blocker())
failed = []
for package in sys.argv[2].split(","):
    modules = [package] + [m.name for m in pkgutil.iter_modules(importlib.import_module(package).__path__,
                                                                  package + ".")
                           if not m.ispkg and not m.name.endswith(".__main__")]
    for name in modules:
        try:
            importlib.import_module(name)
        except ImportError as e:
            failed.append(f"{name}: {e}")
print("\\n".join(failed))
"""


def test_every_module_of_the_main_install_imports_without_the_extras():
    """Each module of each package pyproject.toml lists imports with the extras' packages
    hidden, except the modules that are an extra's own, and those fail on that extra's package."""
    packages = PYPROJECT["tool"]["setuptools"]["packages"]
    p = subprocess.run([sys.executable, "-c", _IMPORT_ALL, ",".join(EXTRA_ONLY), ",".join(packages)],
                       capture_output=True, text=True, timeout=300, cwd="/")
    assert p.returncode == 0, p.stderr
    failed = dict(line.split(": ", 1) for line in p.stdout.splitlines() if line)
    assert set(failed) == set(EXTRA_MODULES), failed
    for module, package in EXTRA_MODULES.items():
        assert repr(package) in failed[module], failed[module]


# --------------------------------------------------------------------------- the contributor's loop

#: where each named module is found through sys.path alone (importlib's PathFinder, no import
#: hook and nothing executed: what an editor or a static analyser can follow)
_PROBE = """
import importlib.machinery, json, os, sys
out = {}
for name in sys.argv[1].split(","):
    parts, path, spec = name.split("."), None, None
    for i in range(len(parts)):
        spec = importlib.machinery.PathFinder.find_spec(".".join(parts[:i + 1]), path)
        if spec is None:
            break
        path = spec.submodule_search_locations
    out[name] = os.path.realpath(spec.origin) if spec is not None else None
print(json.dumps(out))
"""


def _copy_project(dest: Path) -> Path:
    """What the build reads: pyproject.toml, README.md and the package folders."""
    import shutil

    dest.mkdir()
    for name in ("pyproject.toml", "README.md"):
        shutil.copy2(ROOT / name, dest / name)
    folders = {Path(d).parts[0] for d in PYPROJECT["tool"]["setuptools"]["package-dir"].values()}
    for folder in sorted(folders):
        shutil.copytree(ROOT / folder, dest / folder, ignore=shutil.ignore_patterns("__pycache__", "*.so"))
    return dest


@pytest.mark.slow
def test_a_strict_editable_install_runs_the_working_tree_and_sees_an_edit_without_reinstall(tmp_path):
    """docs/tests.md's loop, `pip install -e . --config-settings editable_mode=strict`, on a
    copy of the project in a fresh venv: every package pyproject.toml maps resolves to its
    folder of the tree through sys.path alone (the .pth names a folder of links, no import
    hook, so editors and static analysers follow the imports between packages); an
    edit to a module is what the next process imports; a module added to the tree is not
    seen before the next install (docs/tests.md says what needs one)."""
    import json
    import venv

    tree = _copy_project(tmp_path / "tree")
    env_dir = tmp_path / "venv"
    venv.EnvBuilder(with_pip=True).create(env_dir)
    python = env_dir / "bin" / "python"

    def install():
        p = subprocess.run([str(python), "-m", "pip", "install", "-q", "--no-deps", "-e", str(tree),
                            "--config-settings", "editable_mode=strict"], capture_output=True, text=True,
                           timeout=600)
        assert p.returncode == 0, p.stderr[-2000:]

    def probe(*names):
        p = subprocess.run([str(python), "-c", _PROBE, ",".join(names)], capture_output=True, text=True,
                           cwd=tmp_path, timeout=120, env={"PATH": os.environ.get("PATH", "/usr/bin:/bin")})
        assert p.returncode == 0, p.stderr
        return json.loads(p.stdout)

    install()
    mapping = PYPROJECT["tool"]["setuptools"]["package-dir"]
    got = probe(*mapping)
    assert got == {pkg: str((tree / folder / "__init__.py").resolve()) for pkg, folder in mapping.items()}, got
    [pth] = (env_dir / "lib").glob("python3*/site-packages/__editable__.quadfmu-*.pth")
    lines = [ln for ln in pth.read_text().splitlines() if ln.strip()]
    assert lines and all(Path(ln).is_dir() and not ln.startswith("import") for ln in lines), lines

    kin = tree / "plant" / "kinematics.py"
    kin.write_text(kin.read_text() + "\nEDITED = 'seen without reinstall'\n")
    p = subprocess.run([str(python), "-c", "import quadfmu.plant.kinematics as k; print(k.EDITED)"],
                       capture_output=True, text=True, cwd=tmp_path, timeout=60)
    assert p.stdout.strip() == "seen without reinstall", p.stderr

    (tree / "plant" / "added.py").write_text("ADDED = True\n")
    assert probe("quadfmu.plant.added")["quadfmu.plant.added"] is None       # until the next install
