"""Shared helpers of the text readers and writers (TRC, STO/MOT, CSV): reading lines, parsing
numbers with a precise error location, unit conversion to SI and float formatting."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from ..data.limits import check_time_grid, check_values
from ..errors import InputFileError, OutputError
from ._units import si_scale
from .files import read_input_bytes

__all__ = ["read_text_lines", "to_float", "si_scale", "format_float", "check_label", "check_time",
           "check_cells", "check_output_values", "check_text_field",
           "header_count", "flatten_columns"]

def read_text_lines(path, what: str = "text file") -> list[str]:
    """All lines of a text file without their line endings (UTF-8, Latin-1 as fallback).

    The file must be a regular file of at most :data:`myoforce.io.files.MAX_TEXT_BYTES`
    (:func:`myoforce.io.files.read_input_bytes`): a FIFO or a device behind the name is refused,
    not read.

    Raises
    ------
    InputFileError
        If the file does not exist, is a folder, a FIFO or a device, is too large, or holds NUL
        bytes (a binary file).
    """
    p = Path(path)
    data = read_input_bytes(p, what)
    if b"\x00" in data[:65536]:
        raise InputFileError(p, "expected a text file, found binary content (NUL bytes)")
    try:
        text = data.decode("utf-8-sig")
    except UnicodeDecodeError:
        text = data.decode("latin-1")
    return text.splitlines()


def to_float(text: str, path, line_no: int, column: str) -> float:
    """Parse one number of a data row; an error names the file, line (1-based) and column."""
    try:
        return float(text)
    except ValueError:
        raise InputFileError(
            path, f"line {line_no}, column {column!r}: expected a number, found {text!r}"
        ) from None


def check_text_field(text: str, path, what: str) -> str:
    """``text`` after refusing control characters (a corrupt header field or unit, which
    ``str.strip`` would otherwise silently drop or keep)."""
    bad = [c for c in text if ord(c) < 32 and c != "\t" or ord(c) == 127]
    if bad:
        raise InputFileError(path, f"{what} {text!r} holds the control character {bad[0]!r} (corrupt header?)")
    return text


def header_count(text: str, path, what: str, *, limit: float = 1e12) -> int:
    """A whole-number header field (``nRows=300``, TRC ``NumFrames``; ``300.0`` accepted) as an int;
    InputFileError ``<what>=<text>: expected a whole number >= 0`` otherwise (``inf``, ``nan``,
    ``abc``, ``-1``: never an OverflowError)."""
    try:
        value = float(text)
    except ValueError:
        value = math.nan
    if not (math.isfinite(value) and 0 <= value < limit and value == int(value)):
        raise InputFileError(path, f"{what}={text!r}: expected a whole number >= 0")
    return int(value)


def format_float(x: float) -> str:
    """Shortest text that reads back to the same double; ``NaN`` for missing values."""
    if x != x:  # NaN
        return "NaN"
    return repr(float(x))


def check_label(label: str, what: str) -> None:
    """Reject labels that would break a tab-separated file (tabs, line breaks, empty)."""
    if not label or any(c in label for c in "\t\r\n"):
        raise ValueError(f"{what} label {label!r} cannot be written: it is empty or holds a "
                         "tab or line break")


def check_time(time, path, line_of, *, label: str = "time") -> None:
    """Raise InputFileError unless ``time`` is a sane time grid
    (:func:`myoforce.data.limits.check_time_grid`: finite, strictly increasing, bounded span,
    rate and sample count).

    Parameters
    ----------
    time : ndarray of shape (n_rows,), s
    path : path
        The file, for the message.
    line_of : sequence of int, length n_rows
        The file line number of each row, for the message.
    label : str
        The time column's name as the file writes it.
    """
    check_time_grid(time, path, label=label, locate=_Lines(line_of))


class _Lines:
    """``locate`` for check_time_grid/check_values: sample k -> ``"line <n>"``."""

    def __init__(self, line_of):
        self.line_of = line_of

    def __getitem__(self, k):
        return f"line {self.line_of[k]}"


def check_cells(values, labels, units, path, line_of, *, allow_nan: bool = True) -> None:
    """Raise InputFileError (naming file, line and column) on an infinite cell, a NaN (unless
    ``allow_nan``) or a value beyond the plausible magnitude of its unit
    (:func:`myoforce.data.limits.check_values`); ``values`` in SI, shape (n_rows, n_columns)."""
    check_values(values, labels, units, path, locate=_Lines(line_of), allow_nan=allow_nan)


def check_output_values(path, ts, labels, values) -> bool:
    """Whether ``values`` (n_frames, n_columns) hold NaN; OutputError (nothing written) on an
    infinite value, or on NaN that ``ts.missing`` does not declare."""
    values = np.asarray(values, dtype=float)
    if values.size == 0:
        return False
    inf = np.isinf(values)
    nan = np.isnan(values)
    if inf.any() or (nan.any() and not ts.missing):
        k, j = (int(x) for x in np.argwhere(inf if inf.any() else nan)[0])
        what = "an infinite value" if inf.any() else "NaN"
        count = int(np.count_nonzero(inf if inf.any() else nan))
        raise OutputError(
            f"{path}: not written: column {labels[j]!r} holds {what} at t = {float(ts.time[k]):.6g} s "
            f"(frame {k + 1}; {count} such value(s) in all){'' if inf.any() else ' and its data do not say what NaN means (TimeSeries.missing)'}"
        )
    return bool(nan.any())


def flatten_columns(ts) -> tuple[list[str], list[str], np.ndarray]:
    """Column labels, units and values of shape (n_frames, n_columns) of a TimeSeries for a text
    table: a vector series gives three columns ``<label>_x``, ``_y``, ``_z`` per channel."""
    if ts.is_vector:
        labels = [f"{lab}_{ax}" for lab in ts.labels for ax in "xyz"]
        units = [u for u in ts.units for _ in range(3)]
        values = np.asarray(ts.values).reshape(ts.n_frames, -1)
    else:
        labels, units, values = list(ts.labels), list(ts.units), np.asarray(ts.values)
    return labels, units, values
