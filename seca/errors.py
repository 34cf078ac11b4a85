"""One error per cause of refused input, each naming the field and the rule it broke (exit status 2).

:class:`InputError` is what every command turns into one line ``field: detail (rule: rule)``; its kinds say which
input broke the rule: the hardware file, a scenario file, a sweep file, a command-line option, or a plan folder,
a log folder or a rig input of ``seca identify``.
:class:`AuditFailedError` refuses a hardware file that fails a proof obligation in ``seca generate``.
"""

from __future__ import annotations

import sys
from typing import Any


class InputError(ValueError):
    """Input broke a rule; ``key`` names the offending field (``section.key``, ``--option``) and ``rule`` the rule."""

    def __init__(self, key: str, rule: str, detail: str) -> None:
        self.key = key
        self.rule = rule
        self.detail = detail
        super().__init__(f"{key}: {detail} (rule: {rule})")


class HardwareError(InputError):
    """A hardware file broke a rule (docs/hardware.md)."""


class ScenarioError(InputError):
    """A scenario file of ``seca simulate`` broke a rule (docs/simulate.md)."""


class SweepError(InputError):
    """A sweep file of ``seca sweep`` broke a rule (docs/sweep.md)."""


class OptionError(InputError):
    """A command-line option broke a rule."""


class IdentificationError(InputError):
    """A plan folder, a log folder or a rig input of ``seca identify`` broke a rule (docs/identify.md): ``key``
    names the file (and column), ``rule`` the rule."""


class AuditFailedError(RuntimeError):
    """A hardware-dependent obligation failed during `seca generate`; ``failures`` holds the (obligation,
    verdict) pairs of :mod:`seca.audit` that failed, the first named in the message."""

    def __init__(self, failures: list[tuple[Any, Any]]) -> None:
        self.failures = failures
        first, verdict = failures[0]
        more = f" (and {len(failures) - 1} more)" if len(failures) > 1 else ""
        super().__init__(f"obligation {first.id} {first.equations} failed: {verdict.detail}{more}; "
                         "run `seca audit` for the report, or `seca generate --unaudited` to generate anyway")


# --- Ctrl-C ------------------------------------------------------------------------------------------------------

_interrupt_seen = False


def record_interrupt(signum: int, frame: object) -> None:
    """SIGINT handler of the console script (:mod:`seca.cli.entry`): Python's own (raise KeyboardInterrupt), which
    also remembers the interrupt. A library may catch the KeyboardInterrupt and report its own error instead
    (CasADi's SUNDIALS integrators print "rhs failed: KeyboardInterrupt" and raise a RuntimeError, which an audit
    obligation then took for a failed check, exit status 1), or swallow it (an engagement run that finished with
    status 0 after a Ctrl-C); the commands ask :func:`interrupt_seen` after such an error and at their end."""
    global _interrupt_seen
    _interrupt_seen = True
    raise KeyboardInterrupt


def quiet_unraisable_interrupt(unraisable: Any) -> None:
    """``sys.unraisablehook`` of the console script: a Ctrl-C that arrived inside a callback Python cannot raise
    from (a weakref callback of the import system, a ``__del__``) is not printed as "Exception ignored" with its
    traceback; :func:`record_interrupt` has remembered it and the command ends with its one line. Anything else
    goes to Python's own hook."""
    if isinstance(unraisable.exc_value, KeyboardInterrupt):
        return
    sys.__unraisablehook__(unraisable)


def interrupt_seen() -> bool:
    """Whether a Ctrl-C reached this process since :func:`record_interrupt` was installed."""
    return _interrupt_seen


def raise_if_interrupted() -> None:
    """Raise KeyboardInterrupt if a Ctrl-C reached this process (call it where a broad ``except`` caught an error
    that may have been the interrupt in a library's clothes)."""
    if _interrupt_seen:
        raise KeyboardInterrupt
