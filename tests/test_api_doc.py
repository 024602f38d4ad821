"""docs/api.md is the API's docstrings as they are (as docs/interface.md is the slaves'
variables): regenerate it with `python -m quadfmu.apidoc > docs/api.md`. Every public name of
the API, and every public method and property of its classes, has a docstring."""
from __future__ import annotations

import inspect
import re
from pathlib import Path

import quadfmu
from quadfmu import api, apidoc

ROOT = Path(__file__).resolve().parent.parent


def test_the_api_page_is_current():
    assert (ROOT / "docs" / "api.md").read_text(encoding="utf-8") == apidoc.markdown()


def test_every_public_name_method_and_property_has_a_docstring():
    missing = []
    for name in api.__all__:
        obj = getattr(api, name)
        if not (obj.__doc__ or "").strip():
            missing.append(name)
        if inspect.isclass(obj):
            members = apidoc.public_members(obj)
            missing += [f"{name}.{m}" for m, v in members if not (v.__doc__ or "").strip()]
    assert missing == []
    assert len(api.__all__) >= 8


def test_the_package_root_gives_the_api_by_name():
    for name in quadfmu._API:
        assert name in api.__all__ and getattr(quadfmu, name) is getattr(api, name)
    assert {"load_scenario", "run", "sweep", "build"} <= set(dir(quadfmu))


def test_the_readme_example_runs_and_shows_what_its_comments_say(capsys):
    """The README's ten lines run, and the figures their comments quote are what they print."""
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    section = readme.split("## From Python", 1)[1]
    code = section.split("```python\n", 1)[1].split("```", 1)[0]
    assert len(code.strip().splitlines()) <= 10
    comments = [line.split("#", 1)[1] for line in code.splitlines() if line.startswith("print(")]
    exec(compile(code, "README.md", "exec"), {})
    status, rmse, largest = capsys.readouterr().out.splitlines()
    assert comments[0].strip().startswith(status)
    quoted = [float(x) for x in re.findall(r"\d+\.\d+", comments[1])]
    assert [round(1e3 * float(x), 1) for x in rmse.strip("[]").split(",")] == quoted
    assert [round(1e3 * float(largest), 1)] == [float(x) for x in re.findall(r"\d+\.\d+", comments[2])]
