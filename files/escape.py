"""Escaping of outside text (the hardware file's name, failed obligation ids) for every generated language.

The trust boundary (issue 10): a string seca did not write itself never reaches a generated file as it came in.
Each target language has one helper here, registered as a jinja2 filter by :func:`register_filters`:

``c_comment``, ``c_string``, ``cmake`` (comment), ``cmake_string`` (quoted argument), ``make`` (comment),
``make_value`` (variable value), ``py_comment``, ``py_docstring``, ``py_string``, ``html`` (text or quoted
attribute), ``md`` (text), ``md_cell`` (table cell). The HTML report's templates (``*.html.jinja``) are also
autoescaped by jinja2, so everything else in them is escaped too. JSON (manifest.json) is written by
:func:`json.dumps`, which escapes it.

Policy: a name is rendered as a double-quoted ASCII literal. ASCII letters, digits, ``_ . - + ,`` and the space
stay as they are; every other character — control characters (newline, carriage return), non-ASCII, and the
characters special to a target (comment terminators ``*/`` and ``-->``, the C trigraph ``??/``, make's ``$(``
and ``#``, CMake's ``${``, ``)`` and ``#[[``, a line-continuing ``\\``, HTML's ``<``, Markdown's ``[``, ``|``
and backtick) — becomes ``\\xNN``, ``\\uNNNN`` or ``\\UNNNNNNNN``. The quote and the backslash are always escaped,
so the literal is unambiguous and decodes to the name (it is a valid Python string literal). :func:`c_string`
is a C99 string literal of the name's UTF-8 bytes instead (octal escapes).
"""

from __future__ import annotations

import string
from collections.abc import Callable

import jinja2
import markupsafe

#: characters that stay as they are in every literal
SAFE = frozenset(string.ascii_letters + string.digits + "_.-+, ")


def _escape_character(character: str) -> str:
    code = ord(character)
    if code < 0x100:
        return f"\\x{code:02x}"
    if code < 0x10000:
        return f"\\u{code:04x}"
    return f"\\U{code:08x}"


def ascii_literal(text: str) -> str:
    """``text`` as a double-quoted ASCII literal: every character outside :data:`SAFE` as ``\\xNN``/``\\uNNNN``.

    The result holds only SAFE characters, the two quotes and backslashes that start an escape; it is a
    valid Python string literal whose value is ``text``.
    """
    body = "".join(ch if ch in SAFE else _escape_character(ch) for ch in str(text))
    return f'"{body}"'


def c_comment(text: str) -> str:
    """For a C ``/* ... */`` or ``//`` comment: no ``*/``, no nested ``/*`` (-Wcomment), no trigraph, no splice."""
    return ascii_literal(text)


def c_string(text: str) -> str:
    """A C99 string literal holding the UTF-8 bytes of ``text``.

    Only SAFE characters stay; every other byte is a three-digit octal escape (``\\NNN`` takes at most three
    digits, unlike the greedy ``\\x``), so ``?`` never forms a trigraph and ``"``/``\\`` never end the literal.
    """
    body = "".join(chr(b) if chr(b) in SAFE else f"\\{b:03o}" for b in str(text).encode("utf-8"))
    return f'"{body}"'


def cmake(text: str) -> str:
    """For a CMake ``#`` line comment: a newline would end it and start a command (``execute_process``)."""
    return ascii_literal(text)


def cmake_string(text: str) -> str:
    """A CMake quoted argument whose value is the ASCII literal (quotes included): no ``${``/``$ENV{``/``@``
    reference, no ``;`` list separator, no newline survive (all are outside SAFE); the literal's backslashes
    and quotes are escaped for CMake (``\\\\``, ``\\"``), since ``\\x`` is an invalid CMake escape sequence."""
    return '"' + ascii_literal(text).replace("\\", "\\\\").replace('"', '\\"') + '"'


def make(text: str) -> str:
    """For a make ``#`` comment: a newline would end it and ``$(shell ...)`` on the next line would run, and a
    trailing ``\\`` would continue the comment onto the next line."""
    return ascii_literal(text)


def make_value(text: str) -> str:
    """A make variable value (``VAR := value``) that expands to the ASCII literal: no ``$`` reference, no ``#``
    comment, no ``\\`` continuation, no newline (all outside SAFE, so the literal needs no ``$$``)."""
    return ascii_literal(text)


def py_comment(text: str) -> str:
    """For a Python ``#`` comment: no newline, carriage return, form feed; no ``coding:`` cookie (``:`` escaped)."""
    return ascii_literal(text)


def py_docstring(text: str) -> str:
    """For a Python (non-raw) docstring: no ``\"\"\"`` terminator; the backslashes are doubled so the docstring's
    value shows the literal instead of decoding it."""
    return ascii_literal(text).replace("\\", "\\\\")


def py_string(text: str) -> str:
    """A Python string literal whose value is ``text`` (the ASCII literal is valid Python)."""
    return ascii_literal(text)


def html(text: str) -> markupsafe.Markup:
    """HTML text or a quoted attribute value: the ASCII literal, with ``<>&\"'`` as entities (markupsafe)."""
    return markupsafe.escape(ascii_literal(text))


def md(text: str) -> str:
    """Markdown text: the ASCII literal in a code span, where nothing is markup (no raw HTML, link, emphasis);
    the backtick that would end the span is outside SAFE."""
    return f"`{ascii_literal(text)}`"


def md_cell(text: str) -> str:
    """A Markdown table cell: as :func:`md`; a ``|``, which splits a cell even inside a code span, is escaped."""
    return md(text)


FILTERS: dict[str, Callable[[str], str]] = {
    "c_comment": c_comment,
    "c_string": c_string,
    "cmake": cmake,
    "cmake_string": cmake_string,
    "make": make,
    "make_value": make_value,
    "py_comment": py_comment,
    "py_docstring": py_docstring,
    "py_string": py_string,
    "html": html,
    "md": md,
    "md_cell": md_cell,
}


def escape_for(text: str, language: str) -> str:
    """``text`` through the helper named ``language`` (a key of :data:`FILTERS`); an unknown name raises, so a
    template that names no language cannot render (the banner is included with ``language=...``)."""
    return FILTERS[language](text)


def register_filters(environment: jinja2.Environment) -> jinja2.Environment:
    """Register every helper as a jinja2 filter (``{{ name | cmake }}``, ``{{ name | escape_for(language) }}``)."""
    environment.filters.update(FILTERS)
    environment.filters["escape_for"] = escape_for
    return environment

