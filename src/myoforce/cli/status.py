"""Exit statuses of the ``myoforce`` command (the README's "Exit status" table).

=====  =================================================================================
0      done: every output written and complete
1      error: nothing (or nothing more) written; one line on stderr names the file, channel or
       parameter
2      usage: bad command-line arguments (argparse)
3      incomplete: outputs written, but a stage left work undone — a solve left more frames
       unsolved than ``--max-failed-frames``, a method of ``run`` failed, or input columns were
       dropped; the reason is the last line on stderr
70     internal error: an exception that is none of myoforce's errors (``myoforce.errors``), an
       ``OSError`` (an output that cannot be written) or an option error (``ValueError``,
       ``TypeError``, ``LookupError``): a bug of myoforce; rerun with ``--debug`` and report it
130    interrupted (Ctrl-C)
=====  =================================================================================
"""

from __future__ import annotations

import sys

__all__ = ["OK", "ERROR", "USAGE", "INCOMPLETE", "INTERNAL", "INTERRUPTED", "Incomplete", "incomplete",
           "print_last"]

OK, ERROR, USAGE, INCOMPLETE, INTERNAL, INTERRUPTED = 0, 1, 2, 3, 70, 130


class Incomplete(int):
    """:data:`INCOMPLETE` with the one line that says why (printed last on stderr, after the warnings)."""

    line: str

    def __new__(cls, command: str, reason: str):
        obj = int.__new__(cls, INCOMPLETE)
        obj.line = f"myoforce {command}: incomplete: {reason}"
        return obj


def incomplete(command: str, reason: str) -> Incomplete:
    """The exit status of a command whose outputs are written but incomplete, with its reason."""
    return Incomplete(command, reason)


def print_last(status) -> int:
    """Print an :class:`Incomplete` status's line on stderr; the status as an int."""
    if isinstance(status, Incomplete):
        print(status.line, file=sys.stderr)
    return int(status)
