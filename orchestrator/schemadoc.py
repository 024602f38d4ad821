"""The page of the scenario file format (docs/scenario-format.md), made from the docstring of
:mod:`quadfmu.orchestrator.schema`, the one description of the format:

    python -m quadfmu.orchestrator.schemadoc > docs/scenario-format.md

``tests/test_docs.py`` keeps the page equal to :func:`markdown`. In the docstring a line
underlined with dashes is a heading, an indented block after a paragraph that ends with
``::`` is code (TOML where it has ``key = value`` lines), and ````name```` is a code span.
"""
from __future__ import annotations

import re
import sys

from . import schema

COMMAND = "python -m quadfmu.orchestrator.schemadoc > docs/scenario-format.md"


def markdown() -> str:
    """docs/scenario-format.md: the schema module's docstring as Markdown."""
    paragraphs = schema.__doc__.strip("\n").split("\n\n")
    title = paragraphs[0].split(":")[0]
    blocks: list[str] = [f"# {title}",
                         f"Generated from the docstring of `quadfmu.orchestrator.schema` by `{COMMAND}` "
                         "(a test keeps this page current, and checks the example of every key "
                         "against the reader)."]
    code: list[str] | None = None           # the code block being read (blank lines inside)
    for para in paragraphs[2:]:
        lines = para.split("\n")
        if all(line.startswith("    ") for line in lines) and code is not None:
            code += ([""] if code else []) + [line[4:] for line in lines]
            continue
        if code is not None:
            text = "\n".join(code)
            blocks.append(f"```{'toml' if ' = ' in text else 'text'}\n{text}\n```")
            code = None
        if len(lines) >= 2 and set(lines[1]) == {"-"} and len(lines[1]) == len(lines[0]):
            blocks.append(f"## {_code_spans(lines[0])}")
            lines = lines[2:]
        if not lines:
            continue
        text = " ".join(line.strip() for line in lines)
        if text.endswith("::"):
            text, code = text[:-1], []
        blocks.append(_code_spans(text))
    if code is not None:
        text = "\n".join(code)
        blocks.append(f"```{'toml' if ' = ' in text else 'text'}\n{text}\n```")
    return "\n\n".join(blocks) + "\n"


def _code_spans(text: str) -> str:
    text = re.sub(r":[a-z]+:`~?([^`]+)`", r"`\1`", text)
    return re.sub(r"``([^`]+)``", r"`\1`", text)


if __name__ == "__main__":
    sys.stdout.write(markdown())
