"""Every relative link of README.md, docs/*.md and orchestrator/README.md resolves: the file (or folder) exists, and an
``#anchor`` names a heading of the target page (or an explicit ``id``/``name`` anchor), with
GitHub's slug rules: the heading's text as rendered (code spans and links reduced to their
text), lowercased, every character that is not a letter, digit, space, hyphen or underscore
removed, each space a hyphen, and a repeated slug suffixed -1, -2, ... in page order. So moving
a section cannot break a link silently; the synthetic pages below show the check fails on each
kind of broken link."""
from __future__ import annotations

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent

_FENCE = re.compile(r"^ {0,3}(`{3,}|~{3,})")
_HEADING = re.compile(r"^ {0,3}(#{1,6})[ \t]+(.*?)[ \t#]*$")
_CODE_SPAN = re.compile(r"(`+)(.+?)\1", re.S)
_LINK = re.compile(r"!?\[((?:[^\[\]]|\[[^\[\]]*\])*)\]\(\s*<?([^)\s>]+)>?(?:\s+[\"'][^)]*[\"'])?\s*\)")
_REF_DEF = re.compile(r"^ {0,3}\[[^\]]+\]:\s*<?(\S+?)>?(?:\s.*)?$", re.M)
_HTML_ANCHOR = re.compile(r"<a\s[^>]*(?:name|id)\s*=\s*[\"']([^\"']+)[\"']", re.I)


def _prose_lines(text: str) -> list[str]:
    """The lines of a page with fenced code blocks blanked (their '#' lines are no headings,
    their brackets no links)."""
    out, fence = [], None
    for line in text.split("\n"):
        m = _FENCE.match(line)
        if fence is None and m:
            fence = m.group(1)[0] * len(m.group(1))
            out.append("")
        elif fence is not None:
            if line.strip().startswith(fence) and set(line.strip()) <= {fence[0]}:
                fence = None
            out.append("")
        else:
            out.append(line)
    return out


def slug(heading: str) -> str:
    """GitHub's anchor of a heading's text (before de-duplication)."""
    text = _CODE_SPAN.sub(lambda m: m.group(2), heading)
    text = re.sub(r"!?\[((?:[^\[\]]|\[[^\[\]]*\])*)\]\([^)]*\)", r"\1", text)   # [text](url) -> text
    text = re.sub(r"<[^>]+>", "", text)                                          # inline HTML tags
    text = text.strip().lower()
    text = re.sub(r"[^\w\- ]", "", text)
    return text.replace(" ", "-")


def anchors(text: str) -> set[str]:
    """Every anchor a page defines: its headings' slugs (de-duplicated as GitHub does) and
    its explicit HTML anchors."""
    seen: dict[str, int] = {}
    found = set(_HTML_ANCHOR.findall(text))
    for line in _prose_lines(text):
        m = _HEADING.match(line)
        if not m:
            continue
        base = slug(m.group(2))
        n = seen.get(base, 0)
        seen[base] = n + 1
        found.add(base if n == 0 else f"{base}-{n}")
    return found


def links(text: str) -> list[str]:
    """The link targets of a page's prose: inline links and images, and reference definitions."""
    prose = "\n".join(_prose_lines(text))
    prose = _CODE_SPAN.sub(lambda m: " " * len(m.group(0)), prose)
    return [m.group(2) for m in _LINK.finditer(prose)] + _REF_DEF.findall(prose)


def broken_links(page: Path) -> list[str]:
    """One line per link of ``page`` that does not resolve: the target and why."""
    problems = []
    cache: dict[Path, set[str]] = {}
    for target in links(page.read_text(encoding="utf-8")):
        if re.match(r"^[a-z][a-z0-9+.-]*:", target, re.I):   # http:, https:, mailto:
            continue
        path_part, _, anchor = target.partition("#")
        dest = (page.parent / path_part).resolve() if path_part else page.resolve()
        if not dest.exists():
            problems.append(f"{page.name}: {target}: no file {path_part}")
            continue
        if not anchor:
            continue
        if dest.is_dir() or dest.suffix.lower() != ".md":
            problems.append(f"{page.name}: {target}: an anchor into a file that is not Markdown")
            continue
        if dest not in cache:
            cache[dest] = anchors(dest.read_text(encoding="utf-8"))
        if anchor not in cache[dest]:
            problems.append(f"{page.name}: {target}: no heading with the anchor #{anchor} in {dest.name}")
    return problems


def _pages() -> list[Path]:
    return [ROOT / "README.md", ROOT / "orchestrator" / "README.md"] + sorted((ROOT / "docs").glob("*.md"))


def test_every_relative_link_and_anchor_of_the_readme_and_the_docs_resolves():
    pages = _pages()
    assert len(pages) >= 10
    assert sum(len(links(p.read_text(encoding="utf-8"))) for p in pages) >= 50
    problems = [line for page in pages for line in broken_links(page)]
    assert problems == []


def test_the_check_finds_each_kind_of_broken_link_in_a_synthetic_page(tmp_path):
    (tmp_path / "other.md").write_text("# Other page\n\n## Use in Simulink / OpenModelica\n\n"
                                       "## Sweeps: `quadfmu sweep`\n", encoding="utf-8")
    (tmp_path / "figure.png").write_bytes(b"")
    page = tmp_path / "page.md"
    page.write_text("\n".join([
        "# Title",
        "## Notes", "## Notes", "## Notes",     # anchors notes, notes-1, notes-2
        "```sh", "# not a heading", "[not](a-link.md)", "```",
        "Good: [a](other.md), [b](other.md#use-in-simulink--openmodelica),",
        "[c](other.md#sweeps-quadfmu-sweep), [d](#notes-2), ![e](figure.png), [f](https://x.org/y),",
        "[g spanning",
        "two lines](#title), `[h](in-a-code-span.md)`.",
        "Broken: [1](missing.md), [2](other.md#sweeps), [3](#notes-3), [4](figure.png#top),",
        "and [5](#not-a-heading), a heading only inside the code block.",
        "[ref]: gone/away.md",
    ]) + "\n", encoding="utf-8")
    problems = broken_links(page)
    assert [p.split(": ")[1] for p in problems] == [
        "missing.md", "other.md#sweeps", "#notes-3", "figure.png#top",
        "#not-a-heading", "gone/away.md"]


def test_a_page_moved_without_its_links_fails_the_check(tmp_path):
    """The real README, copied one folder down, no longer finds its docs/ pages."""
    sub = tmp_path / "moved"
    sub.mkdir()
    (sub / "README.md").write_text((ROOT / "README.md").read_text(encoding="utf-8"), encoding="utf-8")
    problems = broken_links(sub / "README.md")
    assert any("docs/scenarios.md" in p for p in problems)


def test_quadfmu_sim_to_real_rewrites_only_the_generated_block_of_its_page(tmp_path):
    """docs/sim-to-real.md is prose around a table that `quadfmu sim-to-real` regenerates: the
    command replaces what lies between its markers and keeps every other byte of the page."""
    from quadfmu.report import sim_to_real as s2r

    page = (ROOT / "docs" / "sim-to-real.md").read_text(encoding="utf-8")
    assert page.count(s2r.BEGIN) == 1 and page.count(s2r.END) == 1
    rows = [{"label": "ideal chain", "status": "completed", "rmse": [0.25, 0.5, 0.125], "peak": 1.0,
             "message": ""},
            {"label": "broken one", "status": "diverged", "rmse": [0, 0, 0], "peak": 0,
             "message": "a | b"}]
    out = tmp_path / "docs" / "sim-to-real.md"
    figs = [tmp_path / "docs" / "figures" / "f.png"]
    new = s2r._document(rows, "ardrone-experiment", out, figs, page)
    before, after = page.split(s2r.BEGIN)[0], page.split(s2r.END)[1]
    assert new.startswith(before + s2r.BEGIN) and new.endswith(s2r.END + after)
    block = new[len(before):len(new) - len(after)]
    assert "| ideal chain | 0.2500 | 0.5000 | 0.1250 | 1.0000 | none | completed |" in block
    assert "| broken one | — | — | — | — | none | diverged: a \\| b |" in block
    assert "![f](figures/f.png)" in block
    # a page without the markers (a new --out file) gets a page of its own, with the markers
    alone = s2r._document(rows, "ardrone-experiment", out, figs, "# something else\n")
    assert alone.startswith("# Sim-to-real") and s2r.BEGIN in alone and "something else" not in alone
