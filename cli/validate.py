"""`seca validate`: the rules of a hardware file."""

from __future__ import annotations

import argparse

from seca.audit.rules import validate
from seca.derivation.defaults import load_hardware
from seca.files.terminal import show

from .checks import print_checks


def run(args: argparse.Namespace) -> int:
    report = validate(load_hardware(args.hardware), args.precision)
    print(f"seca validate: {show(args.hardware)}")
    print_checks(report)
    report.raise_for_failures()
    return 0
