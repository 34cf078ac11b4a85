"""Reading a file from outside: a regular file only, opened without blocking, at most a stated size."""

from __future__ import annotations

import os
import stat
from pathlib import Path


class NotRegularFileError(OSError):
    """The path names a FIFO, a device, a socket or a folder (read without blocking, then refused)."""


def read_regular_file(path: str | Path, limit: int) -> bytes:
    """At most ``limit + 1`` bytes of the regular file ``path``. Opened without blocking (a FIFO or a device
    never hangs the open) and checked on the opened descriptor (no race between a check and the open);
    :class:`NotRegularFileError` for anything but a regular file."""
    flags = os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_NOCTTY", 0)
    with os.fdopen(os.open(path, flags), "rb") as stream:
        if not stat.S_ISREG(os.fstat(stream.fileno()).st_mode):
            raise NotRegularFileError("not a regular file (a FIFO, a device or a folder)")
        return stream.read(limit + 1)
