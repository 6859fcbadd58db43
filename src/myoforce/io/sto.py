"""OpenSim storage files (.sto, .mot): :func:`read_sto`, :func:`read_sto_header`, :func:`write_sto`.

Two header styles are read:

* OpenSim 4 (``version=1`` or ``version=3``): an optional name line, ``key=value`` lines
  (``nRows``, ``nColumns``, ``inDegrees``, ``DataType``, ``OpenSimVersion``, anything else),
  free comment lines, then ``endheader``.
* OpenSim 3.x / SIMM motion: a name line or ``name <name>``, ``datacolumns N``, ``datarows N``,
  ``range t0 t1`` (``otherdata``, ...), then ``endheader``.

Then a line of tab-separated column labels whose first label is ``time``, then one row of numbers
per sample. How rotational columns and units are found is described in :func:`read_sto` and in
``docs/file_formats.md``.
"""

from __future__ import annotations

import math
import re
import warnings
from array import array
from pathlib import Path
from typing import Collection, Iterable, Literal

import numpy as np

from ..data.timeseries import TimeSeries
from ..errors import ChannelError, DataQualityWarning, InputFileError
from .atomic import atomic_write
from ._text import check_cells, check_label, check_output_values, check_text_field, header_count, check_time, flatten_columns, format_float, read_text_lines, si_scale, to_float

__all__ = ["read_sto", "read_sto_header", "write_sto", "infer_sto_units", "MISSING_POINT"]

#: what NaN means in a point column (``*_px``, ``*_py``, ``*_pz``) of a file without a nan= line
MISSING_POINT = "point undefined (nothing loads the plate)"
_POINT_COLUMN = re.compile(r"_p[xyz]$")

_OLD_KEYS = {"name", "datacolumns", "datarows", "range", "otherdata", "wrap", "enforce_loops",
             "enforce_constraints", "calc_derivatives"}
_COORDINATE_TABLES = {"coordinates": 0, "positionerrors": 0, "speeds": 1, "accelerations": 2}
_ANGLE_WORDS = {
    "tilt", "list", "rotation", "rot", "flexion", "flex", "extension", "ext", "adduction", "add",
    "abduction", "abd", "angle", "bending", "bend", "elevation", "elev", "elv", "deviation", "dev",
    "inversion", "eversion", "pronation", "supination", "pro", "sup", "beta", "twist", "yaw",
    "pitch", "roll", "obliquity", "obliq",
}
_TRANSLATION_WORDS = {"tx", "ty", "tz", "translation"}
_DERIVATIVE_SUFFIX = {0: "", 1: "/s", 2: "/s^2"}
_PATH_VALUE = re.compile(r"^/jointset/[^/]+/([^/]+)/(value|speed|acceleration)$")
_PATH_STATE_UNITLESS = re.compile(
    r"/(activation|excitation|normalized_tendon_force|normalized_fiber_length|control)$")

_load_patterns = [  # (pattern on the lower-cased label, unit)
    (re.compile(r"_v[xyz]$"), "N"),                     # ground_force_vx, ground_force_r_vy
    (re.compile(r"_p[xyz]$"), "m"),                     # ground_force_px (COP), JR/SO points
    (re.compile(r"torque(_[rl])?_[xyz]$"), "N*m"),      # ground_torque_x, ground_torque_r_x
    (re.compile(r"_on_.+_f[xyz]$"), "N"),               # JointReaction *_on_*_in_*_fx
    (re.compile(r"_on_.+_m[xyz]$"), "N*m"),             # JointReaction *_on_*_in_*_mx
    (re.compile(r"externalforce_\d+_f[xyz]$"), "N"),    # SO force file: *_ExternalForce_1_Fx
    (re.compile(r"externalforce_\d+_t[xyz]$"), "N*m"),  # SO force file: *_ExternalForce_1_Tx
    (re.compile(r"_moment$"), "N*m"),                   # ID: hip_flexion_r_moment
    (re.compile(r"_force$"), "N"),                      # ID: pelvis_tx_force
]


# --------------------------------------------------------------------------- header
def _parse_header(lines: list[str], path) -> tuple[dict, int]:
    """Header dict and the index of the labels line."""
    end = None
    for i, line in enumerate(lines):
        if line.strip().lower() == "endheader":
            end = i
            break
    if end is None:
        raise InputFileError(
            path, "no 'endheader' line: expected an OpenSim .sto/.mot header ending with "
            "'endheader' before the column labels"
        )
    header: dict = {"name": "", "comments": [], "style": "opensim3"}
    for i, raw in enumerate(lines[:end]):
        line = raw.strip()
        if not line:
            continue
        if "=" in line:
            key, _, value = line.partition("=")
            key = key.strip()
            if key and " " not in key:
                header[key] = value.strip()
                if key == "version":
                    header["style"] = "opensim4"
                continue
        word, _, rest = line.partition(" ")
        if word.lower() in _OLD_KEYS and rest.strip():
            header[word.lower()] = rest.strip()
            if word.lower() == "name" and not header["name"]:
                header["name"] = rest.strip()
            continue
        if i == 0:
            header["name"] = line
            continue
        header["comments"].append(line)
    labels_at = end + 1
    while labels_at < len(lines) and not lines[labels_at].strip():
        labels_at += 1
    return header, labels_at


def read_sto_header(path) -> dict:
    """The header of an OpenSim .sto/.mot file, without reading the data.

    Returns
    -------
    dict
        Every ``key=value`` line as ``{key: value}`` (strings, as written: ``"nRows"``,
        ``"nColumns"``, ``"inDegrees"``, ``"version"``, ``"units"``, ...), the OpenSim 3.x keys
        (``"datacolumns"``, ``"datarows"``, ``"range"``, ...) lower-cased, and

        - ``"name"`` : the table name (first line or ``name ...``), ``""`` if none;
        - ``"style"`` : ``"opensim4"`` if a ``version=`` line is present, else ``"opensim3"``;
        - ``"comments"`` : list of the other header lines;
        - ``"labels"`` : list of the column labels, ``"time"`` first.

    Raises
    ------
    InputFileError
        If there is no ``endheader`` line or no labels line after it.
    """
    lines = read_text_lines(path)
    header, labels_at = _parse_header(lines, path)
    header["labels"] = _parse_labels(lines, labels_at, path)
    return header


def _parse_labels(lines: list[str], labels_at: int, path) -> list[str]:
    if labels_at >= len(lines):
        raise InputFileError(path, "no column labels after 'endheader'")
    line = lines[labels_at]
    if "\t" in line:
        labels = [x.strip() for x in line.split("\t")]
        while labels and not labels[-1]:
            labels.pop()
        if any(not x for x in labels):
            raise InputFileError(path, f"line {labels_at + 1}: empty column label")
    else:
        labels = line.split()
    if not labels or labels[0].lower() != "time":
        raise InputFileError(
            path, f"line {labels_at + 1}: the first column label must be 'time', found "
            f"{labels[0] if labels else line!r}"
        )
    if len(set(labels)) != len(labels):
        dup = sorted({x for x in labels if labels.count(x) > 1})
        raise InputFileError(path, f"line {labels_at + 1}: duplicate column labels {dup}")
    return labels


def _declared_in_degrees(header: dict, path: Path) -> bool | None:
    text = header.get("inDegrees")
    if text is None:
        return None
    value = text.strip().lower()
    if value in ("yes", "true", "1"):
        return True
    if value in ("no", "false", "0"):
        return False
    raise InputFileError(path, f"header inDegrees={text!r}; expected yes or no")


# --------------------------------------------------------------------------- units
def _tokens(name: str) -> list[str]:
    return [t for t in re.split(r"[_.\s]+", name.lower()) if t]


def _classify(label: str, coordinate_table: bool, order: int) -> tuple[str, str]:
    """(kind, unit) of one column by OpenSim naming conventions.

    kind is "angle", "translation", "load", "unitless", "unknown" (not a coordinate table) or
    "ambiguous" (a coordinate-table column that matches neither rule).
    """
    low = label.lower()
    m = _PATH_VALUE.match(label)
    if m:
        coordinate, which = m.group(1), m.group(2)
        order = {"value": 0, "speed": 1, "acceleration": 2}[which]
        return _classify_coordinate(coordinate, order)
    if _PATH_STATE_UNITLESS.search(low) or low.endswith(".excitation"):
        return "unitless", "1"
    for pattern, unit in _load_patterns:
        if pattern.search(low):
            return "load", unit
    if coordinate_table:
        return _classify_coordinate(label, order)
    return "unknown", "1"


def _order_of(label: str, table_order: int) -> int:
    m = _PATH_VALUE.match(label)
    return table_order if m is None else {"value": 0, "speed": 1, "acceleration": 2}[m.group(2)]


def _classify_coordinate(name: str, order: int) -> tuple[str, str]:
    tokens = _tokens(name)
    is_translation = any(t in _TRANSLATION_WORDS for t in tokens)
    is_angle = any(t in _ANGLE_WORDS for t in tokens)
    suffix = _DERIVATIVE_SUFFIX[order]
    if is_translation and not is_angle:
        return "translation", "m" + suffix
    if is_angle and not is_translation:
        return "angle", "rad" + suffix
    return "ambiguous", "1"


def infer_sto_units(labels: Iterable[str], *, table_name: str = "",
                    coordinate_table: bool | None = None) -> dict[str, str]:
    """The SI unit :func:`read_sto` gives each column label by default (see its Notes).

    Parameters
    ----------
    labels : iterable of str
        Column labels (without ``time``).
    table_name : str, optional
        The header's name line (``"Coordinates"``, ``"Speeds"``, ...).
    coordinate_table : bool, optional
        Force (or forbid) the coordinate rule; default: from ``table_name``.

    Returns
    -------
    dict
        ``{label: unit}``; ``"1"`` for columns no rule recognises.
    """
    order = _COORDINATE_TABLES.get(table_name.strip().lower(), 0)
    if coordinate_table is None:
        coordinate_table = table_name.strip().lower() in _COORDINATE_TABLES
    return {lab: _classify(lab, coordinate_table, order)[1] for lab in labels}


# --------------------------------------------------------------------------- read
def _parse_units_line(header: dict, labels: list[str], path) -> list[str] | None:
    text = header.get("units")
    if text is None:
        return None
    check_text_field(text, path, "header units")
    units = [u.strip() for u in text.split("\t")] if "\t" in text else text.split()
    if len(units) != len(labels):
        warnings.warn(
            f"{path}: header 'units' has {len(units)} entries for {len(labels)} columns; "
            "ignored, units inferred from the labels",
            DataQualityWarning,
            stacklevel=3,
        )
        return None
    return units


def read_sto(path, *, rotational: Collection[str] | None = None,
             in_degrees: bool | None = None,
             duplicate_times: Literal["error", "drop"] = "error",
             allow_nan: bool = False) -> TimeSeries:
    """Read an OpenSim ``.sto``/``.mot`` file (both header styles) into SI units.

    Parameters
    ----------
    path : str or os.PathLike
        The file.
    rotational : collection of str, optional
        The labels of the angular columns (coordinate values, or their speeds/accelerations in a
        ``Speeds``/``Accelerations`` table). Only these are converted from degrees when the file
        is in degrees; every other column is taken as not angular. Default: the units line this
        package writes, else the naming rule in the Notes.
    in_degrees : bool, optional
        Override the header's ``inDegrees`` (some OpenSim outputs say ``inDegrees=no`` but hold
        degrees). Default: the header; when the header has no ``inDegrees`` line, OpenSim 4.6's
        ``Storage`` rule: degrees only for a ``.mot`` file without a ``version=`` line
        (OpenSim 3.x/SIMM motion), with a ``DataQualityWarning`` when angles are present.
    duplicate_times : {"error", "drop"}, default "error"
        A row whose time equals the previous row's is an error (as in OpenSim's
        ``TimeSeriesTable``). ``"drop"`` keeps the first row of each repeated time and drops the
        others (OpenSim's RRA writes its last time twice), with a ``DataQualityWarning`` that
        gives the largest difference between dropped and kept values. Decreasing times are
        always an error.
    allow_nan : bool, default False
        Read NaN in any column. By default NaN is read only where its meaning is known: in a file
        whose header declares it (a ``nan=`` line, written by :func:`write_sto`) and in
        centre-of-pressure / point columns (``*_px``, ``*_py``, ``*_pz``: undefined while nothing
        loads the plate); NaN anywhere else (a coordinate, a moment, a force) is an error naming
        the file, line and column.

    Returns
    -------
    TimeSeries
        ``time`` of shape (n_frames,), s; ``values`` of shape (n_frames, n_columns) in SI
        units; ``labels`` as in the file; ``units`` per column (``"rad"`` marks every angular
        column, already converted); ``frame="opensim"``; ``name`` is the file name.

    Raises
    ------
    InputFileError
        Missing ``endheader``, first label not ``time``, duplicate labels, a row with a wrong
        number of values, a value that is not a number, times not strictly increasing, or (in
        degrees, ``rotational`` not given) a coordinate column the naming rule cannot classify.
        The message names the file, the line and the column.
    ChannelError
        If ``rotational`` names a label that is not in the file.

    Notes
    -----
    Units by column label (first matching rule; OpenSim naming conventions):

    1. ``rotational`` given: those labels are angles (``rad``, ``rad/s``, ``rad/s^2``).
    2. A ``units=`` header line written by :func:`write_sto` (one unit per column, tab
       separated, ``deg`` marking columns written in degrees).
    3. Moco paths ``/jointset/<joint>/<coordinate>/value|speed|acceleration``: the coordinate rule
       (5) of order 0/1/2; ``.../activation``, ``/excitation``, ``.excitation`` ...: ``"1"``.
    4. Loads: ``*_v[xyz]`` (``ground_force_vx``) N; ``*_p[xyz]`` (centre of pressure, point) m;
       ``*torque_[xyz]`` N*m; JointReaction ``*_on_*_f[xyz]`` N, ``*_on_*_m[xyz]`` N*m;
       inverse dynamics ``*_moment`` N*m, ``*_force`` N.
    5. Coordinate rule, for coordinate tables only (header name ``Coordinates``,
       ``PositionErrors``, ``Speeds``, ``Accelerations``, or a file in degrees): the label split at
       ``_``/``.`` holds ``tx``/``ty``/``tz``/``translation`` -> m (``pelvis_tx``, IK marker
       columns ``R.ASIS_tx``); holds an angle word (tilt, list, rotation/rot, flexion/flex,
       extension, adduction/add, abduction, angle, bending, elevation/elv, deviation/dev,
       inversion, eversion, pro/sup, beta ...) -> rad. ``Speeds`` add ``/s``,
       ``Accelerations`` ``/s^2``. A column matching neither (or both) is ambiguous: an error in
       a file in degrees (pass ``rotational``), else ``"1"`` with a ``DataQualityWarning``.
    6. Anything else: ``"1"`` (unknown, e.g. muscle forces of ``ActuatorForces``, EMG).

    Header ``nRows``/``nColumns``/``datarows``/``datacolumns`` that disagree with the data give a
    ``DataQualityWarning`` (OpenSim ignores them too).
    """
    if in_degrees is not None and not isinstance(in_degrees, bool):
        raise TypeError(f"in_degrees must be None, True or False, got {in_degrees!r}")
    path = Path(path)
    lines = read_text_lines(path)
    header, labels_at = _parse_header(lines, path)
    labels = _parse_labels(lines, labels_at, path)
    columns = labels[1:]
    n_cols = len(labels)

    # data
    flat = array("d")  # 8 bytes a value (a list of Python floats takes 32)
    line_of_row: list[int] = []
    for i in range(labels_at + 1, len(lines)):
        line = lines[i]
        fields = line.split()
        if not fields:
            continue
        if len(fields) != n_cols:
            raise InputFileError(
                path, f"line {i + 1}: {len(fields)} values, expected {n_cols} (one per column "
                f"label: time + {n_cols - 1})"
            )
        try:
            flat.extend([float(x) for x in fields])
        except ValueError:
            for x, lab in zip(fields, labels):
                to_float(x, path, i + 1, lab)
        line_of_row.append(i + 1)
    if not line_of_row:
        raise InputFileError(path, "no data rows after the column labels")
    rows = line_of_row  # one per data row (counted in the header check below)
    data = np.frombuffer(flat, dtype=float).reshape(len(line_of_row), n_cols).copy()
    del flat
    if duplicate_times not in ("error", "drop"):
        raise ValueError(f"duplicate_times must be 'error' or 'drop', got {duplicate_times!r}")
    if duplicate_times == "drop" and len(data) > 1:
        repeat = np.r_[False, data[1:, 0] == data[:-1, 0]]
        if repeat.any():
            keep_of = np.maximum.accumulate(np.where(~repeat, np.arange(len(data)), 0))
            diff = np.nanmax(np.abs(data[repeat, 1:] - data[keep_of[repeat], 1:]), initial=0.0)
            warnings.warn(
                f"{path}: dropped {int(repeat.sum())} row(s) repeating the time of the previous "
                f"row (lines {[line_of_row[k] for k in np.flatnonzero(repeat)][:5]}); largest "
                f"difference to the kept row {diff:.3g} (file units)",
                DataQualityWarning,
                stacklevel=2,
            )
            data = data[~repeat]
            line_of_row = [ln for ln, r in zip(line_of_row, repeat) if not r]
    time = data[:, 0]
    check_time(time, path, line_of_row)
    _check_counts(header, len(rows), n_cols, path)  # rows as written, before any drop

    # degrees?
    declared = _declared_in_degrees(header, path)
    degrees = in_degrees if in_degrees is not None else declared
    defaulted = False
    if degrees is None:
        degrees = header.get("style") != "opensim4" and path.suffix.lower() == ".mot"
        defaulted = True

    # units
    table_name = header.get("name", "")
    order = _COORDINATE_TABLES.get(table_name.strip().lower(), 0)
    coordinate_table = table_name.strip().lower() in _COORDINATE_TABLES or bool(degrees)
    file_units = _parse_units_line(header, labels, path)
    units: list[str] = []
    factors = np.ones(len(columns))
    ambiguous: list[str] = []
    if rotational is not None:
        if isinstance(rotational, str):
            raise TypeError("rotational must be a collection of labels, not a single string")
        rot = set(rotational)
        unknown = sorted(rot - set(columns))
        if unknown:
            raise ChannelError(
                f"rotational labels {unknown} are not columns of {path} (it has "
                f"{len(columns)}: {', '.join(columns[:12])}{', ...' if len(columns) > 12 else ''})"
            )
        for j, lab in enumerate(columns):
            kind, unit = _classify(lab, coordinate_table, order)
            if lab in rot:
                unit = "rad" + _DERIVATIVE_SUFFIX[_order_of(lab, order)]
                if degrees:
                    factors[j] = math.pi / 180.0
            elif file_units is not None and not file_units[j + 1].lower().startswith(("deg", "rad")):
                # the units line of our own writer still names the other columns (N, N*m, m ...)
                conv = si_scale(file_units[j + 1])
                if conv is None:
                    unit = file_units[j + 1]
                else:
                    unit, factors[j] = conv
            elif kind == "angle" or kind == "ambiguous":
                unit = "1"
            units.append(unit)
    elif file_units is not None:
        for j, (lab, written) in enumerate(zip(columns, file_units[1:])):
            conv = si_scale(written)
            if conv is None:
                units.append(written)
                continue
            si, factor = conv
            if si.startswith("rad") and written.lower().startswith("deg") and not degrees:
                # units line says deg but header says radians: trust the header, warn
                warnings.warn(f"{path}: column {lab!r} has unit {written!r} but inDegrees=no",
                              DataQualityWarning, stacklevel=2)
                factor = 1.0
            units.append(si)
            factors[j] = factor
    else:
        for j, lab in enumerate(columns):
            kind, unit = _classify(lab, coordinate_table, order)
            if kind == "ambiguous":
                ambiguous.append(lab)
            if kind == "angle" and degrees:
                factors[j] = math.pi / 180.0
            units.append(unit)
        if ambiguous and degrees:
            raise InputFileError(
                path, f"the file is in degrees but columns {ambiguous[:10]} are neither "
                "recognised angles nor translations; pass rotational=<the angular labels>"
            )
        if ambiguous:
            warnings.warn(
                f"{path}: coordinate columns {ambiguous[:10]} match no naming rule; unit '1'",
                DataQualityWarning,
                stacklevel=2,
            )
    if defaulted and any(f != 1.0 for f in factors):
        warnings.warn(
            f"{path}: no inDegrees line; angles taken as degrees (OpenSim 3.x .mot convention, as "
            "OpenSim's Storage does); pass in_degrees= to override",
            DataQualityWarning,
            stacklevel=2,
        )
    values = data[:, 1:] * factors
    check_cells(values, columns, units, path, line_of_row)
    missing = _declared_missing(header, path)
    nan_cols = np.isnan(values).any(axis=0) if values.size else np.zeros(len(columns), dtype=bool)
    if nan_cols.any() and not missing:
        undeclared = [j for j in np.flatnonzero(nan_cols) if not _POINT_COLUMN.search(columns[j].lower())]
        if undeclared and not allow_nan:
            j = int(undeclared[0])
            k = int(np.flatnonzero(np.isnan(values[:, j]))[0])
            raise InputFileError(
                path, f"line {line_of_row[k]}, column {columns[j]!r}: NaN; a missing value is read only where "
                "the file says what it means (a nan= header line) or in a point column (*_px, *_py, *_pz)"
            )
        missing = "missing sample" if undeclared else MISSING_POINT
    return TimeSeries(time, values, tuple(columns), tuple(units), frame="opensim",
                      name=path.name, missing=missing)


def _declared_missing(header: dict, path) -> str:
    """What NaN means in the file: its ``nan=`` header line (written by :func:`write_sto`)."""
    text = header.get("nan", "")
    if any(ord(c) < 32 for c in text):
        raise InputFileError(path, f"header nan={text!r} holds a control character")
    return text


def _check_counts(header: dict, n_rows: int, n_cols: int, path) -> None:
    for key, actual, what in (("nRows", n_rows, "rows"), ("datarows", n_rows, "rows"),
                              ("nColumns", n_cols, "columns"),
                              ("datacolumns", n_cols, "columns")):
        if key in header:
            declared = header_count(header[key], path, f"header {key}")
            if declared != actual:
                warnings.warn(
                    f"{path}: header {key}={declared} but the file has {actual} {what}",
                    DataQualityWarning,
                    stacklevel=3,
                )


# --------------------------------------------------------------------------- write
def write_sto(path, ts: TimeSeries, *, in_degrees: bool = False,
              rotational: Collection[str] | None = None,
              kind: Literal["sto", "mot"] | None = None) -> None:
    """Write a TimeSeries as an OpenSim 4 storage file (atomically), units in the header.

    Parameters
    ----------
    path : str or os.PathLike
        Output file; an existing file is replaced only once the new one is complete.
    ts : TimeSeries
        Scalar channels (n_frames, n_channels), or vector channels (n_frames, n_channels, 3)
        written as three columns ``<label>_x``, ``<label>_y``, ``<label>_z`` each.
    in_degrees : bool, default False
        Write angular columns in degrees (``inDegrees=yes``); otherwise everything as stored
        (SI, ``inDegrees=no``).
    rotational : collection of str, optional
        With ``in_degrees=True``: the channels to write in degrees. Default: every channel whose
        unit is ``rad``, ``rad/s`` or ``rad/s^2``. Each must have one of those units.
    kind : {"sto", "mot"}, optional
        Default: from the file suffix (``.mot`` -> "mot", else "sto"). The content is the same
        OpenSim 4 format; a kind that contradicts the suffix is an error.

    Raises
    ------
    TypeError, ValueError
        Bad argument types or values (``kind``, a rotational channel not in rad, labels with
        tabs).
    ChannelError
        If ``rotational`` names a channel that is not in ``ts``.
    OutputError
        ``ts`` holds an infinite value, or NaN while ``ts.missing`` (what NaN means) is empty:
        nothing is written (docs/robustness.md, "Outputs").

    Notes
    -----
    Header written::

        <ts.name or the file stem>
        version=3
        DataType=double
        nRows=<n_frames>
        nColumns=<1 + columns>
        inDegrees=yes|no
        units=s<TAB><unit of column 1><TAB>...
        nan=<ts.missing>                      (only when a value is NaN)
        endheader

    ``version=3`` is what OpenSim 4's own ``STOFileAdapter`` writes; with it, OpenSim 4.6's
    ``Storage`` reads through that adapter and so reads ``NaN`` (with ``version=1`` it stops at the
    first NaN). ``TimeSeriesTable`` keeps ``units`` as table metadata; ``Storage`` ignores it.
    Columns written in degrees carry ``deg`` (``deg/s``, ``deg/s^2``) in the units line.
    Numbers are written with the shortest text that reads back to the same double; NaN as
    ``NaN``.
    """
    if not isinstance(ts, TimeSeries):
        raise TypeError(f"ts must be a TimeSeries, got {type(ts).__name__}")
    path = Path(path)
    suffix_kind = "mot" if path.suffix.lower() == ".mot" else "sto"
    if kind is None:
        kind = suffix_kind
    if kind not in ("sto", "mot"):
        raise ValueError(f"kind must be 'sto' or 'mot', got {kind!r}")
    if kind != suffix_kind:
        raise ValueError(f"kind={kind!r} but the file name {path.name!r} has suffix "
                         f"{path.suffix!r}")
    if not isinstance(in_degrees, bool):
        raise TypeError(f"in_degrees must be True or False, got {in_degrees!r}")
    angle_units = {"rad": "deg", "rad/s": "deg/s", "rad/s^2": "deg/s^2"}
    if rotational is not None:
        if isinstance(rotational, str):
            raise TypeError("rotational must be a collection of labels, not a single string")
        rot = set(rotational)
        unknown = sorted(rot - set(ts.labels))
        if unknown:
            raise ChannelError(f"rotational labels {unknown} are not channels of "
                               f"{ts.name or 'the time series'}")
        not_angle = sorted(lab for lab in rot if ts.unit(lab) not in angle_units)
        if not_angle:
            raise ValueError(f"rotational channels must be in rad, rad/s or rad/s^2; "
                             f"{not_angle} are not")
    else:
        rot = {lab for lab, u in zip(ts.labels, ts.units) if u in angle_units}
    for label in ts.labels:
        check_label(label, "channel")

    labels, units, values = flatten_columns(ts)
    factors = np.ones(len(labels))
    if in_degrees:
        chan_of_col = [lab for lab in ts.labels for _ in range(3 if ts.is_vector else 1)]
        for j, chan in enumerate(chan_of_col):
            if chan in rot:
                factors[j] = 180.0 / math.pi
                units[j] = angle_units[units[j]]
    out = values * factors
    name = ts.name or path.stem
    check_label(name, "table name")
    has_any_nan = check_output_values(path, ts, labels, out)
    with atomic_write(path) as fh:
        fh.write(f"{name}\n")
        fh.write("version=3\n")
        fh.write("DataType=double\n")
        fh.write(f"nRows={ts.n_frames}\n")
        fh.write(f"nColumns={len(labels) + 1}\n")
        fh.write(f"inDegrees={'yes' if in_degrees else 'no'}\n")
        fh.write("units=" + "\t".join(["s"] + units) + "\n")
        if has_any_nan:
            fh.write(f"nan={ts.missing}\n")
        fh.write("endheader\n")
        fh.write("\t".join(["time"] + labels) + "\n")
        has_nan = np.isnan(out).any(axis=1) if out.size else np.zeros(ts.n_frames, dtype=bool)
        for i, row in enumerate(out.tolist()):
            # repr is format_float for every finite double (the shortest round-trip text)
            text = "\t".join(map(format_float, row)) if has_nan[i] else "\t".join(map(repr, row))
            fh.write(format_float(ts.time[i]) + "\t" + text + "\n")
