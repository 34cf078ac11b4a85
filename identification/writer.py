"""The writer of ``seca identify fit``: where its outputs go, checked before anything is read, and writing them.

The identified hardware file (:mod:`.identified_file`) goes to ``--out``, the report (:mod:`.report`) to its
folder (``--report``, else ``<out's stem>-report`` beside ``--out``). :func:`check_targets` refuses targets that
would replace the draft, a measurement or a file seca did not write; :func:`write_outputs` writes the report
folder by the output-folder rule of :mod:`seca.files.output` and, last, the hardware file, atomically.
"""

from __future__ import annotations

import os
from pathlib import Path

from seca.errors import IdentificationError
from seca.files.output import MARKER, OutputError, check_output_folder, write_file_atomically, write_folder
from seca.files.owned import check_own_file, seca_wrote
from seca.files.terminal import show

from .identified_file import BANNER_WHAT, identified_toml
from .report import report_files
from .result import FitResult


def report_folder_of(out: Path, report_folder: Path | None) -> Path:
    """Where the report goes: ``--report DIR``, else the folder ``<out's stem>-report`` beside ``--out``."""
    return Path(out).parent / f"{Path(out).stem}-report" if report_folder is None else Path(report_folder)


def _inside(path: Path, folder: Path) -> bool:
    path, folder = path.resolve(), folder.resolve()
    return path == folder or folder in path.parents


def check_targets(out: Path, report: Path, draft: Path, logs: Path, force: bool = False) -> None:
    """Refuse (one :class:`IdentificationError`) before anything is read or written: ``--out`` the draft (by path or
    inode), inside the log folder, a folder, a non-regular file, or an existing file seca did not write
    (:func:`seca_wrote`; ``force`` overrides this last rule only); the report folder inside the log folder, holding
    ``--out``, or not new/empty/seca's own (:func:`seca.files.output.check_output_folder`, ``force`` as there)."""

    out, report = Path(out), Path(report)
    if out.resolve() == Path(draft).resolve() or (out.exists() and Path(draft).exists()
                                                  and os.path.samefile(out, draft)):
        raise IdentificationError(f"--out {show(out)}", "not the --hardware draft", "it would replace the draft")
    if _inside(out, Path(logs)):
        raise IdentificationError(f"--out {show(out)}", "outside the --logs folder", "it would replace a measurement")
    if os.path.lexists(out):
        if os.path.islink(out) or not out.is_file():
            raise IdentificationError(f"--out {show(out)}", "a new file or a regular file seca wrote",
                                      "it is a folder, a symlink or not a regular file")
        if not force and not seca_wrote(out, BANNER_WHAT):
            raise IdentificationError(f"--out {show(out)}", "a new file or an identified file seca wrote",
                                      "it exists and its first line is not seca's banner with the sha256 of the rest "
                                      "(a user's or an edited file); choose a new name, or --force")
    if _inside(report, Path(logs)) or _inside(Path(logs), report):
        raise IdentificationError(f"--report {show(report)}", "outside the --logs folder",
                                  "the report would replace or sit among the measurements")
    if _inside(out, report):
        raise IdentificationError(f"--report {show(report)}", "a folder that does not hold --out",
                                  "the report folder is replaced as a whole")
    try:
        check_output_folder(report, force)
    except OutputError as exc:
        raise IdentificationError("--report", "new, empty or seca's own report folder", str(exc)) from None


def _check_out_again(out: Path, force: bool) -> None:
    """``--out`` checked again just before it is written (as :func:`check_targets` did before the fit)."""
    def refuse(rule: str, detail: str) -> IdentificationError:
        return IdentificationError(f"--out {show(out)}", rule, detail)

    check_own_file(out, force, refuse, BANNER_WHAT)


def write_outputs(out: Path, report_folder: Path | None, draft_text: str, result: FitResult,
                  notes: tuple[str, ...] = (), force: bool = False) -> list[Path]:
    """Render everything in memory, then write the report folder (with its manifest, by the output-folder rule of
    :mod:`seca.files.output`) and, last, the hardware file, atomically."""

    toml = identified_toml(draft_text, result, notes).encode("utf-8")
    folder = report_folder_of(out, report_folder)
    files = report_files(result, notes)
    _check_out_again(Path(out), force)  # the fit takes minutes: a file may have appeared or been edited since
    write_folder(folder, files, force)
    _check_out_again(Path(out), force)
    write_file_atomically(out, toml)
    return [*(folder / n for n in files if n != MARKER), out]
