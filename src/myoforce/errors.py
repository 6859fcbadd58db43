"""The exception hierarchy of myoforce.

Every error raised for bad input names the file, channel or parameter, what was expected and what
was found, in one line. Plain ``TypeError``/``ValueError`` are used for wrong argument types and
values of the Python API; the classes below are for domain failures. ``docs/robustness.md`` lists
what each reader rejects and repairs.

::

    MyoforceError
    ├── InputDataError (ValueError)      invalid values in data given in memory (a TimeSeries ...)
    │   └── InputFileError               a file that cannot be read or breaks its format's promise
    ├── ChannelError (KeyError)          a named channel is absent or malformed
    ├── ModelError                       a model unusable for the requested operation
    ├── PlateAssignmentError (ValueError)
    ├── SolverError                      a solver could not run at all
    ├── OutputError (ValueError)         an output refused (non-finite values nobody declared)
    └── BackendConflictError (ImportError)

``ConvergenceWarning`` and ``DataQualityWarning`` are warnings, not errors.
"""

from __future__ import annotations

__all__ = [
    "MyoforceError",
    "InputDataError",
    "InputFileError",
    "ChannelError",
    "ModelError",
    "BackendConflictError",
    "PlateAssignmentError",
    "SolverError",
    "OutputError",
    "ConvergenceWarning",
    "DataQualityWarning",
    "one_line",
]


def one_line(text, limit: int = 2000) -> str:
    """``text`` as one line of at most ``limit`` characters: line breaks and runs of white space
    become one space; a longer text is cut with `` ...``."""
    out = " ".join(str(text).split())
    return out if len(out) <= limit else out[: limit - 4].rstrip() + " ..."


class MyoforceError(Exception):
    """Base class of every error raised by myoforce; its text is always one line
    (:func:`one_line`)."""

    def __str__(self) -> str:
        return one_line(super().__str__())


class InputDataError(MyoforceError, ValueError):
    """Input data hold values that cannot be used (non-finite, physically impossible, a time grid
    that is not one); the message names the data source (file or series), channel and sample."""


class InputFileError(InputDataError):
    """A file cannot be read, or its content is not what its format promises.

    Parameters
    ----------
    path : str or os.PathLike
        The offending file.
    message : str
        What was expected and what was found (made one line).
    """

    def __init__(self, path, message: str):
        self.path = str(path)
        super().__init__(f"{self.path}: {one_line(message)}")


class ChannelError(MyoforceError, KeyError):
    """A named channel (marker, analog, EMG, coordinate, muscle) is absent or malformed."""

    def __init__(self, message: str):
        super().__init__(message)
        self.message = message

    def __str__(self) -> str:  # KeyError would quote the message
        return one_line(self.message)


class ModelError(MyoforceError):
    """A musculoskeletal model is unusable for the requested operation."""


class BackendConflictError(MyoforceError, ImportError):
    """OpenSim and CasADi cannot share one process (their bundled libcasadi differ)."""


class PlateAssignmentError(MyoforceError, ValueError):
    """A force plate cannot be assigned to one foot (both feet on it, or no foot near it)."""


class SolverError(MyoforceError):
    """A solver could not run at all (as opposed to a frame that did not converge)."""


class OutputError(MyoforceError, ValueError):
    """An output was refused before anything was written: it would hold infinite values, or NaN
    that its data do not declare as missing samples (``TimeSeries.missing``)."""


class ConvergenceWarning(UserWarning):
    """Some frames or a fit did not converge; the result marks them."""


class DataQualityWarning(UserWarning):
    """Input data are usable but suspicious (gaps, flat channels, clipped signals)."""
