"""`seca`: the command line, the only place that composes the layers below (docs/design.md).

Parsing the options (:mod:`.parser`) imports none of them; the module of the chosen command is imported when it
runs, so ``seca --help`` and ``seca --version`` do not pay for SymPy, CasADi or Dask (bench/bench_startup.py).
Every refusal of input is one line naming the field and the rule, exit status 2; Ctrl-C is one line, status 130.
"""

from __future__ import annotations

import argparse
import importlib
import sys
from collections.abc import Callable, Sequence

from seca.errors import AuditFailedError, InputError, raise_if_interrupted
from seca.files.output import OutputError
from seca.files.terminal import show
from seca.hardware.fields import implausible_allowed

from .parser import build_parser

#: command -> the module whose ``run(args)`` carries it out
COMMANDS = {"generate": "seca.cli.generate", "validate": "seca.cli.validate", "audit": "seca.cli.audit",
            "simulate": "seca.cli.simulate", "sweep": "seca.cli.sweep", "identify": "seca.cli.identify"}


def command_runner(command: str) -> Callable[[argparse.Namespace], int]:
    """The ``run`` of a command. Deferred import, the one per command: the command modules import SymPy,
    CasADi or Dask at their top, which ``seca --help`` must not wait for (bench/bench_startup.py)."""
    return importlib.import_module(COMMANDS[command]).run


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        with implausible_allowed(args.allow_implausible):
            return command_runner(args.command)(args)
    except (InputError, OutputError, AuditFailedError) as exc:
        raise_if_interrupted()  # a Ctrl-C a library turned into its error (a failed obligation)
        message = show(" ".join(str(exc).split()))  # one printable line, whatever the input held
        print(f"seca {args.command}: error: {message}", file=sys.stderr)
        return 2
    except OSError as exc:  # a file seca writes or reads outside the checked paths: one line, never a traceback
        where = show(exc.filename) if exc.filename else "output"
        print(f"seca {args.command}: error: {where}: {exc.strerror or exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:  # Ctrl-C: one line and the shell's status for SIGINT; outputs are written atomically
        print(f"seca {args.command}: interrupted", file=sys.stderr)
        return 130
    except SystemError as exc:  # Ctrl-C inside CasADi's C code surfaces as a SystemError caused by the interrupt
        if not isinstance(exc.__cause__ or exc.__context__, KeyboardInterrupt):
            raise
        print(f"seca {args.command}: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
