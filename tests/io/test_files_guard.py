"""myoforce.io.files: what every reader opens (regular files only, bounded) and the XML check that
runs before OpenSim's reader (docs/robustness.md)."""

from __future__ import annotations

import os

import pytest

from myoforce.errors import InputFileError
from myoforce.io import files
from myoforce.io.files import check_input_file, check_xml_file, read_input_bytes


def test_regular_file_is_read(tmp_path):
    p = tmp_path / "a.sto"
    p.write_bytes(b"abc")
    assert read_input_bytes(p, "text file") == b"abc"
    assert check_input_file(p)[1] == 3


@pytest.mark.parametrize("kind, match", [
    ("fifo", "is a named pipe \\(FIFO\\), not a regular file; expected a C3D file"),
    ("devzero", "is a character device \\(a link to /dev/zero\\)"),
    ("folder", "is a folder; expected a C3D file"),
    ("missing", "C3D file not found: the path does not exist"),
    ("dangling", "C3D file not found"),
])
def test_not_a_regular_file(tmp_path, kind, match):
    p = tmp_path / "x.c3d"
    if kind == "fifo":
        os.mkfifo(p)
    elif kind == "devzero":
        os.symlink("/dev/zero", p)
    elif kind == "folder":
        p.mkdir()
    elif kind == "dangling":
        os.symlink(tmp_path / "nowhere", p)
    with pytest.raises(InputFileError, match=match) as info:
        read_input_bytes(p, "C3D file")  # returns at once: a FIFO is never opened for reading
    assert info.value.path == str(p)


def test_size_limit(tmp_path, monkeypatch):
    p = tmp_path / "big.trc"
    p.write_bytes(b"x" * 101)
    with pytest.raises(InputFileError, match="is 101 bytes, more than the 100-byte limit for a text file"):
        read_input_bytes(p, "text file", max_bytes=100)
    monkeypatch.setattr(files, "MAX_TEXT_BYTES", 100)
    with pytest.raises(InputFileError, match="100-byte limit"):
        read_input_bytes(p, "text file")


def _xml(tmp_path, text, name="m.osim"):
    p = tmp_path / name
    p.write_text(text)
    return p


def test_valid_opensim_xml_passes(tmp_path):
    p = _xml(tmp_path, "<?xml version='1.0'?><OpenSimDocument><Model><CoordinateActuator name='a'>"
                       "<min_control>-Inf</min_control><max_control>Inf</max_control><optimal_force>1</optimal_force>"
                       "</CoordinateActuator><range>-inf inf</range><description>nan bread</description>"
                       "</Model></OpenSimDocument>")
    check_xml_file(p, "model file")


@pytest.mark.parametrize("depth, refused", [(999, False), (1000, True), (200_000, True)])
def test_nesting_depth(tmp_path, depth, refused):
    # root + depth <a> elements: refused above MAX_XML_DEPTH (1000) levels
    p = _xml(tmp_path, "<OpenSimDocument>" + "<a>" * depth + "</a>" * depth + "</OpenSimDocument>")
    if refused:
        with pytest.raises(InputFileError, match="nested more than 1000 deep"):
            check_xml_file(p, "model file")
    else:
        check_xml_file(p, "model file")


def test_no_entity_is_ever_expanded(tmp_path):
    laughs = ("<?xml version='1.0'?><!DOCTYPE r [<!ENTITY a0 'lol'>"
              + "".join(f"<!ENTITY a{k} '{('&a' + str(k - 1) + ';') * 10}'>" for k in range(1, 10))
              + "]><OpenSimDocument><x>&a9;</x></OpenSimDocument>")
    with pytest.raises(InputFileError, match="DOCTYPE declaration \\(DTD\\) is not allowed"):
        check_xml_file(_xml(tmp_path, laughs), "model file")
    secret = tmp_path / "secret.txt"
    secret.write_text("do not read me")
    external = (f"<?xml version='1.0'?><!DOCTYPE r [<!ENTITY e SYSTEM 'file://{secret}'>]>"
                "<OpenSimDocument><x>&e;</x></OpenSimDocument>")
    with pytest.raises(InputFileError) as info:
        check_xml_file(_xml(tmp_path, external, "e.xml"), "setup")
    assert "do not read me" not in str(info.value)


@pytest.mark.parametrize("text, fragment", [
    ("<optimal_fiber_length>Infinity</optimal_fiber_length>", "<optimal_fiber_length> holds the non-finite number 'Infinity'"),
    ("<axis>1 0 nan</axis>", "<axis> holds the non-finite number 'nan'"),
    ("<mass>1e308</mass>", "<mass> holds the number 1e308, beyond"),
    ("<weight>1e400</weight>", "<weight> holds the non-finite number '1e400'"),
])
def test_non_finite_numbers(tmp_path, text, fragment):
    p = _xml(tmp_path, f"<OpenSimDocument>\n<Model>\n{text}\n</Model></OpenSimDocument>")
    with pytest.raises(InputFileError, match=f"line 3: element {fragment}".replace("(", "\\(").replace(")", "\\)")):
        check_xml_file(p, "model file")


@pytest.mark.parametrize("content, match", [(b"", "is empty"), (b"   \n", "is empty"),
                                            (b"\xf9\x1d\x92\x96garbage", "is not well-formed XML"),
                                            (b"<a><b></a>", "mismatched tag: line 1")])
def test_not_xml(tmp_path, content, match):
    p = tmp_path / "s.xml"
    p.write_bytes(content)
    with pytest.raises(InputFileError, match=match):
        check_xml_file(p, "ScaleTool setup file")
