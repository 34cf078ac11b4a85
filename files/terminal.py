"""Text from outside as a terminal line may show it: printable, on one line, cut to a stated length."""

from __future__ import annotations

import re

#: How much of an input a refusal echoes.
ECHO_CHARS = 60


def shown(text: str, limit: int = ECHO_CHARS) -> str:
    """``text`` as a refusal may echo it: printable, on one line, at most ``limit`` characters of the input."""
    return repr(text[:limit]) + (f"... ({len(text)} characters)" if len(text) > limit else "")


def key_text(name: str) -> str:
    """A section or key name from the file as it may appear in a refusal's key (escaped unless a plain name)."""
    return name if re.fullmatch(r"[A-Za-z0-9_-]{1,40}", name) else shown(name, 40)


def show(value: object) -> str:
    """Text from outside (a path, a file name, a message quoting input) as one printable line: every non-printable
    character (newline, escape sequences, bidi controls) written as its Python escape, the rest kept as it is."""
    return "".join(ch if ch.isprintable() else ascii(ch)[1:-1] for ch in str(value))
