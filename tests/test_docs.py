"""The documents cite what exists and say what the code says: every test that docs/ERRATA.md
names as the check of a correction is a test of this suite; the scenario format page is the
schema module's docstring, whose example shows every key the reader takes; the limits and the
counts of FMUs the pages give are the scenario files' and the builder's."""
import ast
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent


def _test_functions() -> set[str]:
    names = set()
    for path in (ROOT / "tests").glob("test_*.py"):
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.FunctionDef) and node.name.startswith("test_"):
                names.add(node.name)
    return names


def test_every_test_the_errata_cite_exists():
    text = (ROOT / "docs" / "ERRATA.md").read_text(encoding="utf-8")
    cited = set(re.findall(r"\b(test_\w+)`", text))
    assert len(cited) >= 20
    assert sorted(cited - _test_functions()) == []


def test_the_errata_cited_by_the_code_is_in_the_repository():
    for path in ROOT.glob("**/*.py"):
        if ".git" in path.parts or "build" in path.parts or path == Path(__file__).resolve():
            continue
        text = path.read_text(encoding="utf-8", errors="replace")
        assert "shared/paper" not in text, f"{path.relative_to(ROOT)} cites an errata outside the repository"


# --------------------------------------------------------------------------- the scenario format


def _schema_example() -> dict:
    """The example of every key in the schema module's docstring (its "The keys" block)."""
    try:
        import tomllib
    except ModuleNotFoundError:      # Python 3.10
        import tomli as tomllib
    from quadfmu.orchestrator import schema

    block = schema.__doc__.split("\nThe keys\n--------\n", 1)[1].split("::\n\n", 1)[1]
    lines = []
    for line in block.split("\n"):
        if line.strip() and not line.startswith("    "):
            break
        lines.append(line[4:])
    return tomllib.loads("\n".join(lines))


def _at(data, path):
    for p in path:
        data = data[p]
    return data


def _known_keys(data, path, parse) -> set[str]:
    """The keys the reader takes in the table at ``path``: from its one-line refusal of a key
    it does not know, which lists them."""
    import copy

    from quadfmu.orchestrator import ScenarioError

    changed = copy.deepcopy(data)
    _at(changed, path)["zz_not_a_key"] = 1
    try:
        parse(changed)
    except ScenarioError as e:
        m = re.search(r"zz_not_a_key: unknown key \(known: (.*)\)$", str(e))
        assert m, str(e)
        return set(m.group(1).split(", "))
    raise AssertionError(f"the reader took an unknown key at {path}")


def test_the_scenario_format_page_is_the_schema_modules_docstring():
    from quadfmu.orchestrator import schemadoc
    assert (ROOT / "docs" / "scenario-format.md").read_text(encoding="utf-8") == schemadoc.markdown(), \
        f"docs/scenario-format.md is out of date: {schemadoc.COMMAND}"


def test_the_schemas_example_is_a_scenario_and_shows_every_key_the_reader_takes():
    """The example parses; for each kind of table, the keys it shows are the keys the reader
    takes there (a key added to the reader and not to the schema fails this)."""
    from quadfmu.orchestrator import parse_scenario
    from quadfmu.orchestrator.sweep.design import parse_file_design

    # read as a file of scenarios/ would be (a variant's system file is relative to it)
    def parse_scenario(d, _parse=parse_scenario):
        return _parse(d, base_dir=ROOT / "scenarios")

    data = _schema_example()
    parse_scenario(data)
    arrays = {name: [(name, i) for i in range(len(data[name]))]
              for name in ("events", "criteria", "claims", "plots", "comparisons", "agree")}
    groups = {
        "top": [()], "scenario": [("scenario",)], "record": [("record",)], "abort": [("abort",)],
        "summary": [("summary",)], **arrays,
        "fmus": [("fmus", k) for k in data["fmus"]],
        "connections": [("connections", i) for i, c in enumerate(data["connections"]) if "match" not in c],
        "connections by name": [("connections", i) for i, c in enumerate(data["connections"]) if "match" in c],
        "metrics": [("metrics", k) for k, m in data["metrics"].items() if m["kind"] != "value"],
        "value metrics": [("metrics", k) for k, m in data["metrics"].items() if m["kind"] == "value"],
        "variants": [("variants", k) for k in data["variants"]],
        "variant fmus": [("variants", k, "fmus", f) for k, v in data["variants"].items() for f in v.get("fmus", {})],
    }
    for name, paths in groups.items():
        assert paths, f"the schema shows no {name} table"
        shown = set().union(*(set(_at(data, p)) for p in paths))
        assert shown == _known_keys(data, paths[0], parse_scenario), name
    sweep = {"sweep": data["sweep"]}
    parse_file_design(data["sweep"], "schema")
    assert set(data["sweep"]) == _known_keys(sweep, ("sweep",), lambda d: parse_file_design(d["sweep"], "schema"))


# --------------------------------------------------------------------------- limits and counts


_UNITS = {"": 1.0, "s": 1.0, "m": 1.0, "mm": 1e-3, "N": 1.0, "rad": 1.0}


def _cells(row: str) -> list[str]:
    """The cells of a Markdown table row (a pipe escaped as \\| stays in its cell)."""
    return [c.strip() for c in re.split(r"(?<!\\)\|", row.strip().strip("|"))]


def test_the_readmes_lemniscate_table_gives_the_scenarios_limits():
    """Row by row, in the file's order, the limit the README gives each criterion of the
    lemniscate is the one scenarios/lemniscate.toml sets."""
    from quadfmu.orchestrator import read_scenario

    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    section = readme.split("\n## The lemniscate\n", 1)[1].split("\n## ", 1)[0]
    rows = [line for line in section.splitlines() if line.startswith("|")][2:]
    limits = []
    for row in rows:
        m = re.fullmatch(r"([-+0-9.e]+) ?([a-zA-Z]*)", _cells(row)[1])
        assert m and m.group(2) in _UNITS, row
        limits.append(float(m.group(1)) * _UNITS[m.group(2)])
    criteria = read_scenario(ROOT / "scenarios" / "lemniscate.toml").criteria
    assert limits == pytest.approx([c.limit for c in criteria], rel=1e-12, abs=0)


_NUMBERS = {w: i for i, w in enumerate(
    "zero one two three four five six seven eight nine ten eleven twelve thirteen fourteen fifteen "
    "sixteen seventeen eighteen nineteen twenty".split())}
_COUNT = re.compile(r"\b(" + "|".join(_NUMBERS) + r")\s+(?:(?:standalone|more)\s+)?FMUs\b", re.I)


def _wrong_counts(text: str, total: int, lemniscate: int) -> list[str]:
    """Every "N FMUs" of a page's text that is not the builder's number (``total``), nor the
    lemniscate's (``lemniscate``, written "the lemniscate's N FMUs"), nor the number of FMU
    names (Quad...) its sentence lists after it."""
    text = " ".join(text.split())
    out = []
    for m in _COUNT.finditer(text):
        n = _NUMBERS[m.group(1).lower()]
        rest = re.split(r"(?<=[.;:])\s", text[m.end():], maxsplit=1)[0]
        names = set(re.findall(r"\bQuad[A-Z]\w*", rest))
        if n == total or n == len(names) or (n == lemniscate and text[:m.start()].endswith("lemniscate's ")):
            continue
        out.append(f"{m.group(0)!r} in '...{text[max(0, m.start() - 60):m.end() + 40]}...'")
    return out


def test_every_count_of_fmus_in_the_docs_is_the_builders_or_names_its_fmus():
    from quadfmu.fmus import build
    from quadfmu.orchestrator import read_scenario

    total = len(build.SLAVES)
    lemniscate = len(read_scenario(ROOT / "scenarios" / "lemniscate.toml").fmus)
    pages = [ROOT / "README.md", ROOT / "orchestrator" / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
    wrong = [f"{p.relative_to(ROOT)}: {w}" for p in pages
             for w in _wrong_counts(p.read_text(encoding="utf-8"), total, lemniscate)]
    assert wrong == []


def test_the_count_check_can_fail():
    text = ("The build writes the eleven FMUs. The C host flies the lemniscate's five FMUs. Import the "
            "two FMUs QuadPlant and QuadReference. Three more FMUs, QuadRotors, QuadSensors and "
            "QuadWind, wire in. All seven FMUs pass. The lemniscate's four FMUs fly. Two FMUs often "
            "carry one value.")
    wrong = _wrong_counts(text, total=11, lemniscate=5)
    assert [w.split(" in ")[0] for w in wrong] == ["'seven FMUs'", "'four FMUs'", "'Two FMUs'"]


def test_the_designs_fmu_table_has_every_fmu_of_the_builder():
    from quadfmu.fmus import build

    design = (ROOT / "docs" / "design.md").read_text(encoding="utf-8")
    table = design.split("\n## The FMUs\n", 1)[1].split("\n\n", 2)[0]
    listed = set(re.findall(r"`(Quad\w+)`", table))
    assert listed == set(build.SLAVES)
