"""The documents cite what exists: every test that docs/ERRATA.md names as the check of a
correction is a test of this suite."""
import ast
import re
from pathlib import Path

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
