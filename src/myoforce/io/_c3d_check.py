"""What a C3D file must satisfy before ezc3d reads it.

ezc3d trusts the file: a corrupt parameter record can crash the interpreter (a character parameter
with 0 dimensions, a POINT:USED without a value), and a count it takes from the parameters
(POINT:FRAMES, POINT:USED, ANALOG:USED, ANALOG:RATE / POINT:RATE) sizes its allocations without
looking at the file size. This module reads the header and the parameter section itself (both
are bounded: 512 bytes and at most 255 blocks of 512 bytes), decodes the parameters ezc3d relies
on, and refuses the file unless the data section ezc3d will read, computed the way ezc3d computes
it, fits in the file (C3D User Guide, "The parameter section"; ezc3d ``c3d::updateHeader``).
"""

from __future__ import annotations

import math
import os
import struct
from dataclasses import dataclass
from pathlib import Path

from ..data.limits import MAX_ABS_TIME, MAX_DURATION, MAX_SAMPLES, check_rate
from ..errors import InputFileError
from .files import MAX_C3D_BYTES, check_input_file

__all__ = ["Parameter", "Layout", "check_signature", "read_parameters", "check_layout"]

#: most analog samples per point frame (ANALOG:RATE / POINT:RATE)
MAX_ANALOG_PER_FRAME = 1000
#: most frames of a file with neither points nor analog channels (nothing bounds them by size)
MAX_EMPTY_FRAMES = 100_000
#: string parameters whose text myoforce uses (labels, units): no control characters allowed
_TEXT_PARAMETERS = {
    ("POINT", "LABELS"), ("POINT", "UNITS"), ("ANALOG", "LABELS"), ("ANALOG", "UNITS"),
    ("EVENT", "LABELS"), ("EVENT", "CONTEXTS"), ("SUBJECTS", "NAMES"), ("POINT", "TYPE_GROUPS"),
}
#: numeric parameters ezc3d reads as value [0]: they must hold one
_SCALAR_PARAMETERS = (("POINT", "USED"), ("POINT", "FRAMES"), ("POINT", "RATE"), ("POINT", "SCALE"),
                      ("POINT", "DATA_START"), ("ANALOG", "USED"), ("ANALOG", "RATE"), ("ANALOG", "GEN_SCALE"),
                      ("FORCE_PLATFORM", "USED"), ("ROTATION", "USED"), ("ROTATION", "DATA_START"),
                      ("ROTATION", "RATIO"), ("ROTATION", "RATE"))


@dataclass(frozen=True)
class Parameter:
    """One decoded parameter record."""

    group: str
    name: str
    type: int                # -1 char, 1 int8, 2 int16, 4 float
    dims: tuple[int, ...]
    values: tuple            # numbers (numeric types) or strings (char: one per column of dims[1:])
    byte: int                # file offset of the record

    @property
    def key(self) -> str:
        return f"{self.group}:{self.name}"


@dataclass(frozen=True)
class Layout:
    """The data section as ezc3d will read it."""

    processor: int
    float_data: bool
    n_points: int
    n_analogs: int
    analog_per_frame: int
    first_frame: int         # header word 4, 1-based
    n_frames: int
    point_rate: float
    data_start: int          # 1-based block
    frame_bytes: int


def _endian(processor: int) -> str:
    return ">" if processor == 86 else "<"


def _float(raw: bytes, processor: int) -> float:
    """A 4-byte float of the file's processor type, as ezc3d decodes it (DEC: words swapped and
    the exponent byte decremented)."""
    if processor == 85:
        b = bytearray([raw[2], raw[3], raw[0], raw[1]])
        if raw[1] != 0:
            b[3] = (raw[1] - 1) & 0xFF
        return struct.unpack("<f", bytes(b))[0]
    return struct.unpack(_endian(processor) + "f", raw)[0]


def check_signature(path: Path) -> bytes:
    """Return the 512-byte header block after checking the C3D signature; raise InputFileError.

    A C3D file starts with a byte giving the first parameter block and the byte 0x50 (80). The
    file must be a regular file of at most :data:`myoforce.io.files.MAX_C3D_BYTES`.
    """
    _, size = check_input_file(path, "C3D file", max_bytes=MAX_C3D_BYTES)
    if size == 0:
        raise InputFileError(path, "is empty (0 bytes); expected a C3D file")
    try:
        with open(path, "rb") as fh:
            header = fh.read(512)
    except OSError as exc:
        raise InputFileError(path, f"cannot be read ({exc.strerror or exc})") from None
    if len(header) < 512:
        raise InputFileError(
            path, f"is {size} bytes long, shorter than the 512-byte C3D header: truncated or not a C3D file"
        )
    if header[1] != 0x50:
        raise InputFileError(
            path,
            f"is not a C3D file: byte 2 is 0x{header[1]:02x}, a C3D header has 0x50 there "
            f"(file starts with {header[:16]!r})",
        )
    return header


def _section(path: Path, header: bytes) -> tuple[bytes, int, int]:
    """(parameter section bytes, its file offset, processor type)."""
    size = os.stat(path).st_size
    start = 512 * (header[0] - 1)
    if header[0] < 2 or start + 4 > size:
        raise InputFileError(path, f"header points to parameter block {header[0]}, beyond the end of the file")
    with open(path, "rb") as fh:
        fh.seek(start)
        head = fh.read(4)
        n_blocks, processor = head[2], head[3]
        if processor not in (84, 85, 86):
            raise InputFileError(
                path, f"has processor type {processor} in its parameter section; expected 84 (Intel), 85 (DEC) or 86 (MIPS)"
            )
        end = start + 512 * n_blocks
        if n_blocks == 0 or end > size:
            raise InputFileError(
                path,
                f"is truncated inside the parameter section ({n_blocks} blocks of 512 bytes announced, "
                f"file has {size} bytes)",
            )
        fh.seek(start)
        section = fh.read(end - start)
    return section, start, processor


def _decode(path, where, name, dtype, dims, data: bytes, processor: int) -> tuple:
    n = math.prod(dims) if dims else 1
    if dtype == -1:
        if not dims:
            raise InputFileError(path, f"has a corrupt parameter section: {where} {name} is a character "
                                       "parameter with 0 dimensions, which ezc3d cannot read")
        width = dims[0]
        count = math.prod(dims[1:]) if len(dims) > 1 else 1
        return tuple(data[k * width:(k + 1) * width].decode("latin-1") for k in range(count)) if width else ()
    if dtype == 1:
        return struct.unpack(f"{n}b", data[:n])
    if dtype == 2:
        return struct.unpack(f"{_endian(processor)}{n}h", data[:2 * n])
    return tuple(_float(data[4 * k:4 * k + 4], processor) for k in range(n))


def read_parameters(path: Path, header: bytes) -> tuple[dict[tuple[str, str], Parameter], int]:
    """Walk and decode the parameter records; raise InputFileError on any inconsistency.

    The structure checked (C3D User Guide): a 4-byte block header (number of parameter blocks,
    processor type 84/85/86), then records of ``name length (int8, < 0 when locked), group id
    (int8, < 0 for a group), name, offset to the next record (int16)`` followed, for a parameter,
    by ``type (-1, 1, 2, 4), number of dimensions (<= 7), dimensions, data, description length,
    description``. Every record must fit in the section and belong to an existing group.

    Returns
    -------
    parameters : dict
        ``(GROUP, NAME) -> Parameter`` (names upper-case, as ezc3d matches them).
    processor : int
    """
    section, start, processor = _section(path, header)
    endian = _endian(processor)
    pos = 4
    n_records = 0
    groups: dict[int, str] = {}
    pending: list[tuple[int, str, int, tuple[int, ...], bytes, int, str]] = []
    while pos + 2 <= len(section):
        name_len = abs(struct.unpack("b", section[pos:pos + 1])[0])
        if name_len == 0:
            break
        group_id = struct.unpack("b", section[pos + 1:pos + 2])[0]
        raw_name = section[pos + 2:pos + 2 + name_len]
        where = f"parameter record {n_records + 1} (byte {start + pos})"
        if group_id == 0 or len(raw_name) < name_len or not all(32 < c < 127 for c in raw_name):
            raise InputFileError(path, f"has a corrupt parameter section: {where} has an invalid name {raw_name!r}")
        name = raw_name.decode("ascii")
        pos_offset = pos + 2 + name_len
        if pos_offset + 2 > len(section):
            raise InputFileError(path, f"has a corrupt parameter section: {where} runs past its end")
        offset = struct.unpack(endian + "h", section[pos_offset:pos_offset + 2])[0]
        nxt = pos_offset + offset if offset else len(section)
        if offset < 0 or (offset and nxt <= pos_offset) or nxt > len(section):
            raise InputFileError(path, f"has a corrupt parameter section: {where} points to byte {start + nxt}")
        body = pos_offset + 2
        if group_id < 0:
            if body + 1 > nxt:
                raise InputFileError(path, f"has a corrupt parameter section: {where} is too short")
            data_end = body - 1
            desc_len = section[body]
            groups.setdefault(-group_id, name.upper())
        else:
            if body + 2 > nxt:
                raise InputFileError(path, f"has a corrupt parameter section: {where} is too short")
            dtype = struct.unpack("b", section[body:body + 1])[0]
            n_dims = section[body + 1]
            if dtype not in (-1, 1, 2, 4) or n_dims > 7:
                raise InputFileError(
                    path, f"has a corrupt parameter section: {where} {name!r} has type {dtype}, {n_dims} dimensions"
                )
            dims = tuple(section[body + 2:body + 2 + n_dims])
            n_values = math.prod(dims) if dims else 1
            data_start = body + 2 + n_dims
            data_end = data_start + abs(dtype) * n_values
            if len(dims) < n_dims or data_end + 1 > nxt:
                raise InputFileError(
                    path, f"has a corrupt parameter section: the data of {where} {name!r} overrun the record"
                )
            desc_len = section[data_end]
            pending.append((group_id, name.upper(), dtype, dims, section[data_start:data_end], start + pos, where))
        if data_end + 1 + desc_len > nxt:
            raise InputFileError(path, f"has a corrupt parameter section: the description of {where} overruns the record")
        n_records += 1
        if offset == 0:
            break
        pos = nxt
    if n_records == 0:
        raise InputFileError(path, "has an empty parameter section")
    params: dict[tuple[str, str], Parameter] = {}
    for group_id, name, dtype, dims, data, byte, where in pending:
        if group_id not in groups:
            raise InputFileError(
                path, f"has a corrupt parameter section: {where} {name!r} belongs to group {group_id}, which does not exist"
            )
        group = groups[group_id]
        values = _decode(path, where, f"{group}:{name}", dtype, dims, data, processor)
        params.setdefault((group, name), Parameter(group, name, dtype, dims, values, byte))
    _check_values(path, params)
    return params, processor


def _check_values(path: Path, params: dict) -> None:
    for key in _SCALAR_PARAMETERS:
        p = params.get(key)
        if p is None:
            continue
        if p.type == -1:
            raise InputFileError(path, f"parameter {p.key} is a character parameter; expected a number")
        if not p.values:
            raise InputFileError(path, f"parameter {p.key} holds no value (dimensions {list(p.dims)})")
        if p.type == 4 and not math.isfinite(p.values[0]):
            raise InputFileError(path, f"parameter {p.key} is {p.values[0]!r}")
    for (group, name), p in params.items():
        base = name.rstrip("0123456789")
        if p.type == -1 and (group, base) in _TEXT_PARAMETERS:
            for k, text in enumerate(p.values):
                bad = [c for c in text if 0 < ord(c) < 32 or 127 <= ord(c) < 160]
                if bad:
                    raise InputFileError(path, f"parameter {p.key} entry {k + 1} ({text.strip()!r}) holds the control "
                                               f"character {bad[0]!r} (corrupt parameter section?)")


def _first(params, group, name, default=None):
    p = params.get((group, name))
    return p.values[0] if p is not None and p.values else default


def _frames_parameter(params) -> int | None:
    """POINT:FRAMES as ezc3d reads it (an int16 below 0 means a count above 32767; a float holds
    counts above 65535); None when it is not a whole number >= 0."""
    p = params.get(("POINT", "FRAMES"))
    if p is None or not p.values:
        return 0
    v = p.values[0]
    if p.type == 4:
        return int(v) if math.isfinite(v) and 0 <= v < 1e9 and v == int(v) else None
    return int(v) & 0xFFFF if v < 0 else int(v)


def check_layout(path: Path, header: bytes, params: dict, processor: int) -> Layout:
    """The data section ezc3d will read, after checking it against the header and the file size.

    Raises
    ------
    InputFileError
        Header and parameters disagree on the data format (float or integer), the first frame,
        the data start or the number of analog samples per frame; a count or rate is out of range
        (negative POINT:USED, POINT:RATE 1e-40 Hz, ANALOG:RATE not a whole multiple of
        POINT:RATE); the file is shorter than the data these announce.
    """
    size = os.stat(path).st_size
    endian = _endian(processor)
    hdr_points, hdr_analog, first, last = struct.unpack(endian + "HHHH", header[2:10])
    hdr_scale = _float(header[12:16], processor)
    hdr_start = struct.unpack(endian + "H", header[16:18])[0]
    hdr_rate = _float(header[20:24], processor)

    n_points = int(_first(params, "POINT", "USED", hdr_points))
    n_analogs = int(_first(params, "ANALOG", "USED", 0))
    if n_points < 0 or n_analogs < 0:
        raise InputFileError(path, f"POINT:USED is {n_points} and ANALOG:USED {n_analogs}; counts must be >= 0")
    if n_points != hdr_points:
        raise InputFileError(path, f"header word 2 gives {hdr_points} points, POINT:USED {n_points}")
    if not (math.isfinite(hdr_scale) and hdr_scale != 0):
        raise InputFileError(path, f"header scale factor (words 7-8) is {hdr_scale!r}; expected a non-zero number "
                                   "(< 0: float data, > 0: integer data)")
    scale = _first(params, "POINT", "SCALE", hdr_scale)
    if not (math.isfinite(scale) and 1e-12 <= abs(scale) <= 1e12):
        raise InputFileError(path, f"POINT:SCALE is {scale!r}; expected a non-zero scale factor between 1e-12 and 1e12 "
                                   "in magnitude")
    if (scale < 0) != (hdr_scale < 0):
        raise InputFileError(path, f"header scale factor {hdr_scale:.6g} and POINT:SCALE {scale:.6g} disagree on the "
                                   "data format (negative: float data, positive: integer data)")
    float_data = hdr_scale < 0

    rate = _first(params, "POINT", "RATE", hdr_rate)
    if n_points or n_analogs:
        rate = check_rate(rate, path, "POINT:RATE")
    analog_per_frame = 0
    if n_analogs:
        a_rate = check_rate(_first(params, "ANALOG", "RATE", None) or 0.0, path, "ANALOG:RATE")
        ratio = a_rate / rate
        analog_per_frame = int(round(ratio))
        if analog_per_frame < 1 or abs(ratio - analog_per_frame) > 1e-3 * max(ratio, 1.0):
            raise InputFileError(path, f"ANALOG:RATE {a_rate:.6g} Hz / POINT:RATE {rate:.6g} Hz = {ratio:.6g} is not a "
                                       "whole number of analog samples per frame")
        if analog_per_frame > MAX_ANALOG_PER_FRAME:
            raise InputFileError(path, f"ANALOG:RATE / POINT:RATE = {analog_per_frame} analog samples per frame, more than "
                                       f"{MAX_ANALOG_PER_FRAME}")
        if hdr_analog != n_analogs * analog_per_frame:
            raise InputFileError(path, f"header word 3 gives {hdr_analog} analog samples per frame, ANALOG:USED x "
                                       f"(ANALOG:RATE / POINT:RATE) = {n_analogs} x {analog_per_frame}")
        _check_analog_scales(path, params, n_analogs)

    # frames: POINT:FRAMES overrides the header's last frame in ezc3d (when not 0)
    frames_param = _frames_parameter(params)
    if frames_param is None:
        raise InputFileError(path, f"POINT:FRAMES is {_first(params, 'POINT', 'FRAMES')!r}; expected a whole number")
    if last != 65535 and last < first:
        raise InputFileError(path, f"header first frame {first} is after its last frame {last} (words 4-5)")
    n_header = last - first + 1 if last >= first else 0
    if frames_param and last != 65535 and frames_param != n_header:
        raise InputFileError(path, f"POINT:FRAMES is {frames_param} but the header spans frames {first}-{last} "
                                   f"({n_header} frames)")
    n_frames = frames_param or n_header
    for name, word in (("ACTUAL_START_FIELD", first), ("ACTUAL_END_FIELD", last)):
        actual = params.get(("TRIAL", name))
        if actual is not None and actual.type == 2 and len(actual.values) >= 2 and word != 65535:
            field_value = (actual.values[0] & 0xFFFF) + 65536 * (actual.values[1] & 0xFFFF)
            if field_value and field_value != word:
                raise InputFileError(path, f"header {'first' if name.endswith('START_FIELD') else 'last'} frame "
                                           f"{word} disagrees with TRIAL:{name} {field_value}")
    if rate:
        if n_frames / rate > MAX_DURATION or first / rate > MAX_ABS_TIME:
            raise InputFileError(path, f"{n_frames} frames from frame {first} at {rate:.6g} Hz span more than the "
                                       f"{MAX_DURATION:g} s limit")
    if n_frames > MAX_SAMPLES:
        raise InputFileError(path, f"announces {n_frames} frames, more than {MAX_SAMPLES}")

    # data start: header word 9 and POINT:DATA_START
    data_start = int(_first(params, "POINT", "DATA_START", hdr_start))
    if data_start < 0:
        data_start &= 0xFFFF
    if (n_points or n_analogs) and hdr_start == 0:  # ezc3d reads the data from the header's block
        raise InputFileError(path, "header data start block (word 9) is 0; expected the block after the parameter "
                                   "section")
    if hdr_start and data_start != hdr_start:
        raise InputFileError(path, f"header data start block {hdr_start} disagrees with POINT:DATA_START {data_start}")
    param_end_block = header[0] + _param_blocks(path, header)
    if (n_points or n_analogs) and data_start < param_end_block:
        raise InputFileError(path, f"POINT:DATA_START is block {data_start}, inside the header or parameter section "
                                   f"(which ends before block {param_end_block})")
    frame_bytes = (4 * n_points + n_analogs * analog_per_frame) * (4 if float_data else 2)
    if frame_bytes == 0 and n_frames > MAX_EMPTY_FRAMES:
        raise InputFileError(path, f"announces {n_frames} frames of no points and no analog channels")
    need = 512 * (data_start - 1) + n_frames * frame_bytes
    if frame_bytes and size < need:
        n_complete = max(size - 512 * (data_start - 1), 0) // frame_bytes
        raise InputFileError(
            path,
            f"is truncated: its header promises {n_frames} frames ({need} bytes) but the file has "
            f"{size} bytes, {n_complete} complete frames",
        )
    _check_rotations(path, params, n_frames, size, processor)
    return Layout(processor, float_data, n_points, n_analogs, analog_per_frame, first, n_frames,
                  float(rate or 0.0), data_start, frame_bytes)


def _param_blocks(path: Path, header: bytes) -> int:
    with open(path, "rb") as fh:
        fh.seek(512 * (header[0] - 1) + 2)
        return fh.read(1)[0]


def _check_analog_scales(path: Path, params: dict, n_analogs: int) -> None:
    """ANALOG:SCALE (and OFFSET when present) for every channel, finite and SCALE non-zero."""
    scales = []
    for suffix in ("", *(str(k) for k in range(2, 100))):
        p = params.get(("ANALOG", "SCALE" + suffix))
        if p is None:
            break
        scales.extend(p.values)
    if len(scales) < n_analogs:
        raise InputFileError(path, f"ANALOG:SCALE has {len(scales)} values for ANALOG:USED = {n_analogs} channels")
    for k, s in enumerate(scales[:n_analogs]):
        if not (isinstance(s, (int, float)) and math.isfinite(s) and 1e-12 <= abs(s) <= 1e12):
            raise InputFileError(path, f"ANALOG:SCALE of channel {k + 1} is {s!r}; expected a finite factor between "
                                       "1e-12 and 1e12 in magnitude")
    offsets = params.get(("ANALOG", "OFFSET"))
    if offsets is not None and offsets.values and len(offsets.values) < n_analogs:
        # ezc3d continues OFFSET with OFFSET2 ...; count those too
        total = sum(len(params[("ANALOG", "OFFSET" + s)].values)
                    for s in ("", *(str(k) for k in range(2, 100))) if ("ANALOG", "OFFSET" + s) in params)
        if total < n_analogs:
            raise InputFileError(path, f"ANALOG:OFFSET has {total} values for ANALOG:USED = {n_analogs} channels")
    gen = _first(params, "ANALOG", "GEN_SCALE", 1.0)
    if not (math.isfinite(gen) and 1e-12 <= abs(gen) <= 1e12):
        raise InputFileError(path, f"ANALOG:GEN_SCALE is {gen!r}; expected a finite factor between 1e-12 and 1e12 "
                                   "in magnitude")


def _check_rotations(path: Path, params: dict, n_frames: int, size: int, processor: int) -> None:
    """The ROTATION group (ezc3d reads 4x4 matrices + reliability per rotation and subframe)."""
    used = _first(params, "ROTATION", "USED")
    if used is None:
        return
    used = int(used)
    if used < 0:
        raise InputFileError(path, f"ROTATION:USED is {used}; expected >= 0")
    if used == 0:
        return
    ratio = _first(params, "ROTATION", "RATIO", 1)
    if not (isinstance(ratio, (int, float)) and math.isfinite(ratio) and 1 <= ratio <= MAX_ANALOG_PER_FRAME):
        raise InputFileError(path, f"ROTATION:RATIO is {ratio!r}")
    start = int(_first(params, "ROTATION", "DATA_START", 0)) & 0xFFFF
    need = 512 * (start - 1) + n_frames * int(ratio) * used * 17 * 4
    if start < 2 or size < need:
        raise InputFileError(path, f"ROTATION data ({used} rotations from block {start}) run past the end of the file")
