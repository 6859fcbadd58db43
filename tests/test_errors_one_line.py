"""Every myoforce error is one line; the command line prints it once and maps it to the exit status
of the README's "Exit status" table."""

from __future__ import annotations

import pytest

from myoforce import errors
from myoforce.cli import error_line, exit_code
from myoforce.cli import status


def test_hierarchy():
    assert issubclass(errors.InputFileError, errors.InputDataError)
    assert issubclass(errors.InputDataError, (errors.MyoforceError, ValueError))
    assert issubclass(errors.OutputError, (errors.MyoforceError, ValueError))
    assert set(errors.__all__) >= {"InputDataError", "OutputError", "one_line"}


@pytest.mark.parametrize("exc", [
    errors.ModelError("OpenSim failed:\n  Thrown at a.cpp:3\n\tIn Object 'x'"),
    errors.InputFileError("m.osim", "line one\nline two"),
    errors.ChannelError("channel\n'x' missing"),
])
def test_messages_are_one_line(exc):
    assert "\n" not in str(exc) and "\t" not in str(exc)


def test_error_lines_and_codes():
    e = errors.InputFileError("x.c3d", "is empty")
    assert error_line("info", e) == "myoforce info: error: x.c3d: is empty (InputFileError)"
    assert exit_code(e) == status.ERROR == 1
    assert exit_code(FileNotFoundError("out: folder missing")) == 1
    boom = RuntimeError("Simbody says\nno")
    assert exit_code(boom) == status.INTERNAL == 70
    line = error_line("id", boom)
    assert line.startswith("myoforce id: internal error: Simbody says no (RuntimeError)") and "\n" not in line
    assert exit_code(MemoryError()) == 70 and "MemoryError" in error_line("solve", MemoryError())


def test_opensim_messages_are_condensed():
    from myoforce.model.osim import opensim_message

    text = ("std::exception in 'SimTK::State & OpenSim::Model::initSystem()': SimTK Exception thrown at Xml.cpp:12:\n"
            "  Error detected by Simbody method Xml::readFromFile(): Failed to load the Xml file 'a.xml'.\n"
            "  (Required condition 'loadOK' was not met.)\n\tThrown at Object.cpp:3 in readFromFile().\n")
    assert opensim_message(RuntimeError(text)) == "Failed to load the Xml file 'a.xml'."
