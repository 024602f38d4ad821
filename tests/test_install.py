"""What `pip install .` gives a user: ranges, no test tool, and a package whose every module
(but the few that belong to an extra) imports without the extras' packages."""
from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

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
