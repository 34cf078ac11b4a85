"""docs/design.md shows the tree with one line per module: every module of every layer is listed, with a
description, and every listed path exists (issue 20)."""

from __future__ import annotations

import re
import tomllib
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
DESIGN = REPO / "docs" / "design.md"
#: a tree line: the path of a module (or a folder ending in /), two or more spaces, its description
LINE = re.compile(r"^(?P<path>[\w./-]+?)\s{2,}(?P<text>\S.*)$")


def listed() -> dict[str, str]:
    """Path -> description of the lines of the fenced block under the heading "## The tree"."""
    text = DESIGN.read_text(encoding="utf-8")
    section = text.split("## The tree", 1)[1]
    block = section.split("```", 2)[1]
    rows = {}
    for line in block.splitlines():
        if (match := LINE.match(line.strip())) is not None:
            rows[match["path"]] = match["text"]
    return rows


def modules() -> set[str]:
    """Every module of every layer (package-dir of pyproject.toml), as a repository path; __init__.py left out."""
    table = tomllib.loads((REPO / "pyproject.toml").read_text(encoding="utf-8"))["tool"]["setuptools"]
    found = set()
    for folder in table["package-dir"].values():
        for path in (REPO / folder).rglob("*.py"):
            if path.name != "__init__.py" and "__pycache__" not in path.parts:
                found.add(path.relative_to(REPO).as_posix())
    return found


def test_every_module_has_its_line() -> None:
    assert sorted(modules() - set(listed())) == []


def test_every_listed_path_exists() -> None:
    assert sorted(path for path in listed() if not (REPO / path).exists()) == []


def test_the_listing_is_read() -> None:
    """The check can fail: the block parses into lines with a description each."""
    rows = listed()
    assert "hardware/file.py" in rows and len(rows) >= len(modules())
    assert all(len(text) > 10 for text in rows.values())
