"""The console script ``seca``: Ctrl-C is one line and exit status 130 from the moment seca's code runs.

The script pip writes imports this module, which imports nothing of seca at its top: the command line
(:mod:`seca.cli.main` and the layers it names, about a tenth of a second) is imported inside :func:`main`, under
the handler, so an interrupt while Python loads seca is the same one line as one during a command (before, a
traceback of up to 74 lines and exit status -2). What comes before this module runs is Python's own start-up.
"""

from __future__ import annotations

import importlib
import signal
import sys

#: the exit status of a command stopped by Ctrl-C (the shell's 128 + SIGINT)
INTERRUPTED = 130


def main() -> int:
    """Import the command line and run it; Ctrl-C at any point of either is one line and :data:`INTERRUPTED`,
    also when a library caught the interrupt and went on (:func:`seca.errors.record_interrupt`)."""
    try:
        errors = importlib.import_module("seca.errors")  # no dependencies: a few milliseconds
        if signal.getsignal(signal.SIGINT) is signal.default_int_handler:  # not when started with SIGINT ignored
            signal.signal(signal.SIGINT, errors.record_interrupt)
            sys.unraisablehook = errors.quiet_unraisable_interrupt
        # deferred, the second of the two (docs/design.md): the command line imports the layers at its top
        command_line = importlib.import_module("seca.cli.main")
        status = int(command_line.main())
        if status != INTERRUPTED:  # a Ctrl-C the command did not see as one (it said so already otherwise)
            errors.raise_if_interrupted()
        return status
    except KeyboardInterrupt:
        print("seca: interrupted", file=sys.stderr)
        return INTERRUPTED


if __name__ == "__main__":
    sys.exit(main())
