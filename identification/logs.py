"""The log folder: what a rig writes and ``seca identify fit`` reads.

A log folder holds ``plan.json`` (copied from the plan folder) and, per experiment run, ``<name>.csv`` or
``<name>.parquet`` with the columns ``time_s``, ``voltage_v``, ``encoder_counts`` (integers: the motor encoder,
``encoder_resolution`` rad per count, 0 at the start position) and optionally ``current_a`` and ``force_n``.
An experiment may be missing (not run); one that the firmware aborted ends early (at the first sample outside
its window, commanded 0 V). Everything read is outside input: a refusal is one :class:`IdentificationError`
naming the file, the column and the rule (missing or unknown column, not a finite number, time not starting at
0, not increasing, not one sample T_s apart, values too large, more rows than planned, a wrong plan, an
unknown experiment), with any text from the folder escaped.
"""

from __future__ import annotations

import csv
import difflib
import io
import math
import os
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from seca.errors import IdentificationError
from seca.files.inputs import read_input
from seca.files.terminal import show, shown
from seca.identification.design import VOLTAGE_GRID
from seca.identification.plan_file import PLAN_FILE, read_plan

REQUIRED = ("time_s", "voltage_v", "encoder_counts")
OPTIONAL = ("current_a", "force_n")
#: files of a log folder that are not experiments
KNOWN_FILES = frozenset({PLAN_FILE, "manifest.json", "rig.json"})
LOG_SUFFIXES = (".csv", ".parquet")
#: the largest log file read (a 200 000-sample CSV with every column is about 10 MB)
MAX_LOG_BYTES = 64 * 1024 * 1024
#: a sample's time may be off its grid point k T_s by this fraction of T_s (timestamps of a sampled loop)
TIME_TOLERANCE = 0.01
#: the largest magnitudes accepted: beyond them a value is a unit slip or a corrupt file
#: the fewest samples a log may hold: the fit's rule (a trajectory needs a step), applied by read_logs for
#: `seca identify check` and `seca identify fit` alike
MIN_LOG_SAMPLES = 2
#: the voltage bound's tolerance: half the plan's 2^-10 V grid (a value printed with fewer digits still rounds to
#: the commanded grid value)
VOLTAGE_TOLERANCE_V = VOLTAGE_GRID / 2
MAX_CURRENT_A = 1e4
MAX_FORCE_N = 1e7
_DECIMAL = re.compile(r"[+-]?(?:[0-9]+(?:\.[0-9]*)?|\.[0-9]+)(?:[eE][+-]?[0-9]{1,3})?")
_INTEGER = re.compile(r"[+-]?[0-9]{1,10}")


@dataclass(frozen=True)
class Log:
    """One experiment's log: arrays over its samples, with the experiment's entry of plan.json."""

    name: str
    entry: dict[str, Any]
    time: np.ndarray
    voltage: np.ndarray
    counts: np.ndarray  # int64, relative to the start position
    current: np.ndarray | None
    force: np.ndarray | None
    sample_time: float
    resolution: float  # rad per count

    @property
    def angle(self) -> np.ndarray:
        """The motor angle from the start position (rad): counts times the encoder resolution."""
        return self.counts * self.resolution

    @property
    def aborted(self) -> bool:
        """The firmware ended the experiment early: fewer rows than planned, or the last outside the window."""
        limits = self.entry["limits"]
        last = int(self.counts[-1])
        return len(self.time) < self.entry["samples"] or not limits["counts_min"] <= last <= limits["counts_max"]


def _error(where: str, rule: str, detail: str) -> IdentificationError:
    return IdentificationError(show(where), rule, detail)


def _shown(text: str) -> str:
    return shown(text, 40)


def read_logs(folder: Path) -> dict[str, Log]:
    """Every log of ``folder`` by experiment name (plan order), each checked against its plan entry."""
    folder = Path(folder)
    if not folder.is_dir():
        raise _error(str(folder), "a folder", "the log folder does not exist or is not a folder")
    plan = read_plan(folder)
    entries = {entry["name"]: entry for entry in plan["experiments"]}
    found: dict[str, Path] = {}
    for name in sorted(os.listdir(folder)):
        path = folder / name
        stem, suffix = os.path.splitext(name)
        if name in KNOWN_FILES or suffix not in LOG_SUFFIXES:
            continue
        if stem not in entries:
            raise _error(str(path), "a known experiment",
                         f"{_shown(stem)} is not an experiment of plan.json (known: {', '.join(entries)})")
        if stem in found:
            raise _error(str(path), "one log per experiment", f"both {found[stem].name} and {name}")
        found[stem] = path
    if not found:
        raise _error(str(folder), "logs present", f"no <experiment>.csv or .parquet (plan.json lists "
                                                  f"{', '.join(entries)})")
    return {name: _read_one(found[name], entries[name], plan) for name in entries if name in found}


def _read_bytes(path: Path) -> bytes:
    """The log file's bytes by the rules of every input file (:mod:`seca.files.inputs`): a regular file, no
    symlink (the rig's own file), at most :data:`MAX_LOG_BYTES`."""
    return read_input(path, MAX_LOG_BYTES, lambda rule, detail: _error(str(path), rule, detail), "the log file",
                      follow_symlinks=False)


def _check_header(path: Path, header: list[str], required: tuple[str, ...], optional: tuple[str, ...]) -> None:
    known = (*required, *optional)
    for column in header:
        if column not in known:
            close = difflib.get_close_matches(column, known, n=1)
            hint = f"; did you mean {close[0]!r}?" if close else ""
            raise _error(f"{path}: {_shown(column)}", "a known column",
                         f"unknown column (known: {', '.join(known)}){hint}")
        if header.count(column) > 1:
            raise _error(f"{path}: {column}", "one column each", "the column appears twice")
    for column in required:
        if column not in header:
            raise _error(f"{path}: {column}", "required column", f"missing (the header is {_shown(','.join(header))})")


def read_csv_columns(path: Path, data: bytes, required: tuple[str, ...], optional: tuple[str, ...],
                     integer: tuple[str, ...] = (), max_rows: int | None = None) -> dict[str, np.ndarray]:
    """The columns of a CSV file (header row, then numbers), every field a finite decimal number (``integer``
    columns: integers of at most 10 digits); one refusal naming the file, the row and the column otherwise."""
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise _error(str(path), "UTF-8", f"not UTF-8 text (byte {exc.start})") from None
    rows = csv.reader(io.StringIO(text, newline=""))
    try:
        header = [cell.strip() for cell in next(rows)]
    except StopIteration:
        raise _error(str(path), "a header row", "the file is empty") from None
    except csv.Error as exc:
        raise _error(str(path), "CSV", _shown(str(exc))) from None
    _check_header(path, header, required, optional)
    columns: list[list[float]] = [[] for _ in header]
    empty_line: int | None = None
    try:
        for number, row in enumerate(rows, start=2):
            if not row or (len(row) == 1 and not row[0].strip()):
                empty_line = number if empty_line is None else empty_line
                continue
            if empty_line is not None:
                raise _error(f"{path}: row {empty_line}", "no empty line between samples",
                             "an empty line in the middle of the log (only trailing empty lines are ignored)")
            if max_rows is not None and number - 1 > max_rows:
                raise _error(str(path), "too large", f"more than the plan's {max_rows} samples")
            if len(row) != len(header):
                raise _error(f"{path}: row {number}", "one field per column",
                             f"{len(row)} fields, the header has {len(header)}")
            for index, cell in enumerate(row):
                columns[index].append(_cell(path, number, header[index], cell.strip(), header[index] in integer))
    except csv.Error as exc:
        raise _error(str(path), "CSV", _shown(str(exc))) from None
    if not columns[0]:
        raise _error(str(path), "at least one sample", "the file has a header and no rows")
    return {name: np.array(values, dtype=np.int64 if name in integer else float)
            for name, values in zip(header, columns, strict=True)}


def _cell(path: Path, row: int, column: str, cell: str, integer: bool) -> float:
    if integer:
        if not _INTEGER.fullmatch(cell):
            raise _error(f"{path}: row {row}, {column}", "an integer (at most 10 digits)", f"got {_shown(cell)}")
        return int(cell)
    if not _DECIMAL.fullmatch(cell):
        raise _error(f"{path}: row {row}, {column}", "a finite decimal number", f"got {_shown(cell)}")
    value = float(cell)
    if not math.isfinite(value):
        raise _error(f"{path}: row {row}, {column}", "a finite decimal number", f"{_shown(cell)} overflows")
    return value


#: the most bytes a Parquet log's column may take decoded, per row: a number is at most 8 bytes, and the encodings
#: (levels, page headers, a dictionary of at most every value) add less than as much again
PARQUET_BYTES_PER_ROW = 24
#: and per column chunk, whatever its rows (headers, statistics)
PARQUET_CHUNK_OVERHEAD = 64 * 1024
#: the footer's limits: a log's footer holds a handful of columns and row groups
PARQUET_THRIFT_LIMITS = {"thrift_string_size_limit": 1 << 20, "thrift_container_size_limit": 1 << 14}


def _parquet_layout(path: Path, parquet: Any, schema: Any, max_rows: int) -> list[str]:
    """The checks a Parquet log passes on its footer alone, before any column is read: the column names (known,
    once each, the required ones there), their types (integers or floats, flat: no text, no dictionary of
    strings, no nesting), the row count against the plan's, and each column chunk's decoded size against its rows
    (:data:`PARQUET_BYTES_PER_ROW`): a small file that decodes to gigabytes (a dictionary bomb) is refused unread."""
    names = list(schema.names)
    _check_header(path, names, REQUIRED, OPTIONAL)
    for name in names:
        kind = schema.field(name).type
        if name == "encoder_counts" and not pa.types.is_integer(kind):
            raise _error(f"{path}: {name}", "an integer column", f"the column's type is {_shown(str(kind))}")
        if not (pa.types.is_integer(kind) or pa.types.is_floating(kind)):
            raise _error(f"{path}: {name}", "a numeric column", f"the column's type is {_shown(str(kind))}")
    metadata = parquet.metadata
    if metadata.num_rows > max_rows:
        raise _error(str(path), "too large", f"{metadata.num_rows} rows, more than the plan's {max_rows}")
    for group in range(metadata.num_row_groups):
        rows = metadata.row_group(group).num_rows
        for index in range(metadata.row_group(group).num_columns):
            column = metadata.row_group(group).column(index)
            allowed = PARQUET_BYTES_PER_ROW * max(rows, 0) + PARQUET_CHUNK_OVERHEAD
            if column.total_uncompressed_size > allowed or rows < 0:
                raise _error(f"{path}: {_shown(column.path_in_schema)}", "decoded size within the rows",
                             f"the column decodes to {column.total_uncompressed_size} bytes for {rows} rows "
                             f"(at most {allowed}): not a log of numbers")
    return names


def _read_parquet(path: Path, data: bytes, max_rows: int) -> dict[str, np.ndarray]:
    def unreadable(exc: Exception) -> IdentificationError:
        return _error(str(path), "Parquet", f"cannot read it ({type(exc).__name__})")

    try:
        parquet = pq.ParquetFile(pa.BufferReader(data), **PARQUET_THRIFT_LIMITS)
        schema = parquet.schema_arrow
    except (pa.ArrowException, OSError, ValueError) as exc:
        raise unreadable(exc) from None
    names = _parquet_layout(path, parquet, schema, max_rows)  # its refusals are IdentificationErrors, ValueErrors
    try:
        table = parquet.read(columns=names)
    except (pa.ArrowException, OSError, ValueError) as exc:
        raise unreadable(exc) from None
    columns: dict[str, np.ndarray] = {}
    for name in table.column_names:
        column = table.column(name)
        if column.null_count:
            raise _error(f"{path}: {name}", "no missing values", f"{column.null_count} null values")
        values = column.to_numpy()
        if name == "encoder_counts":
            values = _exact_int64(path, name, values)
        columns[name] = values if name == "encoder_counts" else values.astype(float)
    if not len(columns["time_s"]):
        raise _error(str(path), "at least one sample", "the table has no rows")
    return columns


def _exact_int64(path: Path, name: str, values: np.ndarray) -> np.ndarray:
    """An integer column as int64 without wrapping: an unsigned value beyond 2^63 - 1 is refused."""
    largest = np.iinfo(np.int64).max
    if np.issubdtype(values.dtype, np.unsignedinteger) and values.size and values.max() > largest:
        k = _first(values > largest)
        raise _error(f"{path}: {name}", "an integer that fits int64",
                     f"record {k + 1} (the first is record 1) has {int(values[k])}, more than 2^63 - 1")
    return values.astype(np.int64)


def _read_one(path: Path, entry: dict[str, Any], plan: dict[str, Any]) -> Log:
    data = _read_bytes(path)
    samples = int(entry["samples"])
    if path.suffix == ".csv":
        columns = read_csv_columns(path, data, REQUIRED, OPTIONAL, integer=("encoder_counts",), max_rows=samples)
    else:
        columns = _read_parquet(path, data, samples)
    sample_time = float(plan["sample_time_s"])
    _check_columns(path, columns, entry, sample_time)
    return Log(name=entry["name"], entry=entry, time=columns["time_s"], voltage=columns["voltage_v"],
               counts=columns["encoder_counts"], current=columns.get("current_a"), force=columns.get("force_n"),
               sample_time=sample_time, resolution=float(plan["encoder_resolution_rad"]))


def _check_voltage(path: Path, voltage: np.ndarray, bound: float) -> None:
    """|u| within the experiment's bound, up to :data:`VOLTAGE_TOLERANCE_V`: the plan commands voltages on the
    2^-10 V grid, so a logged value within half a grid step of the bound is the bound as the firmware printed it
    (8 significant digits log 0.87402344 for 0.8740234375); the message prints both in full (repr)."""
    over = np.abs(voltage) > bound + VOLTAGE_TOLERANCE_V
    if np.any(over):
        k = _first(over)
        raise _error(f"{path}: voltage_v", f"too large: within the experiment's voltage bound "
                                           f"(+ {VOLTAGE_TOLERANCE_V!r} V, half the plan's voltage grid)",
                     f"{_row(path, k)} has {float(voltage[k])!r} V, the bound is {bound!r} V")


def _row(path: Path, k: int) -> str:
    """Sample ``k`` (from 0) as the user sees it: the CSV's line (the header is row 1), the Parquet table's record
    counted from 1 (a Parquet file has no header row)."""
    return f"record {k + 1}" if path.suffix == ".parquet" else f"row {k + 2}"


def _first(mask: np.ndarray) -> int:
    return int(np.flatnonzero(mask)[0])


def _check_columns(path: Path, columns: dict[str, np.ndarray], entry: dict[str, Any], sample_time: float) -> None:
    """The rules on the values: finite, time from 0 on the T_s grid, counts inside the window but for an abort
    at the last sample, voltages within the experiment's bound, currents and forces of plausible size."""
    if len(columns["time_s"]) < MIN_LOG_SAMPLES:
        raise _error(str(path), f"at least {MIN_LOG_SAMPLES} samples",
                     f"the log holds {len(columns['time_s'])} (the fit needs a step from one sample to the next)")
    for name, values in columns.items():
        if not np.all(np.isfinite(values)):
            raise _error(f"{path}: {name}", "finite numbers",
                         f"{_row(path, _first(~np.isfinite(values)))} is not finite")
    time = columns["time_s"]
    if abs(time[0]) > TIME_TOLERANCE * sample_time:
        raise _error(f"{path}: time_s", "starts at 0", f"the first sample is at {time[0]:.6g} s")
    steps = np.diff(time)
    if np.any(steps <= 0):
        raise _error(f"{path}: time_s", "strictly increasing",
                     f"{_row(path, _first(steps <= 0) + 1)} is not after the last")
    off = np.abs(time - np.arange(len(time)) * sample_time) > TIME_TOLERANCE * sample_time
    if np.any(off):
        k = _first(off)
        raise _error(f"{path}: time_s", f"one sample every T_s = {sample_time:.6g} s",
                     f"{_row(path, k)} is at {time[k]:.9g} s, not {k * sample_time:.9g} s (uneven time)")
    limits = entry["limits"]
    counts = columns["encoder_counts"]
    if counts[0] != 0:
        raise _error(f"{path}: encoder_counts", "0 at the start position", f"the first sample is {counts[0]}")
    outside = (counts < limits["counts_min"]) | (counts > limits["counts_max"])
    if np.any(outside[:-1]):
        k = _first(outside[:-1])
        raise _error(f"{path}: encoder_counts", "inside the window but for an abort at the last sample",
                     f"{_row(path, k)} has {counts[k]} counts outside [{limits['counts_min']}, {limits['counts_max']}] "
                     f"and the log goes on (the firmware ends an experiment at the first sample outside)")
    _check_voltage(path, columns["voltage_v"], float(limits["voltage_v"]))
    for name, largest in (("current_a", MAX_CURRENT_A), ("force_n", MAX_FORCE_N)):
        if name in columns and np.any(np.abs(columns[name]) > largest):
            k = _first(np.abs(columns[name]) > largest)
            raise _error(f"{path}: {name}", f"too large: |value| <= {largest:g}", f"{_row(path, k)} has "
                                                                                   f"{columns[name][k]:.6g}")


def log_csv_text(columns: dict[str, np.ndarray]) -> str:
    """A log as CSV, the columns in the order given: time .9g, voltage exact, counts integer, the rest .9g."""
    names = list(columns)
    lines = [",".join(names)]
    formats = {"time_s": "{:.9g}", "voltage_v": "{!r}", "encoder_counts": "{:d}"}
    cells = [[formats.get(name, "{:.9g}").format(int(v) if name == "encoder_counts" else float(v))
              for v in columns[name]] for name in names]
    lines += [",".join(row) for row in zip(*cells, strict=True)]
    return "\n".join(lines) + "\n"


def log_parquet_bytes(columns: dict[str, np.ndarray]) -> bytes:
    """A log as Parquet (int64 counts, float64 otherwise), without statistics or timestamps that vary."""

    arrays = {name: pa.array(np.asarray(v, dtype=np.int64 if name == "encoder_counts" else float))
              for name, v in columns.items()}
    sink = pa.BufferOutputStream()
    pq.write_table(pa.table(arrays), sink, write_statistics=False)
    return sink.getvalue().to_pybytes()
