"""OpenSim TRC marker files: :func:`read_trc`, :func:`read_trc_header`, :func:`write_trc`.

Layout of a TRC file (tab separated)::

    PathFileType  4  (X/Y/Z)  <file name>
    DataRate  CameraRate  NumFrames  NumMarkers  Units  OrigDataRate  OrigDataStartFrame  ...
    <values of the line above>
    Frame#  Time  <marker 1>  <blank>  <blank>  <marker 2> ...
    <blank>  <blank>  X1  Y1  Z1  X2  Y2  Z2 ...
    <optional blank line>
    1  0.000  x1  y1  z1  x2 ...

A blank coordinate is a missing (occluded) marker sample and reads as NaN.
"""

from __future__ import annotations

import warnings
from array import array
from pathlib import Path

import numpy as np

from ..data.timeseries import TimeSeries
from ..data.limits import check_rate
from ..errors import DataQualityWarning, InputFileError
from .atomic import atomic_write
from ._text import (check_cells, check_label, check_text_field, check_time, format_float, header_count,
                    read_text_lines, to_float)

__all__ = ["read_trc", "read_trc_header", "write_trc", "MISSING_MARKER"]

#: what NaN means in marker trajectories read from a TRC file
MISSING_MARKER = "marker not visible in that frame"

_LENGTH_UNITS = {"mm": 1e-3, "cm": 1e-2, "m": 1.0}
_HEADER_KEYS = ("DataRate", "CameraRate", "NumFrames", "NumMarkers", "Units", "OrigDataRate",
                "OrigDataStartFrame", "OrigNumFrames")


def _split_header(lines: list[str], path) -> tuple[dict[str, str], list[str]]:
    if len(lines) < 5:
        raise InputFileError(path, f"TRC header needs 5 lines, the file has {len(lines)}")
    if not lines[0].lstrip().startswith("PathFileType"):
        raise InputFileError(
            path, f"line 1: expected a TRC header starting with 'PathFileType', found "
            f"{lines[0][:60]!r}"
        )
    keys = lines[1].split()
    values = lines[2].split()
    if len(values) != len(keys):
        raise InputFileError(
            path, f"line 3: {len(values)} header values for the {len(keys)} header keys of "
            f"line 2 ({' '.join(keys)})"
        )
    header = dict(zip(keys, values))
    for key in ("DataRate", "NumFrames", "NumMarkers", "Units"):
        if key not in header:
            raise InputFileError(path, f"line 2: TRC header key {key!r} is missing (found "
                                       f"{', '.join(keys)})")
    check_rate(header["DataRate"], path, "line 3: header DataRate")
    for key in ("NumFrames", "NumMarkers"):
        header_count(header[key], path, f"line 3: header {key}", limit=1e9)
    check_text_field(header["Units"], path, "line 3: header Units")
    names = [x.strip() for x in lines[3].split("\t")]
    if len(names) < 2 or names[0] != "Frame#" or names[1].lower() != "time":
        raise InputFileError(path, "line 4: expected 'Frame#<tab>Time<tab><marker names>', "
                                   f"found {lines[3][:60]!r}")
    markers = [x for x in names[2:] if x]
    return header, markers


def read_trc_header(path) -> dict:
    """The header of a TRC file, without reading its data.

    Returns
    -------
    dict
        The key/value pairs of header lines 2-3 as strings (``"DataRate"``, ``"NumFrames"``,
        ``"NumMarkers"``, ``"Units"``, ...), plus ``"PathFileType"`` (line 1 as written) and
        ``"markers"`` (list of marker names of line 4).
    """
    lines = read_text_lines(path)
    header, markers = _split_header(lines, path)
    header = dict(header)
    header["PathFileType"] = lines[0].strip()
    header["markers"] = markers
    return header


def read_trc(path) -> TimeSeries:
    """Read marker trajectories from an OpenSim TRC file.

    Parameters
    ----------
    path : str or os.PathLike
        The ``.trc`` file.

    Returns
    -------
    TimeSeries
        ``values`` of shape (n_frames, n_markers, 3), m, converted from the header's ``Units``
        (``mm``, ``cm`` or ``m``); ``time`` of shape (n_frames,), s, taken from the ``Time``
        column as written (not recomputed from ``DataRate``); labels are the marker names;
        ``frame="opensim"``; ``name`` is the file name. Blank coordinates are NaN.

    Raises
    ------
    InputFileError
        If the header is malformed, ``NumMarkers`` differs from the number of marker names,
        ``Units`` is not a length unit, a data row has fewer coordinates than the header
        promises, a value is not a number, the number of rows differs from ``NumFrames``, or the
        times are not strictly increasing. The message names the file and the line/field.

    Notes
    -----
    TRC files written for OpenSim are normally already in OpenSim's axes (y up), so the frame is
    recorded as ``"opensim"``; a TRC exported straight from a motion-capture system in its lab
    axes is indistinguishable from the file alone. Rows whose marker fields are all blank are
    kept as NaN rows (an occlusion is data, not an error).
    """
    path = Path(path)
    lines = read_text_lines(path)
    header, markers = _split_header(lines, path)
    n_markers = header_count(header["NumMarkers"], path, "line 3: header NumMarkers", limit=1e9)
    n_frames_header = header_count(header["NumFrames"], path, "line 3: header NumFrames", limit=1e9)
    if n_markers != len(markers):
        raise InputFileError(
            path, f"header NumMarkers={n_markers} but line 4 names {len(markers)} markers"
        )
    if len(set(markers)) != len(markers):
        dup = sorted({m for m in markers if markers.count(m) > 1})
        raise InputFileError(path, f"line 4: duplicate marker names {dup}")
    unit = header["Units"].strip()
    if unit.lower() not in _LENGTH_UNITS:
        raise InputFileError(path, f"header Units={unit!r}; expected one of mm, cm, m")
    scale = _LENGTH_UNITS[unit.lower()]

    n_fields = 2 + 3 * n_markers
    flat = array("d")  # 8 bytes a value (a list of Python floats takes 32)
    times: list[float] = []
    line_of_row: list[int] = []
    for i in range(5, len(lines)):
        line = lines[i]
        if not line.strip():
            continue
        fields = [f.strip() for f in line.split("\t")]
        line_no = i + 1
        if len(fields) < n_fields:
            raise InputFileError(
                path, f"line {line_no}: {len(fields) - 2} fields after Frame# and Time, but "
                f"NumMarkers={n_markers} needs {3 * n_markers} coordinates (a missing marker "
                "must be written as blank fields)"
            )
        extra = [f for f in fields[n_fields:] if f]
        if extra:
            raise InputFileError(
                path, f"line {line_no}: {len(fields) - 2} fields after Frame# and Time, more "
                f"than the {3 * n_markers} coordinates of NumMarkers={n_markers}"
            )
        times.append(to_float(fields[1], path, line_no, "Time"))
        for j in range(3 * n_markers):
            text = fields[2 + j]
            if text == "":
                flat.append(np.nan)
            else:
                flat.append(to_float(text, path, line_no, f"{markers[j // 3]}.{'XYZ'[j % 3]}"))
        line_of_row.append(line_no)
    n_rows = len(line_of_row)
    if n_rows != n_frames_header:
        raise InputFileError(
            path, f"header NumFrames={n_frames_header} but the file has {n_rows} data rows"
        )
    if not n_rows:
        raise InputFileError(path, "no data rows")
    time = np.asarray(times)
    check_time(time, path, line_of_row, label="Time")
    values = np.frombuffer(flat, dtype=float).reshape(n_rows, n_markers, 3) * scale
    check_cells(values, markers, ["m"] * n_markers, path, line_of_row)
    return TimeSeries(time, values, tuple(markers), "m", frame="opensim", name=path.name,
                      missing=MISSING_MARKER)


def write_trc(path, markers: TimeSeries, *, units: str = "mm") -> None:
    """Write marker trajectories to an OpenSim TRC file (atomically).

    Parameters
    ----------
    path : str or os.PathLike
        Output ``.trc`` file; an existing file is replaced only once the new one is complete.
    markers : TimeSeries
        Vector channels, ``values`` of shape (n_frames, n_markers, 3), every unit ``"m"``.
        NaN samples are written as ``NaN``, as OpenSim's own TRC writer does (``nan``): OpenSim
        4.6 drops trailing blank fields of a row and then rejects it, so blanks are not used.
    units : {"mm", "cm", "m"}, default "mm"
        Length unit written in the file and in its ``Units`` header.

    Raises
    ------
    TypeError
        If ``markers`` is not a TimeSeries.
    ValueError
        If ``markers`` is not vector-valued, a channel is not in m, ``units`` is unknown, or a
        marker name holds a tab or line break.

    Notes
    -----
    ``DataRate`` and ``CameraRate`` are ``1 / mean(diff(time))``; the ``Time`` column carries
    the exact times. The axes are written as they are: a ``DataQualityWarning`` is issued when
    ``markers.frame`` is not ``"opensim"``, since OpenSim expects y up.
    """
    if not isinstance(markers, TimeSeries):
        raise TypeError(f"markers must be a TimeSeries, got {type(markers).__name__}")
    if not markers.is_vector:
        raise ValueError(
            f"markers must be vector channels of shape (n_frames, n_markers, 3); got "
            f"{markers.values.shape}"
        )
    if units not in _LENGTH_UNITS:
        raise ValueError(f"units must be one of 'mm', 'cm', 'm'; got {units!r}")
    bad = [f"{lab} ({u})" for lab, u in zip(markers.labels, markers.units) if u != "m"]
    if bad:
        raise ValueError(f"marker channels must be in 'm'; these are not: {', '.join(bad[:8])}")
    for label in markers.labels:
        check_label(label, "marker")
    if markers.frame != "opensim":
        warnings.warn(
            f"writing markers in frame {markers.frame!r} to {path}; OpenSim expects its own axes "
            "(y up). Convert with an explicit step first if needed.",
            DataQualityWarning,
            stacklevel=2,
        )
    path = Path(path)
    n_frames, n_markers = markers.n_frames, markers.n_channels
    if n_frames > 1:
        rate = 1.0 / float(np.mean(np.diff(markers.time)))
    else:
        rate = 1.0
    rate_text = f"{rate:.6g}"
    scaled = np.asarray(markers.values) / _LENGTH_UNITS[units]
    with atomic_write(path) as fh:
        fh.write(f"PathFileType\t4\t(X/Y/Z)\t{path.name}\n")
        fh.write("\t".join(_HEADER_KEYS) + "\n")
        fh.write(f"{rate_text}\t{rate_text}\t{n_frames}\t{n_markers}\t{units}\t{rate_text}\t1\t"
                 f"{n_frames}\n")
        fh.write("Frame#\tTime\t" + "\t".join(f"{m}\t\t" for m in markers.labels) + "\n")
        fh.write("\t\t" + "\t".join(f"X{k}\tY{k}\tZ{k}" for k in range(1, n_markers + 1))
                 + "\n")
        fh.write("\n")
        for i in range(n_frames):
            coords = scaled[i].reshape(-1).tolist()
            text = "\t".join(map(format_float, coords))
            fh.write(f"{i + 1}\t{format_float(markers.time[i])}\t{text}\n")
