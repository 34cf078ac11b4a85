"""A single file seca writes beside the user's files (a report, an identified hardware file): it replaces an
existing file only when that file is provably seca's own.

The proof is the file's first line, a banner in the file's comment syntax that holds the sha256 of every byte below
it (:func:`with_banner`): ``# seca <what>; sha256 of the lines below: <hex>`` in TOML,
``<!-- seca <what>; sha256 of the lines below: <hex> -->`` in Markdown and HTML. A file is seca's
(:func:`seca_wrote`) when it is a regular file with that banner and the sha256 matches: a user's file, or one a
user edited after seca wrote it, is not, and is refused unless the user says ``--force``
(:func:`check_own_file`). Nothing is read beyond :data:`MAX_OWN_BYTES`.
"""

from __future__ import annotations

import hashlib
import os
import re
import stat
from collections.abc import Callable
from pathlib import Path

from seca.files.inputs import NotRegularFileError, read_regular_file

#: the largest file whose banner is checked (a report is under 1 MiB; a larger file is not seca's)
MAX_OWN_BYTES = 8 << 20
SHA256_TEXT = "; sha256 of the lines below: "
#: file suffix -> (the banner's opening, its closing): the comment syntax of the file's language
COMMENTS = {".toml": ("# ", ""), ".md": ("<!-- ", " -->"), ".markdown": ("<!-- ", " -->"),
            ".html": ("<!-- ", " -->"), ".htm": ("<!-- ", " -->")}
_BANNER = re.compile(rb"(# |<!-- )seca [ -~]*?" + re.escape(SHA256_TEXT.encode()) + rb"([0-9a-f]{64})( -->)?")


def comment_of(path: Path) -> tuple[str, str]:
    """The banner's comment syntax for ``path`` (by its suffix; Markdown's for an unknown one)."""
    return COMMENTS.get(Path(path).suffix.lower(), COMMENTS[".md"])


def with_banner(body: str, what: str, path: Path) -> str:
    """``body`` under the banner line naming ``what`` (printable ASCII) and holding the sha256 of ``body``."""
    if not (what.isascii() and what.isprintable()):
        raise ValueError(f"the banner's text is printable ASCII, got {what!r}")
    opening, closing = comment_of(path)
    digest = hashlib.sha256(body.encode("utf-8")).hexdigest()
    return f"{opening}seca {what}{SHA256_TEXT}{digest}{closing}\n{body}"


def seca_wrote(path: Path, what: str | None = None) -> bool:
    """True if ``path`` is a regular file (not a symlink) whose first line is a seca banner holding the sha256 of
    the rest, unmodified; with ``what``, a banner naming that kind of file (an audit report never replaces an
    identified hardware file)."""
    try:
        data = read_regular_file(path, MAX_OWN_BYTES, follow_symlinks=False)
    except (OSError, NotRegularFileError):
        return False
    if len(data) > MAX_OWN_BYTES:
        return False
    first, _, body = data.partition(b"\n")
    match = _BANNER.fullmatch(first)
    if match is None or (match.group(1) == b"<!-- ") != (match.group(3) is not None):
        return False
    if what is not None and not first.startswith(match.group(1) + f"seca {what}{SHA256_TEXT}".encode("ascii")):
        return False
    return match.group(2) == hashlib.sha256(body).hexdigest().encode("ascii")


def check_own_file(path: Path, force: bool, refuse: Callable[[str, str], Exception], what: str | None = None) -> None:
    """Refuse (``refuse(rule, detail)``) before anything is computed, and again just before writing: ``path`` a
    folder, a symlink or another non-regular file (always), or an existing file seca did not write as ``what``
    (unless ``force``)."""
    if not os.path.lexists(path):
        return
    if not stat.S_ISREG(os.lstat(path).st_mode):
        raise refuse("a new file or a regular file seca wrote", "it is a folder, a symlink or not a regular file")
    if not force and not seca_wrote(path, what):
        kind = f"seca's {what} banner" if what else "seca's banner"
        raise refuse("a new file or a file seca wrote",
                     f"it exists and its first line is not {kind} with the sha256 of the rest (a user's file, an "
                     "edited one or another command's output); choose a new name, or --force")
