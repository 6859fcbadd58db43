"""The ``myoforce`` command line: parse arguments, call one Python function, report errors.

Each sub-command lives in its own module of this package, which defines ``add_parser(subparsers)``
and ``run(args) -> int``. Modules import their heavy dependencies inside ``run``.

Every failure ends in exactly one line on stderr, ``myoforce <command>: error: <message>
(<ErrorClass>)``, and a non-zero exit status (:mod:`myoforce.cli.status`, the README's "Exit status").
"""

from __future__ import annotations

import argparse
import contextlib
import importlib
import importlib.util
import sys
import traceback
import warnings

__all__ = ["main", "error_line", "exit_code"]

# sub-command name -> module (in stage order); only modules that exist are offered.
_COMMANDS = {
    "info": "myoforce.cli.info",
    "emg": "myoforce.cli.emg",
    "scale": "myoforce.cli.scale",
    "ik": "myoforce.cli.ik",
    "id": "myoforce.cli.id",
    "geometry": "myoforce.cli.geometry",
    "solve": "myoforce.cli.solve",
    "contact": "myoforce.cli.contact",
    "run": "myoforce.cli.run",
    "demo": "myoforce.cli.demo",
    "report": "myoforce.cli.report",
    "emg-driven": "myoforce.cli.emg_driven",
    "calibrate-mt": "myoforce.cli.calibrate_mt",
    "batch": "myoforce.cli.batch",
    "track": "myoforce.cli.track",
    "predict-gait": "myoforce.cli.predict_gait",
}


def _parser() -> argparse.ArgumentParser:
    from .. import __version__

    parser = argparse.ArgumentParser(
        prog="myoforce",
        description="Muscle and joint contact forces from gait-lab data.",
    )
    parser.add_argument("--version", action="version", version=f"myoforce {__version__}")
    parser.add_argument("--debug", action="store_true", help="show full tracebacks on errors")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name, module in _COMMANDS.items():
        if importlib.util.find_spec(module) is None:
            continue
        importlib.import_module(module).add_parser(sub)
    return parser


@contextlib.contextmanager
def report_warnings(command: str):
    """Every warning raised by a command is shown once, as one line on stderr, when it ends."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            yield
        finally:
            seen = set()
            for w in caught:
                text = f"myoforce {command}: warning: {w.message} ({w.category.__name__})"
                if text not in seen:
                    seen.add(text)
                    print(text, file=sys.stderr)


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``myoforce`` console script; returns the exit status."""
    argv = sys.argv[1:] if argv is None else list(argv)
    debug = "--debug" in argv
    parser = _parser()
    args = parser.parse_args(argv)
    if args.command is None:
        parser.print_help()
        from .status import USAGE

        return USAGE
    try:
        from .status import print_last

        with report_warnings(args.command):
            status = args.func(args) or 0
        return print_last(status)  # an "incomplete" reason is the last line, after the warnings
    except KeyboardInterrupt:
        print("myoforce: interrupted", file=sys.stderr)
        from .status import INTERRUPTED

        return INTERRUPTED
    except BrokenPipeError:  # e.g. `myoforce info x.c3d | head`: the reader left, not an error
        import os

        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        return 0
    except Exception as exc:  # one line for users, the traceback with --debug
        if debug:
            traceback.print_exc()
        print(error_line(args.command, exc), file=sys.stderr)
        return exit_code(exc)


def exit_code(exc: BaseException) -> int:
    """The exit status for an exception that ended a command (:mod:`myoforce.cli.status`): ERROR for
    myoforce's errors, an OSError (output) or an option error; INTERNAL for any other."""
    from ..errors import MyoforceError
    from .status import ERROR, INTERNAL

    if isinstance(exc, (MyoforceError, OSError, ValueError, TypeError, LookupError)):
        return ERROR
    return INTERNAL


def error_line(command: str, exc: BaseException) -> str:
    """The one line printed for an exception: ``myoforce <command>: error: <message> (<Class>)``;
    any other exception than myoforce's errors, an OSError (output) or an option error
    (ValueError, TypeError, LookupError) is an internal error, said so."""
    from ..errors import MyoforceError, one_line

    name = type(exc).__name__
    message = one_line(exc if str(exc) else repr(exc))
    if isinstance(exc, (MyoforceError, OSError, ValueError, TypeError, LookupError)):
        return f"myoforce {command}: error: {message} ({name})"
    return (f"myoforce {command}: internal error: {message} ({name}); this is a bug of myoforce: rerun with "
            "--debug and report the traceback")


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
