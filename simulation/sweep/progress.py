"""The progress line of `seca sweep` on stderr: units done of the total, units per second, the time left.

One line that rewrites itself (:mod:`tqdm`), on a terminal only and not with ``--quiet`` or ``--json``. The rate
counts the units this run computed, not those of the chunks it resumed, so the time left is that of this run.
"""

from __future__ import annotations

import sys
import time
from typing import Any, TextIO

from tqdm import tqdm

#: the line, in tqdm's format fields and those of :meth:`Progress.format_dict`
LINE = "seca sweep: {n}/{total} units ({units_percent:.0f} %), {units_rate:.1f} units/s, ETA {units_eta}"


def _duration(seconds: float) -> str:
    seconds = round(seconds)
    if seconds < 60:
        return f"{seconds} s"
    minutes, seconds = divmod(seconds, 60)
    if minutes < 60:
        return f"{minutes} min {seconds:02d} s"
    hours, minutes = divmod(minutes, 60)
    return f"{hours} h {minutes:02d} min"


class Progress(tqdm):
    """``units done / total, units per second, ETA`` as a tqdm line: ``done`` units (resumed chunks) at the
    start, :meth:`advance` after each chunk written, :meth:`close` at the end; nothing at all when not
    ``enabled``. ``start`` is when this run began (``time.monotonic``): the rate is over the units since then."""

    def __init__(self, total: int, done: int, enabled: bool, stream: TextIO | None = None) -> None:
        self.start = time.monotonic()
        self.resumed = done
        # every chunk written redraws the line (they come seconds apart): no minimum interval, no skipped updates
        super().__init__(total=total, initial=done, file=stream or sys.stderr, disable=not enabled,
                         bar_format=LINE, mininterval=0.0, miniters=1, leave=True)

    @property
    def format_dict(self) -> dict[str, Any]:
        """tqdm's fields and the sweep's: the percentage done, the rate of this run's units and the time left."""
        fields = super().format_dict
        done, total = fields["n"], fields["total"]
        rate = (done - self.resumed) / max(time.monotonic() - self.start, 1e-9)
        return {**fields, "units_percent": 100.0 * done / max(total, 1), "units_rate": rate,
                "units_eta": "-" if rate <= 0 else _duration((total - done) / rate)}

    def advance(self, units: int) -> None:
        """``units`` more done (a chunk written)."""
        self.update(units)
