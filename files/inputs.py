"""The one reader of every file seca takes from outside: hardware files, scenario and sweep files, ``plan.json``,
``drive.toml``, logs, a plan's voltages, a gains file.

Each is read by the same rules, and each broken rule is one refusal naming the rule (the caller's error names the
file, ``refuse(rule, detail)``):

- a **regular file** only, opened without blocking and checked on the opened descriptor (a FIFO or a device never
  hangs the open, ``/dev/zero`` is not read; no race between a check and the open); a symlink is followed unless
  the caller says otherwise (a log folder's files and ``plan.json`` are the rig's own: no symlinks);
- at most a stated **size** (at most ``limit + 1`` bytes are read, whatever the file holds);
- **UTF-8** text for the text formats;
- a **TOML or JSON document** whose arrays and tables are nested at most :data:`MAX_NESTING` deep (the parsers
  recurse: a 30000-deep array fits in 64 KiB and was a 3000-line RecursionError traceback) and whose integers fit
  64 bits.
"""

from __future__ import annotations

import json
import os
import stat
import tomllib
from collections.abc import Callable
from pathlib import Path
from typing import Any

#: the deepest nesting of arrays and tables a document may have (seca's own files are at most 4 deep: a sweep's
#: inline scenario's table of lists)
MAX_NESTING = 32

#: (rule, detail) -> the caller's error, naming its file and field (an InputError of the caller's kind)
Refuse = Callable[[str, str], Exception]


class NotRegularFileError(OSError):
    """The path names a FIFO, a device, a socket or a folder (read without blocking, then refused)."""


def read_regular_file(path: str | Path, limit: int, follow_symlinks: bool = True) -> bytes:
    """At most ``limit + 1`` bytes of the regular file ``path``. Opened without blocking (a FIFO or a device
    never hangs the open) and checked on the opened descriptor (no race between a check and the open);
    :class:`NotRegularFileError` for anything but a regular file (a symlink too, unless ``follow_symlinks``)."""
    flags = os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_NOCTTY", 0)
    if not follow_symlinks:
        flags |= os.O_NOFOLLOW
    try:
        descriptor = os.open(path, flags)
    except OSError as exc:
        if not follow_symlinks and os.path.islink(path):
            raise NotRegularFileError("a symlink, not a regular file") from None
        raise exc
    try:
        regular = stat.S_ISREG(os.fstat(descriptor).st_mode)
    except OSError:
        os.close(descriptor)
        raise
    if not regular:
        os.close(descriptor)
        raise NotRegularFileError("not a regular file (a FIFO, a device or a folder)")
    with os.fdopen(descriptor, "rb") as stream:
        return stream.read(limit + 1)


def read_input(path: str | Path, limit: int, refuse: Refuse, what: str = "the file",
               follow_symlinks: bool = True) -> bytes:
    """The bytes of the input file ``path`` (at most ``limit``), by the rules of this module; ``what`` names it in
    the details ("the hardware file")."""
    try:
        data = read_regular_file(path, limit, follow_symlinks)
    except FileNotFoundError:
        raise refuse("exists", f"{what} not found") from None
    except NotRegularFileError as exc:
        raise refuse("a regular file", f"{what} is {exc}") from None
    except OSError as exc:
        raise refuse("readable", f"cannot read {what} ({exc.strerror or exc})") from None
    if len(data) > limit:
        raise refuse("size", f"{what} has at most {limit} bytes")
    return data


def input_text(data: bytes, refuse: Refuse, what: str = "the file") -> str:
    """``data`` as UTF-8 text, refused naming the first byte that is not."""
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise refuse("UTF-8", f"{what} is not UTF-8 text (byte {exc.start})") from None


def check_nesting(document: Any, refuse: Refuse, integers: bool = False) -> Any:
    """``document`` if its arrays and tables (lists and dicts) nest at most :data:`MAX_NESTING` deep and, with
    ``integers``, its integers fit 64 bits (TOML's own limit; a 400-digit integer was an OverflowError where a
    rule turned it into a float); walked without recursion."""
    stack = [(document, 0)]
    while stack:
        value, depth = stack.pop()
        if integers and isinstance(value, int) and not isinstance(value, bool) and not -(2**63) <= value < 2**63:
            raise refuse("a 64-bit integer", f"an integer of {value.bit_length()} bits")
        if isinstance(value, dict | list):
            if depth >= MAX_NESTING:
                raise refuse("nesting", f"arrays and tables nested more than {MAX_NESTING} deep")
            stack.extend((item, depth + 1) for item in (value.values() if isinstance(value, dict) else value))
    return document


def parse_toml(text: str, refuse: Refuse) -> dict[str, Any]:
    """A TOML document (the parser's message on a syntax error, cut to 200 characters), nesting checked."""
    try:
        document = tomllib.loads(text)
    except RecursionError:
        raise refuse("TOML syntax", f"arrays or tables nested too deeply (at most {MAX_NESTING})") from None
    except ValueError as exc:  # a TOMLDecodeError, or an integer of more than 4300 digits
        raise refuse("TOML syntax", str(exc)[:200]) from None
    return check_nesting(document, refuse, integers=True)


def parse_json(text: str, refuse: Refuse) -> Any:
    """A JSON document, nesting checked."""
    try:
        document = json.loads(text)
    except RecursionError:
        raise refuse("JSON", f"arrays or objects nested too deeply (at most {MAX_NESTING})") from None
    except ValueError as exc:
        raise refuse("JSON", f"not a JSON document ({str(exc)[:120]})") from None
    return check_nesting(document, refuse, integers=True)


def read_toml(path: str | Path, limit: int, refuse: Refuse, what: str = "the file",
              follow_symlinks: bool = True) -> dict[str, Any]:
    """The TOML document of the input file ``path``: :func:`read_input`, :func:`input_text`, :func:`parse_toml`."""
    return parse_toml(input_text(read_input(path, limit, refuse, what, follow_symlinks), refuse, what), refuse)


def read_json(path: str | Path, limit: int, refuse: Refuse, what: str = "the file",
              follow_symlinks: bool = True) -> Any:
    """The JSON document of the input file ``path``: :func:`read_input`, :func:`input_text`, :func:`parse_json`."""
    return parse_json(input_text(read_input(path, limit, refuse, what, follow_symlinks), refuse, what), refuse)
