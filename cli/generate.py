"""`seca generate`: the pipeline on a hardware file, and what it wrote."""

from __future__ import annotations

import argparse

from seca.files.terminal import show
from seca.pipeline.generate import generate

from .checks import print_checks


def run(args: argparse.Namespace) -> int:
    generation = generate(args.hardware, args.out, args.precision, unaudited=args.unaudited, force=args.force)
    print(f"seca generate: {show(args.hardware.name)} -> {show(args.out)} ({args.precision})")
    print_checks(generation.report)
    for path in sorted(generation.files):
        print(f"  wrote {show(args.out / path)}")
    return 0
