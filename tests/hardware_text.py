"""The reference hardware file as text, and edits of one of its lines (shared by the hardware tests)."""

from __future__ import annotations

import re
import tomllib

from seca.files import paths

REFERENCE_TEXT = paths.REFERENCE_HARDWARE.read_text(encoding="utf-8")


REFERENCE = tomllib.loads(REFERENCE_TEXT)
SECTION_HEADER = re.compile(r"^\s*\[([^\]]+)\]")


def key_line_index(lines: list[str], section: str, key: str) -> int:
    """The index of the single ``key = ...`` line inside ``[section]``."""
    current = None
    found = []
    key_line = re.compile(rf"^\s*{re.escape(key)}\s*=")
    for index, line in enumerate(lines):
        header = SECTION_HEADER.match(line)
        if header:
            current = header.group(1).strip()
        elif current == section and key_line.match(line):
            found.append(index)
    assert len(found) == 1, f"expected one {key!r} line in [{section}], found {len(found)}"
    return found[0]


def set_value(text: str, section: str, key: str, toml_value: str) -> str:
    """Rewrite the ``key = value`` line of ``[section]`` to ``key = toml_value`` (``toml_value`` is TOML text)."""
    lines = text.splitlines(keepends=True)
    lines[key_line_index(lines, section, key)] = f"{key} = {toml_value}\n"
    return "".join(lines)


def remove_key(text: str, section: str, key: str) -> str:
    lines = text.splitlines(keepends=True)
    del lines[key_line_index(lines, section, key)]
    return "".join(lines)


def add_line(text: str, section: str, line: str) -> str:
    """Insert ``line`` right after the ``[section]`` header."""
    lines = text.splitlines(keepends=True)
    (header_index,) = [i for i, existing in enumerate(lines)
                       if (m := SECTION_HEADER.match(existing)) and m.group(1).strip() == section]
    lines.insert(header_index + 1, line + "\n")
    return "".join(lines)
