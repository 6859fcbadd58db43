"""Mutation operators of the input fuzz harness (``benchmarks/fuzz_inputs.py``).

Each operator takes a random generator and the bytes of a valid input file and returns the
mutated bytes and a one-line description, or ``None`` when it does not apply to that file. The
special inputs (a FIFO, a link to /dev/zero, a folder) replace the file itself and are made by
:func:`make_special`. Operators are grouped by file kind: ``text`` tables (.sto/.mot/.trc/.csv),
``c3d``, ``xml`` (.osim and OpenSim setup files) and ``json``; ``any`` operators apply to all.

The classes are those of issue 12: truncations, byte flips in the C3D header, parameter and data
sections, wrong dimension fields, header counts, NaN/inf/1e308 cells, duplicate labels,
non-monotonic time, FIFOs and /dev/zero behind a file name, deeply nested and entity-laden XML.
"""

from __future__ import annotations

import math
import os
import re
import struct

__all__ = ["MUTATIONS", "SPECIAL", "kind_of", "mutate", "make_special", "METADATA_MUTATIONS"]

BAD_CELLS = ["nan", "NaN", "-nan", "inf", "-inf", "Infinity", "1e308", "-1e308", "1e300", "1e309", "abc", "",
             "0x10", "1,5", "--1", "1e-320", "9" * 400]
BAD_COUNTS = ["inf", "nan", "-inf", "abc", "-1", "1e308", "", "0", "1e12", "3.5", "99999999999"]
BAD_RATES = ["nan", "inf", "abc", "0", "-1", "1e-40", "1e40", "1e308", ""]
CONTROL = ["\x01", "\x1c", "\x1f", "\x7f", "\x0b", "\x00"]

SPECIAL = ("fifo", "devzero_link", "directory", "empty", "dangling_link")


def kind_of(name: str) -> str:
    ext = os.path.splitext(name)[1].lower()
    if ext in (".sto", ".mot", ".trc", ".csv"):
        return "text"
    if ext == ".c3d":
        return "c3d"
    if ext in (".osim", ".xml"):
        return "xml"
    if ext == ".json":
        return "json"
    return "any"


# --------------------------------------------------------------------------- any file
def m_truncate(rng, data: bytes, name: str):
    if len(data) < 2:
        return None
    cut = rng.choice([0, 1, len(data) // 2, rng.randrange(1, len(data)), len(data) - 1, 511, 512, 513, 1024])
    cut = max(0, min(cut, len(data) - 1))
    return data[:cut], f"truncated to {cut} of {len(data)} bytes"


def m_garbage(rng, data: bytes, name: str):
    n = rng.choice([1, 16, 600, 4096])
    blob = bytes(rng.randrange(256) for _ in range(n))
    return blob, f"random garbage {n} bytes"


def m_text_garbage(rng, data: bytes, name: str):
    words = ["hello", "time", "endheader", "<", ">", "=", "\t", "\n", "1", "nan", "PathFileType", "<OpenSimDocument>"]
    text = "".join(rng.choice(words) for _ in range(rng.choice([5, 50, 500])))
    return text.encode(), "random text"


def m_byte_flips(rng, data: bytes, name: str):
    if not data:
        return None
    buf = bytearray(data)
    n = rng.choice([1, 4, 32])
    for _ in range(n):
        buf[rng.randrange(len(buf))] = rng.randrange(256)
    return bytes(buf), f"{n} random byte flip(s)"


def m_nul_bytes(rng, data: bytes, name: str):
    if not data:
        return None
    k = rng.randrange(len(data))
    return data[:k] + b"\x00" * 8 + data[k:], f"8 NUL bytes inserted at byte {k}"


# --------------------------------------------------------------------------- text tables
def _text_layout(text: str, name: str):
    """(lines, header_lines, first data line index, separator) of a .sto/.mot/.trc/.csv."""
    lines = text.split("\n")
    ext = os.path.splitext(name)[1].lower()
    if ext == ".trc":
        first = 5
        while first < len(lines) and not lines[first].strip():
            first += 1
        return lines, list(range(0, 5)), first, "\t", 3
    if ext == ".csv":
        return lines, [0, 1], 2, ",", 0
    end = next((i for i, ln in enumerate(lines) if ln.strip().lower() == "endheader"), None)
    if end is None:
        return None
    return lines, list(range(0, end + 1)), end + 2, "\t", end + 1


def _data_rows(lines, first):
    return [i for i in range(first, len(lines)) if lines[i].strip()]


def _text_op(fn):
    def op(rng, data: bytes, name: str):
        text = data.decode("utf-8", errors="replace")
        layout = _text_layout(text, name)
        if layout is None:
            return None
        out = fn(rng, *layout, name=name)
        if out is None:
            return None
        lines, desc = out
        return "\n".join(lines).encode("utf-8"), desc
    op.__name__ = fn.__name__
    return op


def _split(line, sep):
    return line.split(sep) if sep == "," or "\t" in line else line.split()


@_text_op
def t_cell_bad(rng, lines, header, first, sep, labels_at, name):
    rows = _data_rows(lines, first)
    if not rows:
        return None
    i = rng.choice(rows)
    cells = _split(lines[i], sep)
    start = 2 if name.lower().endswith(".trc") else 0
    if len(cells) <= start:
        return None
    j = rng.randrange(start, len(cells))
    value = rng.choice(BAD_CELLS)
    cells[j] = value
    lines[i] = sep.join(cells)
    return lines, f"line {i + 1} cell {j} = {value[:20]!r}"


@_text_op
def t_col_extreme(rng, lines, header, first, sep, labels_at, name):
    rows = _data_rows(lines, first)
    if not rows:
        return None
    start = 2 if name.lower().endswith(".trc") else 1
    n = len(_split(lines[rows[0]], sep))
    if n <= start:
        return None
    j = rng.randrange(start, n)
    value = rng.choice(["1e308", "nan", "inf", "1e300", "-1e300", "0", "1e20"])
    for i in rows:
        cells = _split(lines[i], sep)
        if j < len(cells):
            cells[j] = value
            lines[i] = sep.join(cells)
    return lines, f"column {j} all = {value!r}"


def _time_col(name):
    return 1 if name.lower().endswith(".trc") else 0


@_text_op
def t_time(rng, lines, header, first, sep, labels_at, name):
    rows = _data_rows(lines, first)
    if len(rows) < 3:
        return None
    c = _time_col(name)
    kind = rng.choice(["huge_last", "huge_mid", "swap", "duplicate", "nan", "reverse", "scale_tiny", "scale_huge",
                       "negative", "first_last_swap", "tiny_step", "gap"])
    cells = [_split(lines[i], sep) for i in rows]
    try:
        times = [float(x[c]) for x in cells]
    except (ValueError, IndexError):
        return None
    k = rng.randrange(1, len(rows) - 1)
    if kind == "huge_last":
        times[-1] = rng.choice([1e308, 1e30, 1e12, 1e6])
    elif kind == "huge_mid":
        times[k] = 1e308
    elif kind == "swap":
        times[k], times[k + 1] = times[k + 1], times[k]
    elif kind == "duplicate":
        times[k] = times[k - 1]
    elif kind == "nan":
        times[k] = float("nan")
    elif kind == "reverse":
        times = times[::-1]
    elif kind == "scale_tiny":
        times = [t * 1e-40 for t in times]
    elif kind == "scale_huge":
        times = [t * 1e40 for t in times]
    elif kind == "negative":
        times = [t - 1e9 for t in times]
    elif kind == "first_last_swap":
        times[0], times[-1] = times[-1], times[0]
    elif kind == "tiny_step":
        times[k] = times[k - 1] + 1e-12
    elif kind == "gap":
        for q in range(k, len(times)):
            times[q] += 1e5
    for i, x, t in zip(rows, cells, times):
        x[c] = repr(t)
        lines[i] = sep.join(x)
    return lines, f"time {kind} at data row {k}"


@_text_op
def t_header_field(rng, lines, header, first, sep, labels_at, name):
    ext = os.path.splitext(name)[1].lower()
    if ext == ".trc":
        keys = lines[1].split("\t")
        vals = lines[2].split("\t")
        if not keys or len(vals) != len(keys):
            return None
        j = rng.randrange(len(keys))
        key = keys[j].strip()
        if key == "Units":
            value = rng.choice(["m" + rng.choice(CONTROL) + "m", rng.choice(CONTROL) + "mm", "furlong", "", "M", "mm "])
        elif "Rate" in key:
            value = rng.choice(BAD_RATES)
        else:
            value = rng.choice(BAD_COUNTS)
        vals[j] = value
        lines[2] = "\t".join(vals)
        return lines, f"header {key}={value!r}"
    if ext == ".csv":
        cells = lines[1].split(",")
        if len(cells) < 2:
            return None
        j = rng.randrange(len(cells))
        value = rng.choice(["mV" + rng.choice(CONTROL), rng.choice(CONTROL) + "V", "furlong", "", "ks", "nan"])
        cells[j] = value
        lines[1] = ",".join(cells)
        return lines, f"units row cell {j} = {value!r}"
    keyed = [i for i in header if "=" in lines[i]]
    choice = rng.random()
    if keyed and choice < 0.7:
        i = rng.choice(keyed)
        key = lines[i].split("=", 1)[0]
        if key.strip() == "inDegrees":
            value = rng.choice(["maybe", "", "yes", "no", "nan"])
        elif key.strip() == "units":
            value = "\t".join(rng.choice(["s", "N", "m\x1c", "deg", "furlong"]) for _ in range(5))
        else:
            value = rng.choice(BAD_COUNTS)
        lines[i] = f"{key}={value}"
        return lines, f"header {key.strip()}={value[:30]!r}"
    extra = rng.choice(["nRows=inf", "nColumns=1e308", "inDegrees=yes", "inDegrees=no", "nan=\x01",
                        "units=s\tm\x1c", "datarows nan", "range 0 1e308"])
    lines.insert(1, extra)
    return lines, f"header line {extra!r} inserted"


@_text_op
def t_labels(rng, lines, header, first, sep, labels_at, name):
    if labels_at >= len(lines):
        return None
    cells = lines[labels_at].split(sep if sep == "," else "\t")
    names = [k for k, x in enumerate(cells) if x.strip()]
    if len(names) < 3:
        return None
    kind = rng.choice(["duplicate", "drop", "control", "empty", "time_renamed"])
    a, b = rng.sample(names[1:], 2)
    if kind == "duplicate":
        cells[b] = cells[a]
    elif kind == "drop":
        del cells[b]
    elif kind == "control":
        cells[b] = cells[b] + rng.choice(CONTROL)
    elif kind == "empty":
        cells[b] = ""
    else:
        cells[names[0]] = "tiem"
    lines[labels_at] = (sep if sep == "," else "\t").join(cells)
    return lines, f"labels {kind} (column {b})"


@_text_op
def t_rows(rng, lines, header, first, sep, labels_at, name):
    rows = _data_rows(lines, first)
    if len(rows) < 3:
        return None
    kind = rng.choice(["drop_endheader", "extra_field", "missing_field", "duplicate_row", "delete_header_line",
                       "blank_row_fields"])
    i = rng.choice(rows)
    if kind == "drop_endheader":
        idx = [k for k in header if lines[k].strip().lower() == "endheader"]
        if not idx:
            return None
        del lines[idx[0]]
    elif kind == "extra_field":
        lines[i] = lines[i] + sep + "1.0"
    elif kind == "missing_field":
        cells = _split(lines[i], sep)
        lines[i] = sep.join(cells[:-1])
    elif kind == "duplicate_row":
        lines.insert(i, lines[i])
    elif kind == "delete_header_line":
        if len(header) < 2:
            return None
        del lines[rng.choice(header[:-1])]
    else:
        cells = _split(lines[i], sep)
        lines[i] = sep.join(cells[:2] + [""] * (len(cells) - 2))
    return lines, f"rows {kind} (line {i + 1})"


# --------------------------------------------------------------------------- C3D
def _c3d_params(data: bytes):
    """[(group, name, type byte offset, ndims, dims, data offset, type)] of the parameter section."""
    if len(data) < 516 or data[0] < 2:
        return None
    start = 512 * (data[0] - 1)
    if start + 4 > len(data):
        return None
    n_blocks, proc = data[start + 2], data[start + 3]
    endian = ">" if proc == 86 else "<"
    sec_end = min(len(data), start + 512 * n_blocks)
    pos = start + 4
    groups, out = {}, []
    while pos + 2 <= sec_end:
        nl = abs(struct.unpack("b", data[pos:pos + 1])[0])
        if nl == 0:
            break
        gid = struct.unpack("b", data[pos + 1:pos + 2])[0]
        nm = data[pos + 2:pos + 2 + nl].decode("latin-1")
        po = pos + 2 + nl
        if po + 2 > sec_end:
            break
        off = struct.unpack(endian + "h", data[po:po + 2])[0]
        body = po + 2
        if gid < 0:
            groups[-gid] = nm
        elif body + 2 <= sec_end:
            t = struct.unpack("b", data[body:body + 1])[0]
            nd = data[body + 1]
            dims = list(data[body + 2:body + 2 + nd])
            out.append([gid, nm, body, nd, dims, body + 2 + nd, t])
        if off <= 0:
            break
        pos = po + off
    return [(groups.get(g, "?"), n, b, nd, d, da, t) for g, n, b, nd, d, da, t in out], endian


IMPORTANT = {("POINT", "USED"), ("POINT", "SCALE"), ("POINT", "RATE"), ("POINT", "FRAMES"), ("POINT", "DATA_START"),
             ("POINT", "UNITS"), ("POINT", "LABELS"), ("ANALOG", "USED"), ("ANALOG", "RATE"), ("ANALOG", "SCALE"),
             ("ANALOG", "OFFSET"), ("ANALOG", "GEN_SCALE"), ("ANALOG", "UNITS"), ("ANALOG", "LABELS"),
             ("FORCE_PLATFORM", "USED"), ("FORCE_PLATFORM", "TYPE"), ("FORCE_PLATFORM", "CHANNEL"),
             ("FORCE_PLATFORM", "CORNERS"), ("FORCE_PLATFORM", "ORIGIN"), ("FORCE_PLATFORM", "CAL_MATRIX"),
             ("TRIAL", "ACTUAL_START_FIELD"), ("TRIAL", "ACTUAL_END_FIELD"), ("EVENT", "USED"), ("EVENT", "TIMES"),
             ("SUBJECTS", "NAMES"), ("EVENT", "LABELS")}


def _pick_param(rng, params, *, numeric=None, text=None):
    cand = [p for p in params if (numeric is None or (p[6] != -1) == numeric) and (text is None or (p[6] == -1) == text)]
    if not cand:
        return None
    imp = [p for p in cand if (p[0], p[1]) in IMPORTANT]
    return rng.choice(imp) if imp and rng.random() < 0.75 else rng.choice(cand)


def c_header_field(rng, data: bytes, name: str):
    if len(data) < 512:
        return None
    buf = bytearray(data)
    field = rng.choice(["n_points", "n_analog", "first", "last", "swap", "scale", "data_start", "rate", "param_block"])
    if field in ("n_points", "n_analog", "first", "last", "data_start"):
        word = {"n_points": 2, "n_analog": 4, "first": 6, "last": 8, "data_start": 16}[field]
        value = rng.choice([0, 1, 2, 255, 32767, 32768, 65535])
        buf[word:word + 2] = struct.pack("<H", value)
        desc = f"header {field} = {value}"
    elif field == "swap":
        buf[6:8], buf[8:10] = data[8:10], data[6:8]
        desc = "header first/last frame swapped"
    elif field == "scale":
        value = rng.choice([0.0, 1e-40, -1e-40, float("nan"), float("inf"), 1e30, -1e30, 1.0, -1.0])
        buf[12:16] = struct.pack("<f", value)
        desc = f"header scale = {value}"
    elif field == "rate":
        value = rng.choice([0.0, 1e-40, float("nan"), float("inf"), -100.0, 1e30])
        buf[20:24] = struct.pack("<f", value)
        desc = f"header rate = {value}"
    else:
        value = rng.choice([0, 1, 3, 200, 255])
        buf[0] = value
        desc = f"header parameter block = {value}"
    return bytes(buf), desc


def c_header_flip(rng, data: bytes, name: str):
    if len(data) < 512:
        return None
    buf = bytearray(data)
    k = rng.randrange(0, 512)
    buf[k] = rng.randrange(256)
    return bytes(buf), f"header byte {k} = {buf[k]}"


def _picked(rng, data: bytes, **kind):
    """One parameter of the file (mostly one myoforce relies on) and the file's endianness."""
    got = _c3d_params(data)
    if not got:
        return None, None
    return _pick_param(rng, got[0], **kind), got[1]


def c_param_dims(rng, data: bytes, name: str):
    p, _ = _picked(rng, data)
    if p is None:
        return None
    group, pname, body, nd, dims, dstart, t = p
    buf = bytearray(data)
    if nd == 0 or rng.random() < 0.5:
        value = rng.choice([0, 1, 2, 3, 7, 8, 255])
        buf[body + 1] = value
        return bytes(buf), f"{group}:{pname} ndims {nd} -> {value}"
    k = rng.randrange(nd)
    value = rng.choice([0, 1, 255])
    buf[body + 2 + k] = value
    return bytes(buf), f"{group}:{pname} dim {k} {dims[k]} -> {value}"


def c_param_type(rng, data: bytes, name: str):
    p, _ = _picked(rng, data)
    if p is None:
        return None
    buf = bytearray(data)
    value = rng.choice([-1, 1, 2, 4, 0, 3, 127, -128])
    buf[p[2]] = value & 0xFF
    return bytes(buf), f"{p[0]}:{p[1]} type {p[6]} -> {value}"


def c_param_value(rng, data: bytes, name: str):
    p, endian = _picked(rng, data, numeric=True)
    if p is None:
        return None
    group, pname, body, nd, dims, dstart, t = p
    n = math.prod(dims)
    if n == 0:
        return None
    k = rng.randrange(n) if rng.random() < 0.5 else 0
    buf = bytearray(data)
    if t == 4:
        value = rng.choice([0.0, 1e-40, -1e-40, float("nan"), float("inf"), -float("inf"), 1e30, -1.0, 1e38])
        buf[dstart + 4 * k:dstart + 4 * k + 4] = struct.pack(endian + "f", value)
    elif t == 2:
        value = rng.choice([-1, 0, 1, 32767, -32768, 9999])
        buf[dstart + 2 * k:dstart + 2 * k + 2] = struct.pack(endian + "h", value)
    elif t == 1:
        value = rng.choice([-1, 0, 127, -128])
        buf[dstart + k] = value & 0xFF
    else:
        return None
    return bytes(buf), f"{group}:{pname}[{k}] = {value}"


def c_param_string(rng, data: bytes, name: str):
    p, _ = _picked(rng, data, text=True)
    if p is None:
        return None
    group, pname, body, nd, dims, dstart, t = p
    if not dims or dims[0] == 0:
        return None
    width, count = dims[0], math.prod(dims[1:])
    if count == 0:
        return None
    buf = bytearray(data)
    kind = rng.choice(["control", "duplicate", "empty", "garbage"])
    k = rng.randrange(count)
    if kind == "control":
        buf[dstart + k * width + rng.randrange(width)] = ord(rng.choice(CONTROL))
    elif kind == "duplicate" and count > 1:
        j = (k + 1) % count
        buf[dstart + j * width:dstart + (j + 1) * width] = data[dstart + k * width:dstart + (k + 1) * width]
    elif kind == "empty":
        buf[dstart + k * width:dstart + (k + 1) * width] = b" " * width
    else:
        for q in range(width):
            buf[dstart + k * width + q] = rng.randrange(256)
    return bytes(buf), f"{group}:{pname} entry {k} {kind}"


def c_param_flips(rng, data: bytes, name: str):
    if len(data) < 1024 or data[0] < 2:
        return None
    start = 512 * (data[0] - 1)
    n_blocks = data[start + 2] if start + 3 < len(data) else 1
    end = min(len(data), start + 512 * max(n_blocks, 1))
    buf = bytearray(data)
    n = rng.choice([1, 2, 8, 64])
    for _ in range(n):
        buf[rng.randrange(start, end)] = rng.randrange(256)
    return bytes(buf), f"{n} byte flip(s) in the parameter section"


def c_data(rng, data: bytes, name: str):
    got = _c3d_params(data)
    if not got:
        return None
    start = next((struct.unpack(got[1] + "h", data[da:da + 2])[0] for g, n, b, nd, d, da, t in got[0]
                  if (g, n) == ("POINT", "DATA_START")), None)
    if not start or 512 * (start - 1) >= len(data) - 8:
        return None
    lo = 512 * (start - 1)
    buf = bytearray(data)
    kind = rng.choice(["flips", "floats"])
    if kind == "flips":
        for _ in range(rng.choice([1, 16, 256])):
            buf[rng.randrange(lo, len(buf))] = rng.randrange(256)
        return bytes(buf), "byte flips in the data section"
    value = rng.choice([float("nan"), float("inf"), 1e30, -1e38, 1e10])
    count = rng.choice([1, 10, 100])
    for _ in range(count):
        k = lo + 4 * rng.randrange((len(buf) - lo) // 4)
        buf[k:k + 4] = struct.pack("<f", value)
    return bytes(buf), f"{count} data floats = {value}"


def c_truncate_section(rng, data: bytes, name: str):
    if len(data) < 1024 or data[0] < 2:
        return None
    start = 512 * (data[0] - 1)
    where = rng.choice(["header", "params", "data_start", "data_end"])
    cut = {"header": rng.randrange(1, 512), "params": start + rng.randrange(4, 512),
           "data_start": min(len(data) - 1, start + 512 * max(1, data[start + 2]) + rng.randrange(0, 64)),
           "data_end": len(data) - rng.choice([1, 7, 100, 512, 5000])}[where]
    cut = max(1, min(cut, len(data) - 1))
    return data[:cut], f"truncated in the {where} at byte {cut}"


def c_processor(rng, data: bytes, name: str):
    if len(data) < 1024 or data[0] < 2:
        return None
    start = 512 * (data[0] - 1)
    buf = bytearray(data)
    which = rng.choice(["processor", "n_blocks"])
    if which == "processor":
        buf[start + 3] = rng.choice([0, 83, 85, 86, 255])
    else:
        buf[start + 2] = rng.choice([0, 1, 255])
    return bytes(buf), f"parameter {which} byte = {buf[start + 3 if which == 'processor' else start + 2]}"


# --------------------------------------------------------------------------- XML
def _xml_text(data):
    return data.decode("utf-8", errors="replace")


def x_deep(rng, data: bytes, name: str):
    text = _xml_text(data)
    m = re.search(r"<(?!\?|!)[A-Za-z][^>]*>", text)
    if not m:
        return None
    n = rng.choice([20_000, 200_000])
    nested = "<a>" * n + "</a>" * n
    return (text[:m.end()] + nested + text[m.end():]).encode(), f"{n} nested elements after the root tag"


def x_entities(rng, data: bytes, name: str):
    text = _xml_text(data)
    m = re.search(r"<(?!\?|!)[A-Za-z][^>]*>", text)
    if not m:
        return None
    kind = rng.choice(["billion_laughs", "external", "parameter"])
    if kind == "billion_laughs":
        dtd = "<!DOCTYPE r [<!ENTITY a0 'lol'>" + "".join(
            f"<!ENTITY a{k} '{('&a' + str(k - 1) + ';') * 10}'>" for k in range(1, 10)) + "]>"
        ref = "&a9;"
    elif kind == "external":
        dtd = "<!DOCTYPE r [<!ENTITY ext SYSTEM 'file:///etc/passwd'>]>"
        ref = "&ext;"
    else:
        dtd = "<!DOCTYPE r [<!ENTITY % p SYSTEM 'file:///dev/zero'> %p;]>"
        ref = ""
    decl_end = text.find("?>") + 2 if text.lstrip().startswith("<?xml") else 0
    body = text[decl_end:]
    m = re.search(r"<(?!\?|!)[A-Za-z][^>]*>", body)
    body = body[:m.end()] + f"<comment_x>{ref}</comment_x>" + body[m.end():]
    return (text[:decl_end] + dtd + body).encode(), f"DOCTYPE with {kind} entities"


TARGET_TAGS = ["optimal_fiber_length", "max_isometric_force", "tendon_slack_length", "pennation_angle_at_optimal",
               "max_contraction_velocity", "mass", "mass_center", "inertia", "location", "orientation", "axis",
               "weight", "optimal_force", "min_control", "max_control", "value", "time_range", "scales",
               "default_value", "range", "translation", "coefficients", "x", "y", "gravity", "radius"]


def x_number(rng, data: bytes, name: str):
    text = _xml_text(data)
    if rng.random() < 0.6:
        tag = rng.choice(TARGET_TAGS)
        hits = list(re.finditer(rf"<{tag}>([^<]*)</{tag}>", text))
    else:
        hits = [m for m in re.finditer(r"<(\w+)>\s*(-?[0-9.][0-9.eE+\- ]*)</\1>", text)]
        tag = None
    if not hits:
        return None
    m = rng.choice(hits)
    value = rng.choice(["inf", "Infinity", "nan", "1e308", "-1e308", "-1", "0", "abc", "", "1e-320", "-inf"])
    old = m.group(0)
    tagname = tag or m.group(1)
    tokens = m.group(m.lastindex).split()
    if len(tokens) > 1 and rng.random() < 0.5:
        tokens[rng.randrange(len(tokens))] = value
        new_text = " ".join(tokens)
    else:
        new_text = value
    new = f"<{tagname}>{new_text}</{tagname}>"
    return (text[:m.start()] + new + text[m.end():]).encode(), f"<{tagname}> at byte {m.start()} = {new_text[:40]!r}"


def x_structure(rng, data: bytes, name: str):
    text = _xml_text(data)
    kind = rng.choice(["duplicate_object", "delete_element", "rename_tag", "break_close", "empty_name",
                       "ref_devzero", "ref_missing", "strip_root"])
    if kind in ("duplicate_object", "delete_element", "empty_name"):
        objs = list(re.finditer(r'<(\w+) name="([^"]*)">.*?</\1>', text, flags=re.S))
        objs = [o for o in objs if len(o.group(0)) < 200_000]
        if not objs:
            return None
        o = rng.choice(objs)
        if kind == "duplicate_object":
            out = text[:o.end()] + "\n" + o.group(0) + text[o.end():]
        elif kind == "delete_element":
            out = text[:o.start()] + text[o.end():]
        else:
            out = text[:o.start()] + o.group(0).replace(f'name="{o.group(2)}"', 'name=""', 1) + text[o.end():]
        return out.encode(), f"{kind} <{o.group(1)} name={o.group(2)!r}>"
    if kind == "rename_tag":
        tags = list(re.finditer(r"<(\w+)>", text))
        if not tags:
            return None
        t = rng.choice(tags)
        tag = t.group(1)
        out = text.replace(f"<{tag}>", "<zz_renamed>").replace(f"</{tag}>", "</zz_renamed>")
        return out.encode(), f"tag <{tag}> renamed everywhere"
    if kind == "break_close":
        closes = list(re.finditer(r"</\w+>", text))
        if not closes:
            return None
        c = rng.choice(closes)
        return (text[:c.start()] + text[c.end():]).encode(), f"closing tag {c.group(0)} removed"
    if kind in ("ref_devzero", "ref_missing"):
        refs = list(re.finditer(r"<(datafile|marker_set_file|model_file|coordinate_file|marker_file|force_set_files|"
                                r"external_loads_file|mesh_file)>([^<]*)</\1>", text))
        if not refs:
            return None
        r = rng.choice(refs)
        target = "/dev/zero" if kind == "ref_devzero" else "no_such_file.mot"
        return (text[:r.start()] + f"<{r.group(1)}>{target}</{r.group(1)}>" + text[r.end():]).encode(), \
            f"<{r.group(1)}> -> {target}"
    return b"<OpenSimDocument/>", "root only"


# --------------------------------------------------------------------------- JSON
def j_value(rng, data: bytes, name: str):
    text = data.decode("utf-8", errors="replace")
    nums = list(re.finditer(r"(?<=[:\[,\s])-?\d+(\.\d+)?([eE][+-]?\d+)?(?=[,\]\s}])", text))
    if not nums:
        return None
    m = rng.choice(nums)
    value = rng.choice(["NaN", "Infinity", "-Infinity", "1e308", "-1", "0", "\"x\"", "null", "1e999"])
    return (text[:m.start()] + value + text[m.end():]).encode(), f"JSON number at byte {m.start()} = {value}"


def j_structure(rng, data: bytes, name: str):
    text = data.decode("utf-8", errors="replace")
    keys = list(re.finditer(r'"(\w+)"\s*:', text))
    if not keys:
        return None
    k = rng.choice(keys)
    kind = rng.choice(["rename_key", "list_to_string"])
    if kind == "rename_key":
        return (text[:k.start()] + '"zz_' + k.group(1) + '":' + text[k.end():]).encode(), f"key {k.group(1)!r} renamed"
    after = text[k.end():].lstrip()
    if not after.startswith("["):
        return None
    return (text[:k.end()] + ' "oops", "zz_removed":' + text[k.end():]).encode(), f"key {k.group(1)!r} value replaced"


MUTATIONS = {
    "any": [(m_truncate, 3), (m_garbage, 1), (m_text_garbage, 1), (m_byte_flips, 1), (m_nul_bytes, 0.5)],
    "text": [(t_cell_bad, 4), (t_col_extreme, 2), (t_time, 4), (t_header_field, 3), (t_labels, 2), (t_rows, 2)],
    "c3d": [(c_header_field, 4), (c_header_flip, 1), (c_param_dims, 3), (c_param_type, 1), (c_param_value, 4),
            (c_param_string, 2), (c_param_flips, 2), (c_data, 2), (c_truncate_section, 2), (c_processor, 1)],
    "xml": [(x_deep, 1.5), (x_entities, 1.5), (x_number, 5), (x_structure, 3)],
    "json": [(j_value, 3), (j_structure, 2)],
}

#: operators that change only metadata (headers, parameters, units): an accepted file must then give
#: the same data as the original (checked by the harness for reader targets)
METADATA_MUTATIONS = {"c_header_field", "c_param_value", "c_param_string", "c_param_dims", "c_param_type",
                      "t_header_field"}


def mutate(rng, data: bytes, name: str):
    """(mutated bytes, operator name, description) or a special input name, chosen at random."""
    kind = kind_of(name)
    if rng.random() < 0.07:
        return None, "special", rng.choice(SPECIAL)
    pool = MUTATIONS.get(kind, []) + MUTATIONS["any"] * (1 if rng.random() < 0.3 else 0)
    pool = pool or MUTATIONS["any"]
    for _ in range(20):
        total = sum(w for _, w in pool)
        x = rng.random() * total
        for op, w in pool:
            x -= w
            if x <= 0:
                break
        out = op(rng, data, name)
        if out is not None:
            return out[0], op.__name__, out[1]
    out = m_truncate(rng, data, name)
    return out[0], "m_truncate", out[1]


def make_special(path, kind: str) -> str:
    """Replace ``path`` by a special input; returns its description."""
    if os.path.lexists(path):
        if os.path.isdir(path) and not os.path.islink(path):
            os.rmdir(path)
        else:
            os.unlink(path)
    if kind == "fifo":
        os.mkfifo(path)
        return "special input: fifo"
    if kind == "devzero_link":
        os.symlink("/dev/zero", path)
        return "special input: link to /dev/zero"
    if kind == "directory":
        os.mkdir(path)
        return "special input: directory"
    if kind == "dangling_link":
        os.symlink(str(path) + ".nowhere", path)
        return "special input: dangling symbolic link"
    with open(path, "wb"):
        pass
    return "special input: empty file"
