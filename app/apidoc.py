"""The reference of the Python API (docs/api.md), generated from the docstrings of
``quadfmu.api``'s public names (its ``__all__``) and what they hold.

    python -m quadfmu.apidoc > docs/api.md

``tests/test_api_doc.py`` keeps docs/api.md equal to :func:`markdown` and checks that every
public name, method and property has a docstring.
"""
from __future__ import annotations

import inspect
import re
import sys

from quadfmu import api

INTRO = """# The Python API

Generated from the docstrings of `quadfmu.api` by `python -m quadfmu.apidoc > docs/api.md`
(a test keeps this page current). `import quadfmu` gives these names; the package loads them
when first used, so `import quadfmu` itself stays light (it is bundled inside every FMU).

```python
import quadfmu

sc = quadfmu.load_scenario("lemniscate")          # a file, or a shipped scenario's name
sc.set("plant.m", 0.57)                           # the controller still assumes 0.55 kg
result = quadfmu.run(sc, in_process=True)
result.passed, result.status, result.metrics["rmse_m"]
result.signals["controller.e_p_x"]                  # numpy arrays by timeseries.csv's columns
rows = quadfmu.sweep("lemniscate", grid={"plant.m": [0.54, 0.55, 0.56]}, workers=1)
```

The command line calls the same functions (`quadfmu run`, `sweep`, `build`), so both give
the same results, bit for bit. Bad input raises `quadfmu.InputError`, a `ValueError` whose
message is the line the command line prints. Three short scripts in
[examples/](../examples/) use the API; the scenario format is in
[scenario-format.md](scenario-format.md).
"""


def public_members(cls) -> list[tuple[str, object]]:
    """The public methods and properties a class defines itself, in source order."""
    out = []
    for name, value in vars(cls).items():
        if name.startswith("_"):
            continue
        if isinstance(value, property) or inspect.isfunction(value):
            out.append((name, value))
    return out


def _doc(obj) -> str:
    """The docstring as Markdown: ``code`` and :role:`name` become `code`."""
    text = inspect.cleandoc(obj.__doc__ or "")
    text = re.sub(r":[a-z]+:`~?([^`]+)`", r"`\1`", text)
    return re.sub(r"``([^`]+)``", r"`\1`", text)


def _signature(name: str, func) -> str:
    sig = str(inspect.signature(func))
    sig = sig.replace("(self, ", "(").replace("(self)", "()")
    return f"{name}{sig}"


def _section(name: str, obj) -> list[str]:
    if inspect.isclass(obj):
        bases = [b.__name__ for b in obj.__bases__ if b is not object]
        head = f"class {name}" + (f"({', '.join(bases)})" if bases else "")
        lines = [f"## `{name}`", "", "```python", head, "```", "", _doc(obj), ""]
        for mname, member in public_members(obj):
            if isinstance(member, property):
                kind = "property, settable" if member.fset is not None else "property"
                lines += [f"### `{name}.{mname}` ({kind})", "", _doc(member), ""]
            else:
                lines += [f"### `{name}.{mname}`", "", "```python", _signature(mname, member), "```",
                          "", _doc(member), ""]
        return lines
    return [f"## `{name}`", "", "```python", _signature(name, obj), "```", "", _doc(obj), ""]


def markdown() -> str:
    """docs/api.md: the introduction and one section per public name of quadfmu.api."""
    lines = [INTRO.rstrip("\n"), "", "Contents: " + ", ".join(f"[`{n}`](#{n.lower()})" for n in api.__all__), ""]
    for name in api.__all__:
        lines += _section(name, getattr(api, name))
    return "\n".join(lines).rstrip("\n") + "\n"


if __name__ == "__main__":
    sys.stdout.write(markdown())
