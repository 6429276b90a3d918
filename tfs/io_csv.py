"""The project's CSV format for joint-angle recordings and run logs.

Format
------
- One header row of column names, comma separated, UTF-8 (a byte-order mark is tolerated).
- An optional ``time`` column [s] (``time_s`` is accepted as a synonym when reading). It may be omitted when
  the reader is given ``rate_hz``; the times are then ``k / rate_hz``.
- Every other column is one joint angle, radians unless the reader is told ``unit='deg'``.
- One row per sample; every row has as many cells as the header. No quoting, no comments, no blank lines
  (trailing blank lines are ignored).

The writer (:func:`write_csv`) writes a :class:`~tfs.recording.Recording` or any mapping of named columns with a
time vector (e.g. ``right_elbow_flexion.desired``, ``right_elbow_flexion.real``, ``right_elbow_flexion.torque``
for the RUN.csv files of a replay), each float as Python's shortest repr that round-trips exactly
(``float(repr(x)) == x``), so reading back a radian file gives bit-identical arrays.

Errors name the file, the column and the file lines (line 1 is the header; data row k, 0-based, is line k + 2).
"""

from __future__ import annotations

import csv
import io
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .files import InputFileError, atomic_write, read_text
from .recording import MIN_SAMPLES, MissingJointsError, Recording, RecordingError, format_ranges, to_radians

__all__ = ["TIME_COLUMNS", "Table", "read_csv", "read_table", "write_csv"]

TIME_COLUMNS = ("time", "time_s")
"""Header names recognised as the time column [s]; ``time`` is the one written."""

_FORBIDDEN_IN_NAMES = (",", '"', "\n", "\r")


@dataclass(frozen=True, kw_only=True)
class Table:
    """A parsed numeric CSV file.

    Attributes
    ----------
    path : str
        The file read.
    header : tuple of str
        Column names, stripped of surrounding whitespace.
    values : ndarray, shape (n_rows, n_columns)
        The cells as floats (NaN where the file says 'nan').
    """

    path: str
    header: tuple[str, ...]
    values: np.ndarray

    def line_of(self, row: int) -> int:
        """File line number (1-based) of data row ``row`` (0-based).

        Parameters
        ----------
        row : int
            Index of the data row.

        Returns
        -------
        int
            The line in the file (the header is line 1).
        """
        return row + 2


def read_table(path: str | os.PathLike[str]) -> Table:
    """Read a numeric CSV file with one header row.

    Parameters
    ----------
    path : path-like
        The file (UTF-8; a byte-order mark is stripped; read bounded by :data:`tfs.files.MAX_INPUT_BYTES`).

    Returns
    -------
    Table

    Raises
    ------
    RecordingError
        For a file too large, binary or not UTF-8, an empty file, a ragged row, an empty or duplicate header
        name, or a cell that is not a number (naming the line and column).
    """
    p = str(path)
    try:
        text = read_text(p, what="CSV file")
    except FileNotFoundError:
        raise RecordingError(f"{p}: file not found") from None
    except InputFileError as exc:
        raise RecordingError(str(exc)) from None
    lines = text.splitlines()
    while lines and not lines[-1].strip():
        lines.pop()
    if not lines:
        raise RecordingError(f"{p}: empty file; expected a header row and data rows")
    rows = list(csv.reader(lines))
    header = tuple(cell.strip() for cell in rows[0])
    for j, name in enumerate(header):
        if not name:
            raise RecordingError(f"{p}: header column #{j + 1} has no name (line 1)")
    seen: dict[str, int] = {}
    for j, name in enumerate(header):
        if name in seen:
            raise RecordingError(f"{p}: column name {name!r} appears twice in the header (columns {seen[name] + 1} and {j + 1})")
        seen[name] = j
    body = rows[1:]
    ncol = len(header)
    ragged = [k for k, r in enumerate(body) if len(r) != ncol]
    if ragged:
        k = ragged[0]
        what = "a blank line" if not body[k] else f"{len(body[k])} cells"
        raise RecordingError(
            f"{p}: line {k + 2} has {what} but the header has {ncol} columns "
            f"(lines {format_ranges(ragged, offset=2)} are ragged)"
        )
    if not body:
        return Table(path=p, header=header, values=np.empty((0, ncol)))
    cells = np.array(body, dtype=str)
    try:
        values = cells.astype(float)
    except ValueError:
        values = np.empty(cells.shape)
        bad: list[tuple[int, int, str]] = []
        for k, r in enumerate(body):
            for j, cell in enumerate(r):
                try:
                    values[k, j] = float(cell)
                except ValueError:
                    bad.append((k, j, cell))
        k, j, cell = bad[0]
        what = "an empty cell" if not cell.strip() else f"non-numeric cell {cell!r}"
        cols = sorted({header[jj] for _, jj, _ in bad})
        raise RecordingError(
            f"{p}: {what} at line {k + 2} column {header[j]!r}; {len(bad)} bad cell(s) in all, "
            f"in column(s) {', '.join(map(repr, cols))} (lines {format_ranges(sorted({kk for kk, _, _ in bad}), offset=2)})"
        ) from None
    return Table(path=p, header=header, values=values)


def read_csv(
    path: str | os.PathLike[str],
    *,
    rate_hz: float | None = None,
    unit: str = "rad",
    joints: Sequence[str] | None = None,
    min_samples: int = MIN_SAMPLES,
) -> Recording:
    """Read a recording in the project's CSV format.

    Parameters
    ----------
    path : path-like
        The CSV file.
    rate_hz : float, optional
        Sampling rate [Hz]; needed when the file has no ``time`` column. With a time column it must agree
        with the file's median rate to 1 %.
    unit : {'rad', 'deg'}
        Unit of the angle columns; 'rad' with a first |value| or a range > 7 is refused (pass ``unit='deg'``).
    joints : sequence of str, optional
        Columns to keep, in this order (default: every non-time column, in file order).
    min_samples : int
        Minimum number of samples accepted.

    Returns
    -------
    Recording
        ``angles_rad`` of shape (n_samples, n_dofs) [rad], ``source`` the path.

    Raises
    ------
    RecordingError
        For any format or content error, naming the file, the column and the lines.
    """
    table = read_table(path)
    p = table.path
    time_cols = [j for j, name in enumerate(table.header) if name in TIME_COLUMNS]
    if len(time_cols) > 1:
        raise RecordingError(f"{p}: more than one time column ({', '.join(table.header[j] for j in time_cols)})")
    angle_names = [name for name in table.header if name not in TIME_COLUMNS]
    if joints is not None:
        wanted = (joints,) if isinstance(joints, str) else tuple(joints)
        unknown = [n for n in wanted if n not in angle_names]
        if unknown:
            raise MissingJointsError(
                f"{p}: no column(s) {', '.join(map(repr, unknown))}; available: {', '.join(angle_names)}"
            )
        if len(set(wanted)) != len(wanted):
            raise RecordingError(f"{p}: joints lists a column twice: {wanted!r}")
        angle_names = list(wanted)
    if not angle_names:
        raise RecordingError(f"{p}: no angle columns (header: {', '.join(table.header)})")
    idx = [table.header.index(n) for n in angle_names]
    raw = table.values[:, idx]
    for j, name in enumerate(angle_names):
        bad = np.flatnonzero(~np.isfinite(raw[:, j]))
        if bad.size:
            raise RecordingError(
                f"{p}: column {name!r} has {bad.size} NaN/inf values (lines {format_ranges(bad, offset=2)}); "
                "fill or cut them"
            )
    q = to_radians(raw, unit, where=p, column_names=angle_names)
    if time_cols:
        t = table.values[:, time_cols[0]]
        bad = np.flatnonzero(~np.isfinite(t))
        if bad.size:
            raise RecordingError(f"{p}: column 'time' has NaN/inf values (lines {format_ranges(bad, offset=2)})")
        if rate_hz is not None and t.size >= 2:
            file_rate = 1.0 / np.median(np.diff(t)) if np.median(np.diff(t)) > 0 else np.inf
            if not abs(file_rate - rate_hz) <= 0.01 * rate_hz:
                raise RecordingError(
                    f"{p}: rate_hz={rate_hz:g} disagrees with the file's time column ({file_rate:.6g} Hz); "
                    "drop rate_hz or the time column"
                )
        kwargs: dict = {"time_s": t}
    else:
        if rate_hz is None:
            raise RecordingError(f"{p}: no 'time' column; pass rate_hz (--rate) to give the sampling rate")
        kwargs = {"rate_hz": rate_hz}
    try:
        return Recording.from_array(q, joint_names=angle_names, unit="rad", source=p, min_samples=min_samples, **kwargs)
    except RecordingError as exc:
        raise RecordingError(f"{exc} [sample k is file line k + 2]") from None


def _check_name(name: object, where: str) -> str:
    if not isinstance(name, str) or not name or name != name.strip():
        raise RecordingError(f"{where}: column name {name!r} must be a non-empty string without surrounding spaces")
    if any(ch in name for ch in _FORBIDDEN_IN_NAMES):
        raise RecordingError(f"{where}: column name {name!r} must not contain commas, quotes or line breaks")
    if name in TIME_COLUMNS:
        raise RecordingError(f"{where}: {name!r} is reserved for the time column; pass the times as time_s")
    return name


def write_csv(
    path: str | os.PathLike[str],
    recording_or_columns: Recording | Mapping[str, np.ndarray],
    *,
    time_s: np.ndarray | None = None,
    unit: str = "rad",
) -> Path:
    """Write a recording, or named columns with a time vector, in the project's CSV format.

    Parameters
    ----------
    path : path-like
        Output file (overwritten).
    recording_or_columns : Recording or mapping of str to array_like
        A Recording (written as ``time`` + its joint columns), or a mapping from column name to a 1-D array of
        shape (n_samples,) in any unit (written as given, in the mapping's order).
    time_s : array_like, shape (n_samples,), optional
        Sample times [s]; required with a mapping, not allowed with a Recording.
    unit : {'rad', 'deg'}
        Unit of the angle columns written for a Recording ('deg' converts; a deg file read back equals the
        original only to rounding). Only 'rad' is allowed with a mapping.

    Returns
    -------
    Path
        The path written.

    Raises
    ------
    RecordingError
        For a bad column name, mismatched lengths, non-finite values (naming column and rows), or a bad unit.
    """
    p = str(path)
    if unit not in ("rad", "deg"):
        raise RecordingError(f"{p}: unknown unit {unit!r}; expected 'rad' or 'deg'")
    if isinstance(recording_or_columns, Recording):
        rec = recording_or_columns
        if time_s is not None:
            raise RecordingError(f"{p}: time_s comes from the Recording; do not pass it as well")
        t = rec.time_s
        q = rec.angles_deg if unit == "deg" else rec.angles_rad
        names = list(rec.joint_names)
        cols = [q[:, j] for j in range(rec.n_dofs)]
    elif isinstance(recording_or_columns, Mapping):
        if unit != "rad":
            raise RecordingError(f"{p}: unit applies to Recordings only; convert mapping columns before writing")
        if time_s is None:
            raise RecordingError(f"{p}: writing named columns needs time_s (shape (n_samples,), seconds)")
        t = np.asarray(time_s, dtype=float)
        if t.ndim != 1:
            raise RecordingError(f"{p}: time_s must have shape (n_samples,), got {t.shape}")
        names, cols = [], []
        for name, col in recording_or_columns.items():
            arr = np.asarray(col, dtype=float)
            if arr.shape != t.shape:
                raise RecordingError(f"{p}: column {name!r} has shape {arr.shape}; expected {t.shape} like time_s")
            names.append(name)
            cols.append(arr)
        if not names:
            raise RecordingError(f"{p}: no columns to write")
    else:
        raise RecordingError(
            f"{p}: expected a Recording or a mapping of column name to array, got {type(recording_or_columns).__name__}"
        )
    for name in names:
        _check_name(name, p)
    if len(set(names)) != len(names):
        dup = sorted({n for n in names if names.count(n) > 1})
        raise RecordingError(f"{p}: duplicate column name(s) {', '.join(map(repr, dup))}")
    table = np.column_stack([t, *cols]) if t.size else np.empty((0, 1 + len(cols)))
    all_names = ["time", *names]
    for j, name in enumerate(all_names):
        bad = np.flatnonzero(~np.isfinite(table[:, j]))
        if bad.size:
            raise RecordingError(
                f"{p}: column {name!r} has {bad.size} NaN/inf values (rows {format_ranges(bad)}, 0-based); "
                "the CSV format holds finite numbers only"
            )
    buf = io.StringIO()
    buf.write(",".join(all_names))
    buf.write("\n")
    for row in table.tolist():
        buf.write(",".join(map(repr, row)))
        buf.write("\n")
    return atomic_write(p, buf.getvalue())
