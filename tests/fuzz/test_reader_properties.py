"""Property-based fuzzing (hypothesis, fixed seed) of the pure-Python readers and checks, in process.

For any corruption of a real file, a reader either returns data whose every non-finite value has a
declared meaning (``TimeSeries.missing``), or raises ``InputFileError`` naming the file: never any
other exception. The C3D pre-checks (``myoforce.io._c3d_check``, which run before ezc3d and must
stop what would crash it) and the XML check (``myoforce.io.files.check_xml_file``, which runs
before OpenSim) are held to the same property. The subprocess harness (benchmarks/fuzz_inputs.py,
tests/fuzz/test_fuzz_inputs.py) covers the native readers and the commands.
"""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from myoforce.errors import DataQualityWarning, InputFileError
from myoforce.io import read_analog_csv, read_sto, read_trc
from myoforce.io._c3d_check import check_layout, check_signature, read_parameters
from myoforce.io.files import check_xml_file

G = "opensim-gait2392-subject01"
SETTINGS = settings(max_examples=120, deadline=None, derandomize=True, database=None,
                    suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])

CELLS = st.sampled_from(["nan", "inf", "-inf", "1e308", "1e309", "-1e300", "", "abc", "0x1", "1_0", "1e-320",
                         "\x00", "\x1c", "9" * 300, "1.5.5"])


@st.composite
def edits(draw, text: str):
    """A list of (kind, position, replacement) edits of a text file."""
    n = draw(st.integers(1, 4))
    out = []
    for _ in range(n):
        kind = draw(st.sampled_from(["cell", "line_drop", "line_dup", "truncate", "insert"]))
        out.append((kind, draw(st.floats(0, 1)), draw(CELLS)))
    return out


def _apply(text: str, ops, sep="\t") -> str:
    lines = text.split("\n")
    for kind, where, value in ops:
        i = min(int(where * len(lines)), len(lines) - 1)
        if kind == "cell":
            cells = lines[i].split(sep)
            j = min(int(where * 7919) % max(len(cells), 1), len(cells) - 1)
            cells[j] = value
            lines[i] = sep.join(cells)
        elif kind == "line_drop" and len(lines) > 1:
            del lines[i]
        elif kind == "line_dup":
            lines.insert(i, lines[i])
        elif kind == "truncate":
            lines = lines[: max(i, 1)]
        else:
            lines.insert(i, value)
    return "\n".join(lines)


def _holds(ts) -> None:
    v = np.asarray(ts.values, dtype=float)
    assert not np.isinf(v).any()
    assert ts.missing or not np.isnan(v).any()
    assert np.all(np.isfinite(ts.time)) and np.all(np.diff(ts.time) > 0)


def _reader_property(reader, source_text: str, path, ops, sep="\t"):
    path.write_text(_apply(source_text, ops, sep), encoding="utf-8", errors="surrogateescape")
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", DataQualityWarning)  # header counts that disagree, unknown units
            ts = reader(path)
    except InputFileError as exc:
        assert path.name in str(exc) and "\n" not in str(exc)
        return
    _holds(ts)


@pytest.fixture(scope="module")
def texts(shared_data):
    d = shared_data(G)
    return {"sto": (d / "opensim-results" / "subject01_walk1_ik.mot").read_text(),
            "grf": (d / "subject01_walk1_grf.mot").read_text(),
            "trc": (d / "subject01_walk1.trc").read_text()}


@SETTINGS
@given(data=st.data())
def test_read_sto_property(texts, tmp_path, data):
    ops = data.draw(edits(texts["sto"]))
    _reader_property(read_sto, texts["sto"], tmp_path / "subject01_walk1_ik.mot", ops)


@SETTINGS
@given(data=st.data())
def test_read_trc_property(texts, tmp_path, data):
    ops = data.draw(edits(texts["trc"]))
    _reader_property(read_trc, texts["trc"], tmp_path / "subject01_walk1.trc", ops)


@SETTINGS
@given(data=st.data())
def test_read_analog_csv_property(texts, tmp_path, data):
    grf = read_sto(_write(tmp_path / "g.mot", texts["grf"]))
    rows = ["time," + ",".join(grf.labels), "s," + ",".join(grf.units)]
    rows += [",".join(repr(float(x)) for x in (t, *v)) for t, v in zip(grf.time[:200], grf.values[:200])]
    csv = "\n".join(rows) + "\n"
    ops = data.draw(edits(csv))
    _reader_property(read_analog_csv, csv, tmp_path / "grf.csv", ops, sep=",")


def _write(path, text):
    path.write_text(text)
    return path


@st.composite
def c3d_edits(draw, size: int):
    """Byte edits in the header and parameter section (the region the pre-checks read)."""
    n = draw(st.integers(1, 6))
    return [(draw(st.integers(0, min(size, 20 * 512) - 1)), draw(st.integers(0, 255))) for _ in range(n)]


@SETTINGS
@given(data=st.data())
def test_c3d_prechecks_property(shared_data, tmp_path, data):
    name = data.draw(st.sampled_from(["static01_out.c3d", "normal01_out.c3d"]))
    blob = bytearray((shared_data("equinus-gait-moissenet2019") / name).read_bytes())
    for offset, value in data.draw(c3d_edits(len(blob))):
        blob[offset] = value
    path = tmp_path / name
    path.write_bytes(bytes(blob))
    try:
        header = check_signature(path)
        params, processor = read_parameters(path, header)
        layout = check_layout(path, header, params, processor)
    except InputFileError as exc:
        assert name in str(exc)
        return
    # what passes is a data section that fits in the file, on a sane clock
    assert layout.n_points >= 0 and layout.n_analogs >= 0
    assert 512 * (layout.data_start - 1) + layout.n_frames * layout.frame_bytes <= len(blob) or not layout.frame_bytes
    assert layout.n_frames == 0 or (layout.point_rate > 0 and math.isfinite(layout.point_rate))


@st.composite
def xml_docs(draw):
    depth = draw(st.sampled_from([1, 10, 999, 1000, 1001, 5000]))
    value = draw(st.sampled_from(["1.0", "inf", "-Infinity", "nan", "1e308", "0.1 0.2 inf", "abc", "1e14"]))
    tag = draw(st.sampled_from(["optimal_fiber_length", "max_control", "range", "mass", "description"]))
    doctype = draw(st.sampled_from(["", "<!DOCTYPE r [<!ENTITY a 'x'>]>", "<!DOCTYPE r SYSTEM 'file:///etc/passwd'>"]))
    body = "<a>" * depth + f"<{tag}>{value}</{tag}>" + "</a>" * depth
    return doctype, depth, tag, value, f"<?xml version='1.0'?>{doctype}<OpenSimDocument>{body}</OpenSimDocument>"


@SETTINGS
@given(doc=xml_docs())
def test_xml_check_property(tmp_path, doc):
    doctype, depth, tag, value, text = doc
    path = tmp_path / "m.osim"
    path.write_text(text)
    bad_number = tag in ("optimal_fiber_length", "mass") and any(
        not math.isfinite(float(x)) or abs(float(x)) > 1e15 for x in value.split() if _is_float(x))
    expected_refusal = bool(doctype) or depth + 2 > 1000 or bad_number
    try:
        check_xml_file(path, "model file")
    except InputFileError as exc:
        assert "m.osim" in str(exc)
        assert expected_refusal, str(exc)
        return
    assert not expected_refusal


def _is_float(x):
    try:
        float(x)
    except ValueError:
        return False
    return True
