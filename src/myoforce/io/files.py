"""Opening input files safely: regular files only, a bounded size, XML checked before any native
reader (OpenSim's, ezc3d's) sees it.

Every reader of myoforce and every stage that hands a user's file to OpenSim goes through this
module, so that a FIFO or a device behind a file name is refused instead of blocking or filling
memory, and a file larger than its limit is refused before it is read (docs/robustness.md). The
limits are module constants that a program may raise before reading.
"""

from __future__ import annotations

import math
import os
import stat
import xml.parsers.expat
from pathlib import Path

from ..errors import InputFileError

__all__ = [
    "an",
    "MAX_TEXT_BYTES", "MAX_C3D_BYTES", "MAX_XML_BYTES", "MAX_XML_DEPTH", "MAX_XML_NUMBER",
    "check_input_file", "read_input_bytes", "check_xml_file",
]

_MiB = 1024 * 1024
#: largest .sto/.mot/.trc/.csv file read (the text and its parsed numbers stay well below 2 GB)
MAX_TEXT_BYTES = 256 * _MiB
#: largest .c3d file read (ezc3d holds about 15 bytes of memory per file byte)
MAX_C3D_BYTES = 128 * _MiB
#: largest XML file (.osim model, setup, marker set, ExternalLoads, actuators)
MAX_XML_BYTES = 64 * _MiB
#: deepest element nesting of an XML file (OpenSim models nest about 15 levels; OpenSim's own
#: reader crashes near 200,000)
MAX_XML_DEPTH = 1000
#: largest magnitude of a number in an XML file (outside the bound elements of _BOUND_TAGS)
MAX_XML_NUMBER = 1e15

# elements whose text may be +-inf (bounds, time limits) or any magnitude
_BOUND_SUFFIXES = ("_control", "_bound", "_bounds", "_range", "_time")
_BOUND_TAGS = {"range", "constraint_weight", "time_range"}
# elements that hold free text, never numbers
_TEXT_TAGS = {"description", "comment", "comments", "notes", "name", "names", "authors", "publications",
              "credits", "label", "labels"}


def an(what: str) -> str:
    """``what`` with its indefinite article (``"a C3D file"``, ``"an IK tasks file"``)."""
    return ("an " if what[:1].lower() in "aeio" or what[:2] in ("IK", "XML", "ID", "MAT") else "a ") + what


def _kind_of(mode: int) -> str:
    if stat.S_ISFIFO(mode):
        return "a named pipe (FIFO)"
    if stat.S_ISCHR(mode):
        return "a character device"
    if stat.S_ISBLK(mode):
        return "a block device"
    if stat.S_ISSOCK(mode):
        return "a socket"
    return "not a regular file"


def check_input_file(path, what: str = "file", *, max_bytes: int | None = None) -> tuple[Path, int]:
    """``(path, size in bytes)`` of an input after checking that it is a regular file (a symbolic
    link is followed) of at most ``max_bytes``.

    Parameters
    ----------
    path : str or os.PathLike
    what : str
        What the file is (``"model file"``), for the messages.
    max_bytes : int, optional
        Default :data:`MAX_TEXT_BYTES`.

    Raises
    ------
    InputFileError
        The file does not exist ("... not found"), is a folder, a FIFO, a device or a socket,
        cannot be accessed, or is larger than ``max_bytes``.
    """
    p = Path(path)
    limit = MAX_TEXT_BYTES if max_bytes is None else int(max_bytes)
    try:
        st = os.stat(p)
    except FileNotFoundError:
        raise InputFileError(p, f"{what} not found: the path does not exist") from None
    except OSError as exc:
        raise InputFileError(p, f"{what} cannot be accessed ({exc.strerror or exc})") from None
    if stat.S_ISDIR(st.st_mode):
        raise InputFileError(p, f"is a folder; expected {an(what)}")
    if not stat.S_ISREG(st.st_mode):
        link = ""
        if p.is_symlink():
            try:
                link = f" (a link to {os.path.realpath(p)})"
            except OSError:  # pragma: no cover - a broken link fails os.stat above
                link = " (a symbolic link)"
        raise InputFileError(p, f"is {_kind_of(st.st_mode)}{link}, not a regular file; expected {an(what)}")
    if st.st_size > limit:
        raise InputFileError(p, f"is {st.st_size} bytes, more than the {limit}-byte limit for {an(what)} "
                                "(myoforce.io.files; docs/robustness.md)")
    return p, int(st.st_size)


def read_input_bytes(path, what: str = "file", *, max_bytes: int | None = None) -> bytes:
    """The bytes of a regular input file of at most ``max_bytes`` (:func:`check_input_file`).

    The file is opened without blocking and re-checked on the open descriptor, so a file replaced
    by a FIFO between the check and the read is refused too; at most ``max_bytes + 1`` bytes are
    read whatever the file claims to hold.
    """
    p, _ = check_input_file(path, what, max_bytes=max_bytes)
    limit = MAX_TEXT_BYTES if max_bytes is None else int(max_bytes)
    flags = os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_NOCTTY", 0)
    try:
        fd = os.open(p, flags)
    except OSError as exc:
        raise InputFileError(p, f"{what} cannot be read ({exc.strerror or exc})") from None
    try:
        if not stat.S_ISREG(os.fstat(fd).st_mode):
            raise InputFileError(p, f"is not a regular file; expected {an(what)}")
        chunks, total = [], 0
        while True:
            chunk = os.read(fd, min(1 << 20, limit + 1 - total))
            if not chunk:
                break
            chunks.append(chunk)
            total += len(chunk)
            if total > limit:
                raise InputFileError(p, f"holds more than the {limit}-byte limit for {an(what)}")
    except OSError as exc:
        raise InputFileError(p, f"{what} cannot be read ({exc.strerror or exc})") from None
    finally:
        os.close(fd)
    return b"".join(chunks)


class _Refused(Exception):
    pass


def _number_problem(tag: str, text: str) -> str | None:
    """Why the text of element ``tag`` is refused, or None: a list of numbers holding a non-finite
    one or one beyond :data:`MAX_XML_NUMBER` (bound elements: only NaN), or numbers mixed with text
    (``0.1 abc 0.3``: OpenSim would read part of it silently)."""
    if tag in _TEXT_TAGS:
        return None
    tokens = text.split()
    if not tokens or len(tokens) > 4096:
        return None
    values = []
    for tok in tokens:
        try:
            values.append(float(tok))
        except ValueError:
            values.append(None)
    numbers = [v for v in values if v is not None]
    if not numbers:
        return None  # a text element (a name, a boolean, a file name)
    if len(numbers) < len(values):
        bad = next(t for t, v in zip(tokens, values) if v is None)
        return f"mixes numbers with the text {bad[:40]!r}"
    bound = tag in _BOUND_TAGS or tag.endswith(_BOUND_SUFFIXES)
    for tok, x in zip(tokens, values):
        if math.isnan(x) or (not bound and math.isinf(x)):
            return f"holds the non-finite number {tok!r}"
        if not bound and abs(x) > MAX_XML_NUMBER:
            return f"holds the number {tok}, beyond +-{MAX_XML_NUMBER:g} (corrupt value?)"
    return None


def check_xml_file(path, what: str = "XML file", *, max_bytes: int | None = None,
                   max_depth: int | None = None, numbers: bool = True) -> bytes:
    """The bytes of an XML input after checking what a native XML reader would choke on.

    Checked with a streaming expat parser, before OpenSim (or ElementTree) reads the file: a
    regular file of at most ``max_bytes`` (:data:`MAX_XML_BYTES`), not empty, well-formed, no
    DOCTYPE (so no entity can be declared or expanded), elements nested at most ``max_depth``
    (:data:`MAX_XML_DEPTH`) deep and, with ``numbers``, no element whose text is all numbers
    holding a non-finite one or one beyond :data:`MAX_XML_NUMBER` (bound elements such as
    ``max_control`` or ``range`` may hold ``Inf``, not NaN), nor numbers mixed with text.

    Raises
    ------
    InputFileError
        Naming the file, and the line and element at fault.
    """
    limit = MAX_XML_BYTES if max_bytes is None else int(max_bytes)
    depth_limit = MAX_XML_DEPTH if max_depth is None else int(max_depth)
    data = read_input_bytes(path, what, max_bytes=limit)
    p = Path(path)
    if not data.strip():
        raise InputFileError(p, f"is empty; expected {an(what)}")
    parser = xml.parsers.expat.ParserCreate()
    parser.SetParamEntityParsing(xml.parsers.expat.XML_PARAM_ENTITY_PARSING_NEVER)
    stack: list[tuple[str, int, list[str]]] = []

    def start(tag, attrs):
        if len(stack) >= depth_limit:
            raise _Refused(f"line {parser.CurrentLineNumber}: elements nested more than {depth_limit} deep "
                           f"(limit of myoforce.io.files.MAX_XML_DEPTH)")
        stack.append((tag, parser.CurrentLineNumber, []))

    def end(tag):
        name, line, chunks = stack.pop()
        if numbers and chunks:
            problem = _number_problem(name, "".join(chunks))
            if problem:
                raise _Refused(f"line {line}: element <{name}> {problem}")

    def chars(text):
        if stack and len(stack[-1][2]) < 4096:
            stack[-1][2].append(text)

    def doctype(name, *args):
        raise _Refused(f"line {parser.CurrentLineNumber}: a DOCTYPE declaration (DTD) is not allowed "
                       "in an input XML file (entities are never expanded)")

    def entity(name, *args):
        raise _Refused(f"line {parser.CurrentLineNumber}: entity declaration {name!r} is not allowed")

    parser.StartElementHandler = start
    parser.EndElementHandler = end
    parser.CharacterDataHandler = chars
    parser.StartDoctypeDeclHandler = doctype
    parser.EntityDeclHandler = entity
    try:
        parser.Parse(data, True)
    except _Refused as exc:
        raise InputFileError(p, f"refused as {an(what)}: {exc}") from None
    except xml.parsers.expat.ExpatError as exc:
        raise InputFileError(p, f"is not well-formed XML ({xml.parsers.expat.ErrorString(exc.code)}: line "
                                f"{exc.lineno}, column {exc.offset}); expected {an(what)}") from None
    except RecursionError:  # pragma: no cover - expat is iterative; kept as a last line of defence
        raise InputFileError(p, f"is nested too deeply; expected {an(what)}") from None
    return data
