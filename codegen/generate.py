"""`seca generate`: hardware file -> validated hardware -> context -> rendered files -> atomic write."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from seca.hardware import Hardware, load_hardware
from seca.validation import ValidationReport, validate

from .context import build_context
from .output import check_output_folder, write_folder
from .render import render_files


@dataclass(frozen=True)
class Generation:
    hardware: Hardware
    report: ValidationReport
    files: dict[str, bytes]


def generate_files(hardware_path: str | Path, precision: str = "double") -> Generation:
    """Load, validate (raising :class:`~seca.hardware.HardwareError` on a broken rule) and render; write nothing."""
    hardware = load_hardware(hardware_path)
    report = validate(hardware)
    report.raise_for_failures()
    context = build_context(hardware, report, precision)
    return Generation(hardware=hardware, report=report, files=render_files(context))


def generate(hardware_path: str | Path, out_dir: str | Path, precision: str = "double") -> Generation:
    """Generate into ``out_dir``; on any refusal the folder is left exactly as it was."""
    check_output_folder(Path(out_dir))
    generation = generate_files(hardware_path, precision)
    write_folder(Path(out_dir), generation.files)
    return generation
