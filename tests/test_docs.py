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
