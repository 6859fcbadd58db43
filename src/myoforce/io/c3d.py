"""Read C3D files (markers, analog channels, EMG, force platforms, events) into a Trial.

The reader converts to SI units and the capture's own clock and does no processing: no filtering,
no gap filling, no force-plate zeroing, no change of axes. See docs/c3d.md for every convention.
"""

from __future__ import annotations

import os
import warnings
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..data import Events, ForcePlate, ProvenanceStep, Subject, TimeSeries, Trial
from ..errors import ChannelError, DataQualityWarning, InputFileError
from ..data.limits import MAX_ABS_TIME, check_time_grid, check_values
from ._c3d_check import check_layout, check_signature, read_parameters
from ._c3d_emg import looks_like_emg
from ._units import si_factor
from ._forceplates import N_CHANNELS, SUPPORTED_TYPES, plate_axes, plate_loads

__all__ = ["read_c3d", "NON_MARKER_POINT_GROUPS", "MISSING_MARKER"]

#: what NaN means in marker trajectories read from a C3D file
MISSING_MARKER = "marker not visible in that frame (residual < 0, or stored as (0, 0, 0) or NaN)"

#: POINT parameters whose labels name computed quantities, not positions (excluded from markers)
NON_MARKER_POINT_GROUPS = ("ANGLES", "FORCES", "MOMENTS", "POWERS", "SCALARS", "REACTIONS")

_MASS_PARAMETERS = (
    ("PROCESSING", "Bodymass"), ("PROCESSING", "BODYMASS"), ("PROCESSING", "Mass"),
    ("SUBJECTS", "MASS"), ("SUBJECTS", "BODYMASS"), ("SUBJECTS", "WEIGHT"),
    ("SUBJECT", "MASS"), ("SUBJECT", "BODYMASS"), ("SUBJECT", "WEIGHT"),
)


# ---------------------------------------------------------------------------- parameter access
def _param(params: dict, group: str, name: str):
    grp = params.get(group)
    if not isinstance(grp, dict):
        return None
    entry = grp.get(name)
    if not isinstance(entry, dict) or "value" not in entry:
        return None
    return entry["value"]


def _strings(params: dict, group: str, name: str) -> list[str]:
    """A string parameter with its continuation parameters (LABELS, LABELS2, LABELS3 ...)."""
    out: list[str] = []
    for suffix in ("", *(str(k) for k in range(2, 100))):
        value = _param(params, group, name + suffix)
        if value is None:
            if suffix:
                break
            continue
        out.extend(_text(v).strip() for v in (value if not isinstance(value, str) else [value]))
    return out


def _text(value) -> str:
    """A C3D string as text: bytes that are not UTF-8 (ezc3d hands them over as surrogates) are
    read as Latin-1, the 8-bit code page of older capture software (``\xb5V`` is µV)."""
    text = str(value)
    try:
        text.encode("utf-8")
    except UnicodeEncodeError:
        text = text.encode("utf-8", "surrogateescape").decode("latin-1")
    return text


def _numbers(params: dict, group: str, name: str) -> np.ndarray | None:
    value = _param(params, group, name)
    if value is None:
        return None
    arr = np.asarray(value, dtype=float)
    return arr if arr.size else None


def _first_number(params: dict, group: str, name: str) -> float | None:
    arr = _numbers(params, group, name)
    return float(arr.ravel()[0]) if arr is not None else None


def _unique_labels(labels: Sequence[str], prefix: str, what: str, path: Path) -> list[str]:
    """Fill empty labels (``prefix`` + 1-based index) and make duplicates unique (``_2``, ``_3``)."""
    out: list[str] = []
    seen: dict[str, int] = {}
    renamed = []
    for i, lab in enumerate(labels):
        lab = lab or f"{prefix}{i + 1}"
        if lab in seen:
            seen[lab] += 1
            new = f"{lab}_{seen[lab]}"
            while new in seen:
                seen[lab] += 1
                new = f"{lab}_{seen[lab]}"
            renamed.append((lab, new))
            lab = new
        seen.setdefault(lab, 1)
        out.append(lab)
    if renamed:
        warnings.warn(
            f"{path}: duplicate {what} labels renamed: "
            + ", ".join(f"{a!r} -> {b!r}" for a, b in renamed[:8]),
            DataQualityWarning,
            stacklevel=4,
        )
    return out


# ---------------------------------------------------------------------------- the reader
def read_c3d(path, *, emg_labels: Sequence[str] | None = None, cop_threshold: float = 20.0) -> Trial:
    """Read a C3D file into a :class:`~myoforce.data.Trial` in SI units on the capture's clock.

    Parameters
    ----------
    path : str or os.PathLike
        The C3D file (read with ezc3d; never modified).
    emg_labels : sequence of str, optional
        Analog channels to return as EMG, in this order. None (default) recognises EMG channels
        by label: a voltage channel whose label contains ``EMG`` or names a muscle (full name
        such as ``R_Tibialis_Anterior`` or a gait-lab abbreviation such as ``tibant``, ``vaslat``,
        ``rf``, ``gmax``). An empty sequence returns no EMG.
    cop_threshold : float, default 20.0, N
        Magnitude of the plate-normal force below which the centre of pressure and the free
        moment are undefined (NaN).

    Returns
    -------
    Trial
        ``markers``: values of shape (n_frames, n_markers, 3), m, lab frame; NaN where a sample
        is invalid (residual < 0, or stored as exactly (0, 0, 0), the gap value of most capture
        software). Only positions are kept: the POINT entries listed in POINT:ANGLES, FORCES,
        MOMENTS, POWERS, SCALARS, REACTIONS (and any group named in POINT:TYPE_GROUPS) are
        excluded; virtual points (joint centres, unlabeled ``*54``) are kept. Time of frame i is
        ``(first_frame + i) / rate`` with ezc3d's 0-based first frame.
        ``analogs``: every analog channel, values of shape (n_samples, n_channels), with
        ANALOG:OFFSET, SCALE and GEN_SCALE applied and converted to SI per channel (mV -> V,
        N·mm -> N·m, mm -> m, deg -> rad ...); sample j at ``first_frame / rate + j /
        analog_rate``.
        ``emg``: the EMG channels, V. ``force_plates``: one :class:`~myoforce.data.ForcePlate`
        per FORCE_PLATFORM entry (types 2, 3, 4), forces applied by the plate on the subject.
        ``events``: EVENT:CONTEXTS/LABELS/TIMES as stored (s, same clock), source ``"c3d"``.
        ``subject``: SUBJECTS:NAMES[0] and a body mass when a parameter holds one.

    Raises
    ------
    InputFileError
        Missing, empty, truncated or corrupt file, a file that is not a C3D file, an unsupported
        force-plate type, unusable POINT or FORCE_PLATFORM parameters.
    ChannelError
        A label of ``emg_labels`` is not an analog channel of the file, or is not a voltage.
    TypeError, ValueError
        Wrong type or value of ``emg_labels`` or ``cop_threshold``.

    References
    ----------
    .. [1] Motion Lab Systems, "The C3D File Format: A Technical User Guide", https://www.c3d.org.
    .. [2] Michaud B, Begon M. ezc3d: An easy C3D file I/O cross-platform solution for C++,
       Python and MATLAB. J Open Source Softw 6(58):2911, 2021. doi:10.21105/joss.02911
    """
    if not isinstance(path, (str, os.PathLike)):
        raise TypeError(f"path must be a str or os.PathLike, got {type(path).__name__}")
    if emg_labels is not None:
        if isinstance(emg_labels, str) or not isinstance(emg_labels, Sequence):
            raise TypeError(
                f"emg_labels must be a sequence of str (e.g. ['R_Soleus']), got {emg_labels!r}"
            )
        if not all(isinstance(x, str) for x in emg_labels):
            raise TypeError(f"emg_labels must hold only str, got {list(emg_labels)!r}")
        emg_labels = list(emg_labels)
    if isinstance(cop_threshold, bool) or not isinstance(cop_threshold, (int, float)):
        raise TypeError(f"cop_threshold must be a number (N), got {cop_threshold!r}")
    if not (np.isfinite(cop_threshold) and cop_threshold >= 0):
        raise ValueError(f"cop_threshold must be a finite force >= 0 N, got {cop_threshold!r}")
    cop_threshold = float(cop_threshold)

    path = Path(path)
    if not path.exists() and not path.is_symlink():
        raise InputFileError(path, "does not exist")
    if path.is_dir():
        raise InputFileError(path, "is a directory, expected a C3D file")
    header_bytes = check_signature(path)  # a regular file of bounded size (FIFOs, devices refused)
    # ezc3d trusts the file (it can crash on a corrupt parameter and sizes its allocations from
    # the parameters): everything it relies on is checked first (docs/c3d.md, "Checks")
    raw_params, processor = read_parameters(path, header_bytes)
    layout = check_layout(path, header_bytes, raw_params, processor)

    import ezc3d

    try:
        c3d = ezc3d.c3d(str(path))
    except Exception as exc:  # ezc3d raises OSError/RuntimeError/ValueError on corrupt files
        raise InputFileError(path, f"is not a readable C3D file (ezc3d: {exc})") from None

    params = c3d["parameters"]
    _check_frames(path, layout, c3d)

    point_rate = layout.point_rate or float(c3d["header"]["points"]["frame_rate"] or 0.0)
    if not point_rate > 0:
        raise InputFileError(path, f"POINT:RATE must be > 0 Hz, found {point_rate}")
    first_frame = int(c3d["header"]["points"]["first_frame"])
    start_time = first_frame / point_rate

    markers, point_info = _read_markers(path, c3d, params, point_rate, first_frame)
    table = _read_analog_channels(path, c3d, params, start_time)
    analogs = table.analogs if table is not None else None
    plates = _read_force_plates(path, params, table, point_info["length_factor"], cop_threshold)
    plate_channels = {lab for plate in plates for lab in plate[1]}
    emg = _select_emg(path, analogs, emg_labels, plate_channels)
    events = _read_events(path, params)
    subject = _read_subject(path, params)

    step = ProvenanceStep(
        "read_c3d",
        {
            "path": str(path),
            "emg_labels": None if emg_labels is None else list(emg_labels),
            "cop_threshold": cop_threshold,
            "point_units": point_info["units"],
            "first_frame": first_frame,
            "point_rate": point_rate,
            "analog_rate": table.rate if table is not None else None,
            "excluded_points": point_info["excluded"],
            "force_plate_channels": {p[0].name: p[1] for p in plates},
            "ezc3d_version": getattr(ezc3d, "__version__", ""),
        },
    )
    return Trial(
        markers=markers,
        analogs=analogs,
        emg=emg,
        force_plates=tuple(p[0] for p in plates),
        events=events,
        subject=subject,
        provenance=(step,),
        source=str(path),
    )


def _check_frames(path: Path, layout, c3d) -> None:
    """ezc3d read every frame the checked layout promises."""
    n_points = layout.n_points
    per_frame = layout.analog_per_frame
    n_read = c3d["data"]["points"].shape[2] if n_points else (
        c3d["data"]["analogs"].shape[2] // per_frame if per_frame else layout.n_frames
    )
    if n_read < layout.n_frames:
        raise InputFileError(
            path, f"is truncated: its header promises {layout.n_frames} frames, ezc3d read {n_read}"
        )


def _read_markers(path: Path, c3d, params: dict, rate: float, first_frame: int):
    points = np.asarray(c3d["data"]["points"], dtype=float)  # (4, n_points, n_frames)
    n_points = points.shape[1] if points.ndim == 3 else 0
    info = {"units": "", "length_factor": 1e-3, "excluded": []}
    unit_values = _strings(params, "POINT", "UNITS")
    unit = unit_values[0] if unit_values else ""
    conv = si_factor(unit) if unit else None
    if conv is None or conv[2] != "length":
        if unit:
            raise InputFileError(
                path, f"POINT:UNITS is {unit!r}; expected a length unit (mm, cm or m)"
            )
        if n_points:
            warnings.warn(
                f"{path}: POINT:UNITS is missing; marker positions and plate corners are read as mm",
                DataQualityWarning,
                stacklevel=3,
            )
        conv = si_factor("mm")
        unit = "mm"
    info["units"] = unit
    info["length_factor"] = conv[0]
    if n_points == 0:
        return None, info

    labels = _strings(params, "POINT", "LABELS")[:n_points]
    labels += [""] * (n_points - len(labels))
    non_marker: set[str] = set()
    groups = list(NON_MARKER_POINT_GROUPS)
    type_groups = _strings(params, "POINT", "TYPE_GROUPS")
    groups += [g for g in type_groups[0::2] if g]
    for g in groups:
        non_marker.update(x for x in _strings(params, "POINT", g) if x)
    keep = [i for i, lab in enumerate(labels) if not (lab and lab in non_marker)]
    info["excluded"] = [labels[i] for i in range(n_points) if i not in set(keep)]
    if not keep:
        return None, info

    xyz = points[:3][:, keep, :].transpose(2, 1, 0) * conv[0]  # (n_frames, n_markers, 3)
    residuals = c3d["data"]["meta_points"].get("residuals") if "meta_points" in c3d["data"] else None
    invalid = np.all(xyz == 0.0, axis=2)
    if residuals is not None:
        res = np.asarray(residuals, dtype=float)[0][keep, :].T
        invalid |= res < 0
    stored_nan = np.isnan(xyz).any(axis=2) & ~invalid
    if stored_nan.any():  # not the C3D gap convention, but unambiguous: read as a gap (reported)
        names = [labels[keep[j]] for j in np.flatnonzero(stored_nan.any(axis=0))]
        warnings.warn(f"{path}: {int(stored_nan.sum())} marker sample(s) stored as NaN read as gaps "
                      f"(markers {names[:8]})", DataQualityWarning, stacklevel=3)
        invalid |= stored_nan
    xyz = np.where(invalid[:, :, None], np.nan, xyz)
    marker_labels = _unique_labels([labels[i] for i in keep], "P", "POINT", path)
    time = (first_frame + np.arange(xyz.shape[0])) / rate
    check_time_grid(time, path, label="POINT frame time")
    check_values(xyz, marker_labels, ["m"] * len(marker_labels), path, time=time, what="point")
    return TimeSeries(time, xyz, marker_labels, "m", frame="lab", name="markers",
                      missing=MISSING_MARKER), info


@dataclass(frozen=True)
class _AnalogTable:
    """The analog channels as ezc3d scaled them (file units) and in SI (``analogs``)."""

    stored: np.ndarray  # (n_samples, n_channels), (stored - OFFSET) * SCALE * GEN_SCALE
    units: list[str]  # ANALOG:UNITS as written
    analogs: TimeSeries
    rate: float

    @property
    def labels(self) -> tuple[str, ...]:
        return self.analogs.labels


def _read_analog_channels(path: Path, c3d, params: dict, start_time: float) -> _AnalogTable | None:
    raw = np.asarray(c3d["data"]["analogs"], dtype=float)
    n_channels = raw.shape[1] if raw.ndim == 3 else 0
    if n_channels == 0 or raw.shape[2] == 0:
        return None
    rate = float(
        c3d["header"]["analogs"]["frame_rate"] or (_first_number(params, "ANALOG", "RATE") or 0.0)
    )
    if not rate > 0:
        raise InputFileError(path, f"ANALOG:RATE must be > 0 Hz, found {rate}")
    stored = raw[0].T  # ezc3d applies (stored - OFFSET) * SCALE * GEN_SCALE
    labels = _strings(params, "ANALOG", "LABELS")[:n_channels]
    labels = _unique_labels(labels + [""] * (n_channels - len(labels)), "A", "ANALOG", path)
    units = _strings(params, "ANALOG", "UNITS")[:n_channels]
    units += [""] * (n_channels - len(units))
    si_units, factors, unknown = [], np.ones(n_channels), []
    for i, (lab, unit) in enumerate(zip(labels, units)):
        # C3D analog samples are volts unless ANALOG:UNITS says otherwise
        conv = si_factor(unit) if unit else si_factor("V")
        if conv is None:
            unknown.append(f"{lab!r} ({unit!r})")
            si_units.append(unit.strip())
            continue
        factors[i] = conv[0]
        si_units.append(conv[1])
    if unknown:
        warnings.warn(
            f"{path}: ANALOG:UNITS not recognised, values kept as stored for "
            f"{', '.join(unknown[:8])}",
            DataQualityWarning,
            stacklevel=3,
        )
    time = start_time + np.arange(stored.shape[0]) / rate
    check_time_grid(time, path, label="analog sample time")
    values = stored * factors[None, :]
    check_values(values, labels, si_units, path, time=time, allow_nan=False, what="analog channel")
    analogs = TimeSeries(time, values, labels, si_units, name="analogs")
    return _AnalogTable(stored=stored, units=units, analogs=analogs, rate=rate)


@dataclass(frozen=True)
class _PlateParameters:
    types: np.ndarray  # (n_plates,)
    corners: np.ndarray  # (3, 4, n_plates), POINT units
    origins: np.ndarray  # (3, n_plates), POINT units
    channels: np.ndarray  # (n_rows, n_plates), 1-based analog channel numbers
    cal: np.ndarray | None


def _plate_parameters(path: Path, params: dict, n_plates: int) -> _PlateParameters:
    fp = "FORCE_PLATFORM"
    types = _numbers(params, fp, "TYPE")
    types = types.ravel().astype(int) if types is not None else np.zeros(0, dtype=int)
    if types.size != n_plates:
        raise InputFileError(path, f"{fp}:TYPE describes {types.size} plate(s) but {fp}:USED is {n_plates}")
    for k in range(n_plates):
        if types[k] not in SUPPORTED_TYPES:
            raise InputFileError(
                path,
                f"force plate {k + 1} has {fp}:TYPE {types[k]}; supported types are 2, 3 and 4",
            )
    corners = _numbers(params, fp, "CORNERS")
    if corners is None or corners.size < 12 * n_plates:
        raise InputFileError(path, f"{fp}:CORNERS must hold 3 x 4 x {n_plates} values")
    corners = corners.reshape(3, 4, -1) if corners.ndim != 3 else corners
    origins = _numbers(params, fp, "ORIGIN")
    origins = np.zeros((3, n_plates)) if origins is None else origins.reshape(3, -1)
    if origins.shape[1] < n_plates:
        raise InputFileError(path, f"{fp}:ORIGIN must hold 3 x {n_plates} values")
    channels = _numbers(params, fp, "CHANNEL")
    if channels is None:
        raise InputFileError(path, f"{fp}:CHANNEL is missing")
    cal = _numbers(params, fp, "CAL_MATRIX")
    for name, arr in (("CORNERS", corners), ("ORIGIN", origins), ("CHANNEL", channels), ("CAL_MATRIX", cal)):
        if arr is not None and not np.all(np.isfinite(arr)):
            raise InputFileError(path, f"{fp}:{name} holds a non-finite value")
        if name in ("CORNERS", "ORIGIN") and np.abs(arr).max(initial=0.0) > 1e7:
            raise InputFileError(path, f"{fp}:{name} holds {np.abs(arr).max():.6g}, beyond +-1e7 POINT units")
    channels = channels.astype(int)
    channels = channels[:, None] if channels.ndim == 1 else channels
    return _PlateParameters(types, corners, origins, channels, cal)


def _read_force_plates(path: Path, params: dict, table: _AnalogTable | None, length_factor: float,
                       cop_threshold: float) -> list[tuple[ForcePlate, list[str]]]:
    """One (ForcePlate, its analog channel labels) per FORCE_PLATFORM entry."""
    used = _first_number(params, "FORCE_PLATFORM", "USED")
    if used is not None and not (np.isfinite(used) and used >= 0 and used == int(used) and used <= 64):
        raise InputFileError(path, f"FORCE_PLATFORM:USED is {used:g}; expected a number of plates from 0 to 64")
    n_plates = int(used) if used else 0
    if n_plates == 0:
        return []
    if table is None:
        raise InputFileError(
            path, f"FORCE_PLATFORM:USED is {n_plates} but the file has no analog data"
        )
    fp = _plate_parameters(path, params, n_plates)
    plates = []
    for k in range(n_plates):
        plates.append(_read_one_plate(path, k, fp, table, length_factor, cop_threshold))
    return plates


def _read_one_plate(path: Path, k: int, fp: _PlateParameters, table: _AnalogTable,
                    length_factor: float, cop_threshold: float) -> tuple[ForcePlate, list[str]]:
    ptype, name, n_ch = int(fp.types[k]), f"FP{k + 1}", N_CHANNELS[int(fp.types[k])]
    if fp.channels.shape[0] < n_ch or fp.channels.shape[1] <= k:
        raise InputFileError(
            path,
            f"FORCE_PLATFORM:CHANNEL lists too few channels for plate {k + 1} "
            f"(type {ptype} needs {n_ch})",
        )
    idx = fp.channels[:n_ch, k] - 1
    if np.any(idx < 0) or np.any(idx >= len(table.labels)):
        raise InputFileError(
            path,
            f"FORCE_PLATFORM:CHANNEL of plate {k + 1} is {list(idx + 1)}; the file has "
            f"{len(table.labels)} analog channels",
        )
    stored = table.stored[:, idx]
    units = [table.units[i] for i in idx]
    cal_k = None
    if ptype in (2, 3):
        kinds = ["force"] * 3 + ["moment"] * 3 if ptype == 2 else ["force"] * n_ch
        factors, guessed = [], []
        for i, u, kind in zip(idx, units, kinds):
            factor, known = _plate_unit_factor(u, kind, length_factor)
            factors.append(factor)
            if not known:
                guessed.append(f"{table.labels[i]!r} ({u!r})")
        if guessed:
            warnings.warn(
                f"{path}: force plate {k + 1}: ANALOG:UNITS of {', '.join(guessed)} is not a "
                "force/moment unit of the channel's kind; read as if it said nothing (forces in N, "
                "moments in N*POINT:UNITS)",
                DataQualityWarning,
                stacklevel=4,
            )
        channels = stored * np.array(factors)[None, :]
    else:
        if fp.cal is None or fp.cal.size < 36 * (k + 1):
            raise InputFileError(
                path,
                f"force plate {k + 1} is type 4 but FORCE_PLATFORM:CAL_MATRIX has no 6 x 6 "
                "matrix for it",
            )
        # stored column-major as (6, 6, n_plates): first index is the row
        cal_k = fp.cal.reshape(6, 6, -1, order="F")[:, :, k] if fp.cal.ndim != 3 else fp.cal[:, :, k]
        channels = stored
    corners = fp.corners[:, :, k].T * length_factor
    try:
        loads = plate_loads(
            ptype, channels, corners, fp.origins[:, k] * length_factor,
            cop_threshold=cop_threshold, cal_matrix=cal_k, length_factor=length_factor,
        )
    except ValueError as exc:
        raise InputFileError(path, f"force plate {k + 1}: {exc}") from None
    if loads.origin_flipped:
        warnings.warn(
            f"{path}: FORCE_PLATFORM:ORIGIN of plate {k + 1} has z > 0; read as the opposite "
            "vector (C3D requires the surface centre above the transducer origin, z < 0)",
            DataQualityWarning,
            stacklevel=4,
        )
    normal_up = -loads.force @ plate_axes(corners)[:, 2]  # plate z points into the plate
    loaded = np.abs(normal_up) > max(cop_threshold, 1.0)
    if loaded.any() and np.sum(normal_up[loaded] < 0) > np.sum(normal_up[loaded] > 0):
        warnings.warn(
            f"{path}: force plate {k + 1}: the normal force mostly points into the plate; the "
            "channels may hold the force on the plate instead of the force on the subject "
            "(values kept as stored)",
            DataQualityWarning,
            stacklevel=4,
        )
    time = table.analogs.time

    def series(values, labels, unit, what):
        return TimeSeries(time, values, labels, unit, frame="lab", name=f"{name} {what}")

    plate = ForcePlate(
        name=name,
        plate_type=ptype,
        corners=corners,
        origin=loads.origin,
        force=series(loads.force, ("Fx", "Fy", "Fz"), "N", "force"),
        moment=series(loads.moment, ("Mx", "My", "Mz"), "N*m", "moment"),
        cop=series(loads.cop, ("COPx", "COPy", "COPz"), "m", "COP"),
        free_moment=series(loads.free_moment[:, None], ("Tz",), "N*m", "free moment"),
        threshold=cop_threshold,
    )
    return plate, [table.labels[i] for i in idx]


def _plate_unit_factor(unit: str, kind: str, length_factor: float) -> tuple[float, bool]:
    """Factor to N or N·m for a force-plate channel, and whether the unit justified it.

    N and N·(POINT unit) when the unit says nothing (V or empty), as the C3D guide prescribes
    for type-2 and type-3 channels; the same for any other unit (unknown, or of another kind),
    with ``False`` so that the caller warns instead of guessing silently."""
    conv = si_factor(unit) if unit.strip() else None
    if conv is not None and conv[2] == kind:
        return conv[0], True
    says_nothing = not unit.strip() or (conv is not None and conv[2] == "voltage")
    return (1.0 if kind == "force" else length_factor), says_nothing


def _select_emg(path: Path, analogs: TimeSeries | None, emg_labels, plate_channels: set[str]):
    if emg_labels is not None:
        if not emg_labels:
            return None
        available = analogs.labels if analogs is not None else ()
        for lab in emg_labels:
            if lab not in available:
                raise ChannelError(
                    f"{path}: EMG channel {lab!r} is not an analog channel of this file (it has "
                    f"{len(available)}: {', '.join(available[:20])}{', ...' if len(available) > 20 else ''})"
                )
            if analogs.unit(lab) != "V":
                raise ChannelError(
                    f"{path}: EMG channel {lab!r} has unit {analogs.unit(lab)!r}; expected a voltage (V, mV, uV)"
                )
        return analogs.select(emg_labels).with_values(analogs.select(emg_labels).values, name="emg")
    if analogs is None:
        return None
    chosen = [
        lab for lab, unit in zip(analogs.labels, analogs.units)
        if unit == "V" and lab not in plate_channels and looks_like_emg(lab)
    ]
    if not chosen:
        return None
    sel = analogs.select(chosen)
    return sel.with_values(sel.values, name="emg")


def _read_events(path: Path, params: dict) -> Events:
    used = _first_number(params, "EVENT", "USED")
    labels_all = _strings(params, "EVENT", "LABELS")
    if used is not None and not (np.isfinite(used) and 0 <= used == int(used)):
        raise InputFileError(path, f"EVENT:USED is {used:g}; expected a number of events >= 0")
    n = int(used) if used else 0
    if n != len([x for x in labels_all if x]) and labels_all and any(labels_all):
        raise InputFileError(path, f"EVENT:USED is {n} but EVENT:LABELS names {len([x for x in labels_all if x])} "
                                   "event(s)")
    if n == 0:
        return Events()
    times = _numbers(params, "EVENT", "TIMES")
    if times is None:
        raise InputFileError(path, f"EVENT:USED is {n} but EVENT:TIMES is missing")
    times = times.reshape(2, -1) if times.ndim == 1 and times.size == 2 * n else times
    if times.ndim == 2 and times.shape[0] == 2:
        seconds = 60.0 * times[0] + times[1]  # C3D stores (minutes, seconds)
    else:
        seconds = times.ravel()
    if not np.all(np.isfinite(seconds[:n])) or np.abs(seconds[:n]).max(initial=0.0) > MAX_ABS_TIME:
        k = int(np.flatnonzero(~np.isfinite(seconds[:n]) | (np.abs(seconds[:n]) > MAX_ABS_TIME))[0])
        raise InputFileError(path, f"EVENT:TIMES entry {k + 1} is {float(seconds[k])!r} s")
    labels = _strings(params, "EVENT", "LABELS")
    contexts = _strings(params, "EVENT", "CONTEXTS")
    if seconds.size < n or len(labels) < n:
        raise InputFileError(
            path, f"EVENT:USED is {n} but EVENT:TIMES has {seconds.size} and EVENT:LABELS {len(labels)} entries"
        )
    contexts = (contexts + ["General"] * n)[:n]
    return Events(seconds[:n], labels[:n], [c or "General" for c in contexts], ("c3d",) * n)


def _read_subject(path: Path, params: dict) -> Subject:
    names = _strings(params, "SUBJECTS", "NAMES")
    name = names[0] if names else ""
    mass = None
    for group, pname in _MASS_PARAMETERS:
        value = _first_number(params, group, pname)
        if value is not None and value > 0:
            if not (np.isfinite(value) and value <= 1000.0):
                raise InputFileError(path, f"{group}:{pname} gives a body mass of {value:g} kg")
            mass = value
            break
    return Subject(name=name, mass=mass)
