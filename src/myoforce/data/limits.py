"""Limits of what myoforce accepts as input data, and the checks that enforce them.

One public place for the promise of ``docs/robustness.md``: every reader checks its time grid with
:func:`check_time_grid` and its values with :func:`check_values` before it returns, and the stages
that build grids or allocate per frame (inverse kinematics/dynamics, musculotendon geometry, joint
reaction) check the data they are given at their entry. A time grid that fails here would make a
resampling loop or an allocation grow without bound (a last time of 1e308 s, a rate of 1e-40 Hz);
a value beyond the plausible range of its unit is a corrupt cell (1e300 N*m), which would turn an
output into NaN several stages later.

The limits are module constants (SI units); a program with a real need for, say, recordings longer
than a day may raise them (``myoforce.data.limits.MAX_DURATION = ...``) before reading.
"""

from __future__ import annotations

import math

import numpy as np

from ..errors import InputDataError, InputFileError

__all__ = [
    "MAX_DURATION", "MAX_ABS_TIME", "MIN_RATE", "MAX_RATE", "MAX_SAMPLES", "PLAUSIBLE_MAGNITUDE",
    "DEFAULT_PLAUSIBLE_MAGNITUDE", "plausible_magnitude", "check_time_grid", "check_rate",
    "check_values", "check_series", "check_kinematics", "input_error",
]

#: longest time span of one input, s (24 h)
MAX_DURATION = 86400.0
#: largest absolute time stamp, s (about 115 days: clocks of a capture, not calendar time)
MAX_ABS_TIME = 1e7
#: lowest and highest sampling rate, Hz (mean rate of a time column, or a rate in a header)
MIN_RATE = 0.01
MAX_RATE = 1e6
#: most samples of one time grid, counted on a uniform grid at its smallest step (what resampling
#: to that step would allocate): a 2 kHz recording of 80 minutes has 9.6e6
MAX_SAMPLES = 10_000_000

#: largest plausible magnitude of a value per SI unit (gait-lab data; far beyond any real sample)
PLAUSIBLE_MAGNITUDE = {
    "m": 1e3, "m/s": 1e3, "m/s^2": 1e5,
    "rad": 1e4, "rad/s": 1e5, "rad/s^2": 1e7,
    "N": 1e7, "N*m": 1e6, "W": 1e7, "V": 1e3, "kg": 1e4, "Hz": 1e6, "s": 1e7,
}
#: largest plausible magnitude of a value whose unit is not in :data:`PLAUSIBLE_MAGNITUDE`
#: (dimensionless, unknown units such as the muscle forces of an OpenSim forces file)
DEFAULT_PLAUSIBLE_MAGNITUDE = 1e12


def plausible_magnitude(unit: str) -> float:
    """The largest plausible ``|value|`` of a channel in ``unit`` (SI)."""
    return PLAUSIBLE_MAGNITUDE.get(unit, DEFAULT_PLAUSIBLE_MAGNITUDE)


def input_error(source, message: str, *, from_file: bool = True) -> InputDataError:
    """:class:`InputFileError` naming ``source`` when it is a file, else :class:`InputDataError`
    (``"<source>: <message>"``) for data given in memory."""
    if from_file:
        return InputFileError(source, message)
    return InputDataError(f"{source}: {message}")


def _where(locate, k: int, time=None) -> str:
    if locate is not None:
        return str(locate[k])
    if time is not None and math.isfinite(float(time[k])):
        return f"sample {k + 1} (t = {float(time[k]):.6g} s)"
    return f"sample {k + 1}"


def check_rate(rate, source, what: str, *, from_file: bool = True) -> float:
    """``rate`` (Hz) as a float after checking ``MIN_RATE <= rate <= MAX_RATE``.

    ``what`` names the field (``"POINT:RATE"``, ``"header DataRate"``)."""
    try:
        value = float(rate)
    except (TypeError, ValueError, OverflowError):
        raise input_error(source, f"{what} is {rate!r}; expected a sampling rate in Hz",
                          from_file=from_file) from None
    if not (math.isfinite(value) and MIN_RATE <= value <= MAX_RATE):
        raise input_error(source, f"{what} is {value:.6g} Hz; expected a sampling rate between "
                          f"{MIN_RATE:g} and {MAX_RATE:g} Hz", from_file=from_file)
    return value


def check_time_grid(time, source, *, label: str = "time", locate=None, from_file: bool = True) -> None:
    """Raise unless ``time`` is a sane time grid; nothing is allocated before this passes.

    Parameters
    ----------
    time : array_like of shape (n_samples,), s
    source : str or os.PathLike
        The file (or, with ``from_file=False``, the series) the grid belongs to.
    label : str
        The time column's name, for messages.
    locate : sequence of str, optional
        Where sample ``k`` is (``"line 12"``); default ``"sample k (t = ...)"``.
    from_file : bool, default True
        Raise :class:`InputFileError` (else :class:`InputDataError`).

    Raises
    ------
    InputFileError, InputDataError
        No sample; a time that is not finite or not strictly increasing; ``|t| > MAX_ABS_TIME``;
        a span longer than ``MAX_DURATION``; a mean rate outside ``[MIN_RATE, MAX_RATE]``; more
        than ``MAX_SAMPLES`` samples on a uniform grid at the smallest step.
    """
    t = np.asarray(time, dtype=float)
    if t.ndim != 1 or t.size == 0:
        raise input_error(source, f"{label}: no samples", from_file=from_file)
    bad = ~np.isfinite(t)
    if bad.any():
        k = int(np.argmax(bad))
        raise input_error(source, f"{_where(locate, k)}: {label} is {float(t[k])!r}", from_file=from_file)
    big = np.abs(t) > MAX_ABS_TIME
    if big.any():
        k = int(np.argmax(big))
        raise input_error(source, f"{_where(locate, k)}: {label} {float(t[k])!r} s is beyond "
                          f"+-{MAX_ABS_TIME:g} s (corrupt time stamp?)", from_file=from_file)
    if t.size == 1:
        return
    steps = np.diff(t)
    back = steps <= 0
    if back.any():
        k = int(np.argmax(back)) + 1
        raise input_error(source, f"{_where(locate, k)}: {label} {float(t[k])!r} s does not follow the "
                          f"previous {float(t[k - 1])!r} s (time must increase strictly)", from_file=from_file)
    duration = float(t[-1] - t[0])
    if duration > MAX_DURATION:
        raise input_error(source, f"{label} spans {duration:.6g} s ({float(t[0]):.6g} to {float(t[-1]):.6g} s), "
                          f"longer than the {MAX_DURATION:g} s limit (corrupt time stamp?)", from_file=from_file)
    rate = (t.size - 1) / duration
    if not MIN_RATE <= rate <= MAX_RATE:
        raise input_error(source, f"{label}: {t.size} samples in {duration:.6g} s, a mean rate of {rate:.6g} Hz "
                          f"outside [{MIN_RATE:g}, {MAX_RATE:g}] Hz", from_file=from_file)
    finest = float(steps.min())
    n_fine = duration / finest + 1.0
    if n_fine > MAX_SAMPLES:
        k = int(np.argmin(steps)) + 1
        raise input_error(source, f"{_where(locate, k)}: {label} step {finest:.6g} s in a span of {duration:.6g} s "
                          f"would need {n_fine:.3g} samples at that step (limit {MAX_SAMPLES:g})",
                          from_file=from_file)


def check_values(values, labels, units, source, *, time=None, locate=None, allow_nan: bool = True,
                 from_file: bool = True, what: str = "column") -> None:
    """Raise on an infinite value, a NaN (unless ``allow_nan``) or a value beyond the plausible
    magnitude of its channel's unit (:func:`plausible_magnitude`).

    Parameters
    ----------
    values : array_like of shape (n_samples, n_channels) or (n_samples, n_channels, 3), SI
    labels, units : sequence of str, length n_channels
    source : str or os.PathLike
        The file (or series) for the message.
    time : array_like of shape (n_samples,), s, optional
        For the message (``t = ...``).
    locate : sequence of str, optional
        Where sample ``k`` is (``"line 12"``).
    what : str
        What a channel is called in the message (``"column"``, ``"marker"``, ``"analog channel"``).
    """
    v = np.asarray(values, dtype=float)
    if v.size == 0:
        return
    flat = v.reshape(v.shape[0], v.shape[1], -1)
    caps = np.array([plausible_magnitude(u) for u in units], dtype=float)
    with np.errstate(invalid="ignore"):
        over = np.abs(flat) > caps[None, :, None]
    bad = np.isinf(flat) | over
    if not allow_nan:
        bad |= np.isnan(flat)
    if not bad.any():
        return
    k, j, c = (int(x) for x in np.argwhere(bad)[0])
    x = float(flat[k, j, c])
    axis = f" {'xyz'[c]}" if flat.shape[2] == 3 else ""
    where = f"{_where(locate, k, time)}, {what} {labels[j]!r}{axis}"
    if math.isnan(x):
        raise input_error(source, f"{where}: NaN (a missing value is not allowed here)", from_file=from_file)
    if math.isinf(x):
        raise input_error(source, f"{where}: infinite value", from_file=from_file)
    raise input_error(source, f"{where}: {x:.6g} {units[j]} is beyond the plausible range +-{caps[j]:g} "
                      f"{units[j]} (corrupt value?)", from_file=from_file)


def check_series(ts, source: str | None = None, *, allow_nan: bool = False, what: str = "channel") -> None:
    """The entry check of a stage given a TimeSeries: :func:`check_time_grid` and
    :func:`check_values` (NaN refused unless ``allow_nan``), raising :class:`InputDataError` that
    names ``source`` (default the series' name, the file name for a series a reader returned)."""
    name = source or getattr(ts, "name", "") or "time series"
    check_time_grid(ts.time, name, from_file=False)
    check_values(ts.values, ts.labels, ts.units, name, time=ts.time, allow_nan=allow_nan, from_file=False,
                 what=what)


def check_kinematics(kinematics, source: str | None = None) -> None:
    """:func:`check_series` on the coordinates, speeds and accelerations of a
    :class:`~myoforce.data.Kinematics` (no NaN: a stage cannot move a model through a missing
    pose); ``source`` defaults to the coordinates' name (the file name when read from a file)."""
    name = source or kinematics.coordinates.name or "kinematics"
    for ts in (kinematics.coordinates, kinematics.speeds, kinematics.accelerations):
        if ts is not None:
            check_series(ts, name, what="coordinate")
