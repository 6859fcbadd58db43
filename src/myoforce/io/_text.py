"""Shared helpers of the text readers and writers (TRC, STO/MOT, CSV): reading lines, parsing
numbers with a precise error location, unit conversion to SI and float formatting."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..errors import InputFileError
from ._units import si_scale

__all__ = ["read_text_lines", "to_float", "si_scale", "format_float", "check_label", "check_time",
           "flatten_columns"]

def read_text_lines(path) -> list[str]:
    """All lines of a text file without their line endings (UTF-8, Latin-1 as fallback).

    Raises
    ------
    InputFileError
        If the file does not exist, is a folder, or holds NUL bytes (a binary file).
    """
    p = Path(path)
    if not p.exists():
        raise InputFileError(p, "file not found")
    if p.is_dir():
        raise InputFileError(p, "expected a file, found a folder")
    data = p.read_bytes()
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


def check_time(time, path, line_of, *, label: str = "time", finite: bool = True) -> None:
    """Raise InputFileError unless ``time`` is finite (when ``finite``) and strictly increasing.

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
    if finite and not np.all(np.isfinite(time)):
        k = int(np.argmax(~np.isfinite(time)))
        raise InputFileError(path, f"line {line_of[k]}: {label} is {float(time[k])!r}")
    steps = np.diff(time)
    if np.any(steps <= 0):
        k = int(np.argmax(steps <= 0)) + 1
        raise InputFileError(
            path, f"line {line_of[k]}: {label} {float(time[k])!r} s does not follow the "
            f"previous {float(time[k - 1])!r} s (time must increase strictly)"
        )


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
