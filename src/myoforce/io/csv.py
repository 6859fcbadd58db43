"""Comma-separated analog/EMG exports: :func:`read_analog_csv` and :func:`write_csv`.

Layout read and written::

    time,<label 1>,<label 2>,...        labels (first row)
    s,<unit 1>,<unit 2>,...             units (optional on read; always written)
    0.000,0.0012,-0.0003,...            one row per sample

Semicolon- or tab-separated files are read too (the separator is taken from the first row).
"""

from __future__ import annotations

import warnings
from pathlib import Path
from typing import Mapping, Sequence

import numpy as np

from ..data.timeseries import TimeSeries
from ..errors import DataQualityWarning, InputFileError
from .atomic import atomic_write
from ._text import (check_cells, check_output_values, check_text_field, check_time, flatten_columns, format_float,
                    read_text_lines, si_scale, to_float)

__all__ = ["read_analog_csv", "write_csv"]


def _is_number(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


def read_analog_csv(path, *, time_column: str = "time",
                    units: str | Sequence[str] | Mapping[str, str] | None = None) -> TimeSeries:
    """Read analog or EMG channels from a CSV export.

    Parameters
    ----------
    path : str or os.PathLike
        The CSV file: a labels row, an optional units row, then numbers.
    time_column : str, default "time"
        Label of the time column (matched ignoring case). Its unit is ``s`` unless the units row
        says ``ms``.
    units : str, sequence of str or mapping, optional
        Units of the data channels when the file has no units row (or to override it): one unit
        for every channel, one per channel in file order, or ``{label: unit}`` for all channels.

    Returns
    -------
    TimeSeries
        ``values`` of shape (n_frames, n_channels) in SI units (``mV``/``uV`` -> V, ``mm`` -> m,
        ``N*mm`` -> N*m, ``deg`` -> rad, ...); ``time`` of shape (n_frames,), s; ``frame="lab"``;
        ``name`` is the file name. Blank fields and ``NaN`` are NaN.

    Raises
    ------
    InputFileError
        No time column, no units for the channels (no units row and ``units`` not given),
        duplicate labels, a row with a wrong number of fields, a value that is not a number,
        times not strictly increasing. The message names the file, line and column.
    ValueError
        If ``units`` does not match the channels.

    Notes
    -----
    A unit this reader does not know (e.g. ``a.u.``) is kept as written, with a
    ``DataQualityWarning``, since it cannot be converted to SI.
    """
    path = Path(path)
    lines = [ln for ln in read_text_lines(path)]
    body = [(i + 1, ln) for i, ln in enumerate(lines) if ln.strip()]
    if not body:
        raise InputFileError(path, "empty file: expected a row of column labels")
    first_no, first = body[0]
    sep = max((",", ";", "\t"), key=first.count)
    labels = [x.strip().strip('"') for x in first.split(sep)]
    while labels and not labels[-1]:
        labels.pop()
    if any(not x for x in labels):
        raise InputFileError(path, f"line {first_no}: empty column label")
    if len(set(labels)) != len(labels):
        dup = sorted({x for x in labels if labels.count(x) > 1})
        raise InputFileError(path, f"line {first_no}: duplicate column labels {dup}")
    lower = [x.lower() for x in labels]
    if time_column.lower() not in lower:
        raise InputFileError(
            path, f"line {first_no}: no time column {time_column!r} (columns: "
            f"{', '.join(labels[:12])})"
        )
    t_idx = lower.index(time_column.lower())
    channels = [x for k, x in enumerate(labels) if k != t_idx]
    if not channels:
        raise InputFileError(path, "no data columns besides time")

    rows = body[1:]
    file_units: list[str] | None = None
    if rows:
        fields = [x.strip().strip('"') for x in rows[0][1].split(sep)][: len(labels)]
        # a units row is recognised by its time field, which is a unit (s, ms), not a number
        if len(fields) > t_idx and fields[t_idx] and not _is_number(fields[t_idx]):
            file_units = fields + [""] * (len(labels) - len(fields))
            rows = rows[1:]

    time_scale = 1.0
    if file_units is not None and file_units[t_idx]:
        conv = si_scale(file_units[t_idx])
        if conv is None or conv[0] != "s":
            raise InputFileError(path, f"time column unit {file_units[t_idx]!r}; expected s or ms")
        time_scale = conv[1]

    if units is None:
        if file_units is None:
            raise InputFileError(
                path, "no units row after the labels; pass units= (e.g. units='V')"
            )
        chan_units = [file_units[k] for k in range(len(labels)) if k != t_idx]
        missing = [c for c, u in zip(channels, chan_units) if not u]
        if missing:
            raise InputFileError(path, f"units row has no unit for columns {missing[:10]}")
    elif isinstance(units, str):
        chan_units = [units] * len(channels)
    elif isinstance(units, Mapping):
        absent = [c for c in channels if c not in units]
        extra = sorted(set(units) - set(channels))
        if absent or extra:
            raise ValueError(f"units mapping must give every channel of {path.name}: missing "
                             f"{absent[:10]}, unknown {extra[:10]}")
        chan_units = [units[c] for c in channels]
    else:
        chan_units = list(units)
        if len(chan_units) != len(channels):
            raise ValueError(f"{len(chan_units)} units for the {len(channels)} channels of "
                             f"{path.name}")

    si_units: list[str] = []
    factors = np.ones(len(channels))
    unknown = []
    for j, u in enumerate(chan_units):
        check_text_field(str(u), path, f"unit of column {channels[j]!r}")
        conv = si_scale(u)
        if conv is None:
            unknown.append(f"{channels[j]} ({u})")
            si_units.append(u)
        else:
            si_units.append(conv[0])
            factors[j] = conv[1]
    if unknown:
        warnings.warn(f"{path}: units not known, kept as written: {', '.join(unknown[:10])}",
                      DataQualityWarning, stacklevel=2)

    data = np.empty((len(rows), len(labels)))
    for r, (line_no, line) in enumerate(rows):
        fields = [x.strip().strip('"') for x in line.split(sep)]
        while len(fields) > len(labels) and not fields[-1]:
            fields.pop()
        if len(fields) != len(labels):
            raise InputFileError(
                path, f"line {line_no}: {len(fields)} fields, expected {len(labels)} (one per "
                "column label)"
            )
        for k, text in enumerate(fields):
            if text == "" and k != t_idx:
                data[r, k] = np.nan
            else:
                data[r, k] = to_float(text, path, line_no, labels[k])
    if not len(rows):
        raise InputFileError(path, "no data rows")
    time = data[:, t_idx] * time_scale
    line_of = [r[0] for r in rows]
    check_time(time, path, line_of)
    values = np.delete(data, t_idx, axis=1) * factors
    check_cells(values, channels, si_units, path, line_of)
    return TimeSeries(time, values, tuple(channels), tuple(si_units), frame="lab", name=path.name,
                      missing="blank or NaN field in the file")


def write_csv(path, ts: TimeSeries) -> None:
    """Write a TimeSeries as CSV with a labels row and a units row (atomically).

    Parameters
    ----------
    path : str or os.PathLike
        Output file; an existing file is replaced only once the new one is complete.
    ts : TimeSeries
        Scalar channels, or vector channels written as ``<label>_x``, ``<label>_y``,
        ``<label>_z``. Values are written in the stored SI units; NaN as ``NaN``.

    Raises
    ------
    TypeError
        If ``ts`` is not a TimeSeries.
    ValueError
        If a label or unit holds a comma, quote or line break.
    OutputError
        NaN in ``ts`` while ``ts.missing`` is empty (nothing is written).
    """
    if not isinstance(ts, TimeSeries):
        raise TypeError(f"ts must be a TimeSeries, got {type(ts).__name__}")
    labels, units, values = flatten_columns(ts)
    for text in labels + units:
        if any(c in text for c in ',"\r\n'):
            raise ValueError(f"label or unit {text!r} holds a comma, quote or line break")
    check_output_values(path, ts, labels, values)
    with atomic_write(path) as fh:
        fh.write(",".join(["time"] + labels) + "\n")
        fh.write(",".join(["s"] + units) + "\n")
        for i in range(ts.n_frames):
            fh.write(format_float(ts.time[i]) + ","
                     + ",".join(map(format_float, values[i].tolist())) + "\n")
