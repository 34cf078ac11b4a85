"""The output folder of `seca sweep`: one Parquet file per chunk of units, the manifest that lists every file with
its sha256 and the sweep's identity, and the rules for resuming a folder.

- each finished chunk is one Parquet file ``chunks/chunk-NNNNN.parquet`` (zstd, the identity in its schema
  metadata), written through a hidden temporary name and a rename after being listed as pending in
  ``manifest.json`` (:meth:`SweepFolder.put`): a killed run leaves no half-written file;
- a rerun reuses every chunk the manifest lists with a matching sha256 when the manifest's identity
  (:class:`~seca.simulation.sweep.identity.Identity`) is this sweep's, and refuses a folder of another sweep (chunks
  are never mixed) or one that holds files seca did not write (:func:`open_folder`);
- the table of the whole sweep is read back chunk by chunk, each chunk's recorded identity (the sweep's input
  files, seca version, code digest, chunking, its index and units) checked before its data is read, then its
  units and columns (:func:`read_table`): a chunk of another sweep is refused even with the manifest edited.
"""

from __future__ import annotations

import contextlib
import fcntl
import json
import os
import re
import stat
import tempfile
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, BinaryIO

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from seca.files.output import MARKER, OutputError, read_manifest, write_file_atomically
from seca.files.output import file_sha256 as sha256_file
from seca.files.terminal import show
from seca.simulation.sweep.identity import MAX_CHUNK_SIZE, Chunking, Identity

CHUNK_FOLDER = "chunks"
MANIFEST_KIND = "sweep"
_CHUNK_NAME = re.compile(r"^chunk-(\d{5,})\.parquet$")
_PART_NAME = re.compile(r"^\.[A-Za-z0-9_.\-]+\.part-[A-Za-z0-9_]+$")
_MANIFEST_TEMPORARY = re.compile(rf"^\.{re.escape(MARKER)}\.[A-Za-z0-9_]+$")


#: the report's files (seca.simulation.sweep.report writes them through :meth:`SweepFolder.put`)
REPORT_NAMES = frozenset({"summary.json", "report.md", "report.html", "tornado.png", "tornado.svg", "distributions.png",
                          "distributions.svg"})


Table = dict[str, np.ndarray]


def chunk_name(index: int) -> str:
    """The relative path of chunk ``index`` in the output folder."""
    return f"{CHUNK_FOLDER}/chunk-{index:05d}.parquet"


@dataclass
class SweepFolder:
    """An output folder that is this sweep's: its manifest's identity and the files it lists (sha256).

    ``pending`` lists a file between its temporary copy being complete and its rename into place: after a kill
    there, the file on disk has either its old listed sha256 or the pending one, and both are seca's.
    """

    root: Path
    identity: Identity
    files: dict[str, str] = field(default_factory=dict)
    pending: dict[str, str] = field(default_factory=dict)

    def manifest_bytes(self) -> bytes:
        document = {"generator": "seca", "kind": MANIFEST_KIND, **self.identity.as_json(),
                    "files": dict(sorted(self.files.items())), "pending": dict(sorted(self.pending.items()))}
        return (json.dumps(document, indent=2) + "\n").encode("utf-8")

    def save_manifest(self) -> None:
        write_file_atomically(self.root / MARKER, self.manifest_bytes())

    def done(self) -> set[int]:
        """Indices of the chunks listed (present, sha256 checked when the folder was opened)."""
        return {int(m.group(1)) for name in self.files
                if name.startswith(f"{CHUNK_FOLDER}/") and (m := _CHUNK_NAME.match(name.split("/", 1)[1]))}

    def put(self, relative: str, write: Callable[[BinaryIO], None]) -> None:
        """Write ``relative`` through a hidden temporary sibling (fsynced), list it as pending in the manifest,
        rename it into place, list it as done. One line (:class:`OutputError`) on any failure."""
        target = self.root / relative
        try:
            target.parent.mkdir(exist_ok=True)
            handle, temporary = tempfile.mkstemp(prefix=f".{target.name}.part-", dir=target.parent)
        except OSError as exc:
            raise _refuse(self.root, f"cannot write {relative}: {exc.strerror or exc}") from None
        try:
            with os.fdopen(handle, "wb") as stream:
                write(stream)
                stream.flush()
                os.fsync(stream.fileno())
            os.chmod(temporary, 0o644)
            self.pending[relative] = sha256_file(Path(temporary))
            self.save_manifest()
            os.replace(temporary, target)
            self.files[relative] = self.pending.pop(relative)
            self.save_manifest()
        except OSError as exc:
            raise _refuse(self.root, f"cannot write {relative}: {exc.strerror or exc}") from None
        finally:
            if os.path.exists(temporary):
                os.unlink(temporary)


def _refuse(root: Path, reason: str) -> OutputError:
    return OutputError(f"{show(root)}: {reason}")


def _listing(names: list[str], limit: int = 3) -> str:
    shown = ", ".join(show(n) for n in names[:limit])
    return shown + (f" and {len(names) - limit} more" if len(names) > limit else "")


def _walk(root: Path) -> tuple[list[str], list[str]]:
    """Regular files and other entries (symlinks, devices, ...) under ``root``, relative; folders are implied."""
    files, others = [], []
    for dirpath, dirnames, filenames in os.walk(root):
        for name in [*dirnames, *filenames]:
            path = Path(dirpath) / name
            mode = os.lstat(path).st_mode
            relative = path.relative_to(root).as_posix()
            if stat.S_ISREG(mode):
                files.append(relative)
            elif not stat.S_ISDIR(mode):
                others.append(relative)
    return sorted(files), sorted(others)


def _read_document(root: Path) -> dict[str, Any] | None:
    if read_manifest(root) is None:
        return None
    document = json.loads((root / MARKER).read_bytes())
    pending = document.get("pending", {})
    if document.get("kind") != MANIFEST_KIND or not isinstance(pending, dict) or not all(
            isinstance(k, str) and k in _allowed(k) and isinstance(v, str) for k, v in pending.items()):
        return None
    return document


def _allowed(name: str) -> set[str]:
    """``{name}`` if seca's sweep writes a file of that name, else the empty set."""
    folder, _, base = name.rpartition("/")
    ours = (folder == CHUNK_FOLDER and _CHUNK_NAME.match(base)) or (folder == "" and base in REPORT_NAMES)
    return {name} if ours else set()


def _check_identity(root: Path, document: dict[str, Any], identity: Identity, chunk_size_given: bool) -> Identity:
    """The identity the folder continues with; refuses another sweep's folder (never mixed)."""
    if document.get("inputs") != identity.as_json()["inputs"]:
        theirs = document.get("inputs", {})
        theirs = theirs if isinstance(theirs, dict) else {}
        changed = sorted(k for k in set(theirs) | set(identity.inputs) if theirs.get(k) != identity.inputs.get(k))
        raise _refuse(root, f"holds the chunks of another sweep (the sha256 of {', '.join(map(show, changed))} "
                            "differ from this sweep's); two sweeps are never mixed: choose another --out or remove it")
    if document.get("seca_version") != identity.version:
        raise _refuse(root, f"its chunks were computed by seca {show(document.get('seca_version'))}, this is "
                            f"{identity.version}; choose a new --out or delete the folder")
    if document.get("code_sha256") != identity.code:
        theirs = document.get("code_sha256")
        theirs = show(theirs)[:12] if isinstance(theirs, str) else "unrecorded"
        raise _refuse(root, f"its chunks were computed by other seca code (code sha256 {theirs}, this checkout's is "
                            f"{identity.code[:12]}): its numbers may differ; choose a new --out or delete the folder")
    chunking = document.get("chunking", {})
    if chunking == identity.chunking.as_json():
        return identity
    if not chunk_size_given and isinstance(chunking, dict) and chunking.get("samples") == identity.chunking.samples \
            and isinstance(chunking.get("chunk_size"), int) and not isinstance(chunking["chunk_size"], bool) \
            and 1 <= chunking["chunk_size"] <= MAX_CHUNK_SIZE:
        return Identity(identity.inputs, identity.version, Chunking(identity.chunking.samples,
                                                                    chunking["chunk_size"]), identity.code)
    raise _refuse(root, f"its chunks were cut as {show(chunking)}, this run asks for "
                        f"{identity.chunking.as_json()}; rerun without --chunk-size, or choose another --out")


def _leftover(name: str) -> bool:
    """A temporary file a killed run left (hidden, seca's name patterns): deleted by the next run."""
    folder, _, base = name.rpartition("/")
    if folder not in ("", CHUNK_FOLDER):
        return False
    return bool(_PART_NAME.match(base)) or (folder == "" and bool(_MANIFEST_TEMPORARY.match(base)))


def make_folder(root: Path) -> Path:
    """``root`` as an absolute path, created if missing; refused (one line) when it is a symlink or not a folder."""
    root = Path(root).absolute()
    if os.path.islink(root):
        raise _refuse(root, "is a symlink; give the real folder")
    if os.path.lexists(root) and not root.is_dir():
        raise _refuse(root, "exists and is not a folder")
    if not root.exists():
        try:
            root.mkdir(parents=True)
        except OSError as exc:
            raise _refuse(root, f"cannot create the folder: {exc.strerror or exc}") from None
    return root


def open_folder(root: Path, identity: Identity, chunk_size_given: bool = False) -> SweepFolder:
    """The output folder for this sweep: created if missing, adopted if empty, resumed if it is this sweep's.

    Refused (:class:`OutputError`, one line, nothing changed) when it is a symlink or not a folder, holds files seca
    did not write there (no seca sweep manifest, unlisted files) or changed (a listed file whose sha256 differs),
    or is another sweep's (:func:`_check_identity`). A listed chunk that is missing is computed again.
    """
    root = make_folder(root)
    folder = SweepFolder(root, identity)
    try:
        files, others = _walk(root)
    except OSError as exc:
        raise _refuse(root, f"cannot read it: {exc.strerror or exc}") from None
    if others:
        raise _refuse(root, f"holds entries seca does not write ({_listing(others)}: symlinks or special files); "
                            "choose another --out")
    if not files:
        return folder
    document = _read_document(root)
    if document is None:
        raise _refuse(root, f"is not a seca sweep folder (no seca sweep {MARKER}; it holds {_listing(files)}); "
                            "seca never deletes files it did not write: choose another --out")
    folder.identity = _check_identity(root, document, identity, chunk_size_given)
    listed, pending = document["files"], document.get("pending", {})
    known = set(listed) | set(pending)
    unexpected = [n for n in files if n != MARKER and n not in known and not _leftover(n)]
    if unexpected:
        raise _refuse(root, f"holds files seca did not write there: {_listing(unexpected)}; move them away")
    digests = {n: sha256_file(root / n) for n in files if n in known}
    modified = [n for n, digest in digests.items() if digest not in (listed.get(n), pending.get(n))]
    if modified:
        raise _refuse(root, f"files changed since seca wrote them: {_listing(modified)}; move them away")
    for name in files:
        if _leftover(name):
            os.unlink(root / name)
    folder.files = dict(digests)
    return folder


@contextlib.contextmanager
def locked(root: Path) -> Iterator[None]:
    """An exclusive ``flock`` on the output folder for the whole run, taken before the folder is read or cleaned:
    a second sweep into it is refused and touches nothing."""
    try:
        handle = os.open(root, os.O_RDONLY | os.O_DIRECTORY | os.O_NOFOLLOW)
    except OSError as exc:
        raise _refuse(root, f"cannot open the folder: {exc.strerror or exc}") from None
    try:
        try:
            fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            raise _refuse(root, "another seca sweep is writing into this folder") from None
        yield
    finally:
        os.close(handle)


def write_chunk(folder: SweepFolder, index: int, chunk: tuple[int, int], table: Table) -> None:
    """Chunk ``index`` as Parquet (zstd), its identity in the schema metadata, through :meth:`SweepFolder.put`:
    a killed run leaves no half-written chunk, at worst a hidden temporary the next run deletes."""

    _check_table(table, chunk)
    arrow = pa.table({name: pa.array(values) for name, values in table.items()})
    arrow = arrow.replace_schema_metadata({"seca.sweep": json.dumps(
        {**folder.identity.as_json(), "chunk": index, "units": list(chunk)}, sort_keys=True)})
    folder.put(chunk_name(index), lambda stream: pq.write_table(arrow, stream, compression="zstd"))


def _check_table(table: Table, chunk: tuple[int, int]) -> None:
    if "unit" not in table:
        raise OutputError(f"chunk of units {chunk[0]}..{chunk[1] - 1}: no column `unit`; expected exactly these "
                          "units in order")
    units = np.atleast_1d(np.asarray(table["unit"]))
    if units.shape != (chunk[1] - chunk[0],) or not np.array_equal(units, np.arange(*chunk)):
        raise OutputError(f"chunk of units {chunk[0]}..{chunk[1] - 1}: it holds units "
                          f"{show(units[:3].tolist())[:60]}...; expected exactly these units in order")
    for name, values in table.items():
        if np.asarray(values).shape != units.shape:
            raise OutputError(f"chunk of units {chunk[0]}..{chunk[1] - 1}: column {show(name)} has "
                              f"{np.asarray(values).shape} values for {units.size} units")


def _check_columns(where: str, part: Any, first: Any) -> None:
    """A chunk's columns are numbers or booleans, flat, with the names and types of the first chunk's."""

    for name, kind in zip(part.column_names, part.schema.types, strict=True):
        if not (pa.types.is_integer(kind) or pa.types.is_floating(kind) or pa.types.is_boolean(kind)):
            raise OutputError(f"{where}: not a chunk of this sweep: its columns are numbers and booleans, column "
                              f"{show(name)[:40]} holds {show(kind)[:40]}; delete it and rerun the same command")
    if first is not None and part.schema.remove_metadata() != first.schema.remove_metadata():
        raise OutputError(f"{where}: its columns differ from those of {chunk_name(0)}: one of the two is not this "
                          "sweep's (the columns of a chunk seca computes follow from the sweep file); delete both and "
                          "rerun the same command")


def _check_identity_of_chunk(where: str, parquet: Any, folder: SweepFolder, index: int,
                             chunk: tuple[int, int]) -> None:
    """The identity :func:`write_chunk` put in the chunk's schema metadata is this sweep's (its input files' sha256,
    the seca version, the code digest, the chunking), the chunk is number ``index`` of units ``chunk``, and its
    row count is theirs: read from the footer, before any column is."""

    metadata = parquet.schema_arrow.metadata or {}
    try:
        recorded = json.loads(metadata.get(b"seca.sweep", b"null"))
    except (ValueError, RecursionError):  # not JSON, or nested past the parser's depth: not seca's metadata
        recorded = None
    expected = {**folder.identity.as_json(), "chunk": index, "units": list(chunk)}
    if recorded != expected:
        differ = sorted(k for k in expected if not isinstance(recorded, dict) or recorded.get(k) != expected[k])
        raise OutputError(f"{where}: not a chunk of this sweep (its recorded {', '.join(differ) or 'identity'} "
                          "differ from this sweep's: a chunk of another sweep or an edited one); delete it and rerun "
                          "the same command: it is computed again")
    if parquet.metadata.num_rows != chunk[1] - chunk[0]:
        raise OutputError(f"{where}: not a chunk of this sweep: it holds {parquet.metadata.num_rows} rows for "
                          f"{chunk[1] - chunk[0]} units; delete it and rerun the same command")


def read_table(folder: SweepFolder) -> Table:
    """Every chunk of the sweep, in unit order, as one table {column: array}; each chunk checked: its recorded
    identity and units (:func:`_check_identity_of_chunk`, before its data is read), its columns and its units."""

    parts = []
    for index, chunk in enumerate(folder.identity.chunking.ranges()):
        where = show(folder.root / chunk_name(index))
        try:
            parquet = pq.ParquetFile(folder.root / chunk_name(index))
            _check_identity_of_chunk(where, parquet, folder, index, chunk)
            part = parquet.read()
        except (pa.ArrowException, OSError) as exc:
            raise OutputError(f"{where}: not a Parquet chunk of this sweep ({show(exc)[:80]}); delete it and rerun "
                              "the same command: it is computed again") from None
        _check_columns(where, part, parts[0] if parts else None)
        _check_table({name: part.column(name).to_numpy() for name in part.column_names}, chunk)
        parts.append(part.replace_schema_metadata(None))
    table = pa.concat_tables(parts)
    return {name: table.column(name).to_numpy() for name in table.column_names}
