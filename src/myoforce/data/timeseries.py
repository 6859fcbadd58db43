"""TimeSeries: the one container for sampled signals (markers, analogs, EMG, coordinates, forces)."""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Iterable, Literal, Sequence

import numpy as np

__all__ = ["TimeSeries", "NanPolicy"]

NanPolicy = Literal["allow", "forbid"]


def _frozen_array(x, name: str, dtype=float) -> np.ndarray:
    arr = np.array(x, dtype=dtype, copy=True)
    arr.setflags(write=False)
    return arr


@dataclass(frozen=True, eq=False)
class TimeSeries:
    """Samples of named channels on one time axis (time is axis 0).

    Parameters
    ----------
    time : array_like of shape (n_frames,), s
        Strictly increasing sample times on the capture's own clock.
    values : array_like of shape (n_frames, n_channels) or (n_frames, n_channels, 3)
        Samples in SI units (the last axis of a 3-D array holds x, y, z in ``frame``).
    labels : sequence of str, length n_channels
        Unique channel names (marker, analog channel, coordinate, muscle ...).
    units : str or sequence of str, length n_channels
        The SI unit of each channel (``"m"``, ``"N"``, ``"N*m"``, ``"rad"``, ``"V"``, ``"1"`` for
        dimensionless). A single string is repeated for every channel.
    frame : str, default "lab"
        The coordinate frame of vector-valued channels (``"lab"``, ``"opensim"``, a body name).
    nan_policy : {"allow", "forbid"}, default "allow"
        ``"allow"``: NaN marks a missing sample (an occluded marker, an undefined centre of
        pressure) and is kept as such; ``"forbid"``: any NaN raises ``ValueError`` at construction.
        Infinite values are always rejected.
    name : str, optional
        What the series is (a file name, ``"markers"``), for messages.
    missing : str, optional
        What a NaN sample means in this series (``"marker not visible"``), or ``""`` when NaN has
        no declared meaning. Writers refuse to write NaN without one (docs/robustness.md) and
        write it in the file header; readers restore it.

    Notes
    -----
    Instances are immutable: the arrays are copied at construction and made read-only. Methods
    that change data return a new instance.
    """

    time: np.ndarray
    values: np.ndarray
    labels: tuple[str, ...]
    units: tuple[str, ...]
    frame: str = "lab"
    nan_policy: NanPolicy = "allow"
    name: str = field(default="", compare=False)
    missing: str = field(default="", compare=False)

    def __post_init__(self):
        time = _frozen_array(self.time, "time")
        values = _frozen_array(self.values, "values")
        labels = tuple(self.labels) if not isinstance(self.labels, str) else (self.labels,)
        units = self.units
        if isinstance(units, str):
            units = (units,) * len(labels)
        units = tuple(units)
        where = f" of TimeSeries {self.name!r}" if self.name else ""
        if time.ndim != 1:
            raise ValueError(f"time{where} must be 1-D, got shape {time.shape}")
        if values.ndim == 1:
            raise ValueError(
                f"values{where} must be (n_frames, n_channels[, 3]); got 1-D shape {values.shape} "
                "(use values[:, None] for one channel)"
            )
        if values.ndim not in (2, 3) or (values.ndim == 3 and values.shape[2] != 3):
            raise ValueError(
                f"values{where} must have shape (n_frames, n_channels) or (n_frames, n_channels, 3); "
                f"got {values.shape}"
            )
        if values.shape[0] != time.shape[0]:
            raise ValueError(
                f"values{where} has {values.shape[0]} frames but time has {time.shape[0]}"
            )
        if not np.all(np.isfinite(time)):
            raise ValueError(f"time{where} contains NaN or infinite samples")
        if time.size > 1:
            steps = np.diff(time)
            if np.any(steps <= 0):
                i = int(np.argmax(steps <= 0))
                raise ValueError(
                    f"time{where} must be strictly increasing; sample {i + 1} ({time[i + 1]!r} s) "
                    f"follows {time[i]!r} s"
                )
        if len(labels) != values.shape[1]:
            raise ValueError(
                f"{len(labels)} labels{where} for {values.shape[1]} channels in values"
            )
        if len(units) != len(labels):
            raise ValueError(f"{len(units)} units{where} for {len(labels)} channels")
        for label in labels:
            if not isinstance(label, str) or not label:
                raise ValueError(f"channel labels{where} must be non-empty strings; got {label!r}")
        if len(set(labels)) != len(labels):
            dup = sorted({x for x in labels if labels.count(x) > 1})
            raise ValueError(f"duplicate channel labels{where}: {dup}")
        for label, unit in zip(labels, units):
            if not isinstance(unit, str) or not unit:
                raise ValueError(f"channel {label!r}{where} has no unit (got {unit!r})")
        if not isinstance(self.missing, str) or any(c in self.missing for c in "\r\n"):
            raise ValueError(f"missing{where} must be a one-line str, got {self.missing!r}")
        if self.nan_policy not in ("allow", "forbid"):
            raise ValueError(f"nan_policy must be 'allow' or 'forbid', got {self.nan_policy!r}")
        if np.any(np.isinf(values)):
            raise ValueError(f"values{where} contain infinite samples")
        if self.nan_policy == "forbid" and np.isnan(values).any():
            bad = np.isnan(values).reshape(values.shape[0], values.shape[1], -1).any(axis=(0, 2))
            raise ValueError(
                f"values{where} contain NaN in channels {[labels[i] for i in np.flatnonzero(bad)]} "
                "but nan_policy='forbid'"
            )
        object.__setattr__(self, "time", time)
        object.__setattr__(self, "values", values)
        object.__setattr__(self, "labels", labels)
        object.__setattr__(self, "units", units)

    # ------------------------------------------------------------------ shape
    @property
    def n_frames(self) -> int:
        return int(self.time.shape[0])

    @property
    def n_channels(self) -> int:
        return int(self.values.shape[1])

    @property
    def is_vector(self) -> bool:
        """True for 3-D channels (markers, forces): values of shape (n_frames, n_channels, 3)."""
        return self.values.ndim == 3

    @property
    def rate(self) -> float | None:
        """Sampling rate in Hz when the samples are uniform (relative spread < 1e-6), else None."""
        if self.n_frames < 2:
            return None
        steps = np.diff(self.time)
        mean = float(steps.mean())
        if np.max(np.abs(steps - mean)) > 1e-6 * mean:
            return None
        return 1.0 / mean

    # ------------------------------------------------------------------ access
    def index(self, label: str) -> int:
        """Position of channel ``label``; raises :class:`~myoforce.errors.ChannelError`."""
        from ..errors import ChannelError

        try:
            return self.labels.index(label)
        except ValueError:
            raise ChannelError(
                f"channel {label!r} not in {self.name or 'time series'} "
                f"(has {len(self.labels)}: {', '.join(self.labels[:12])}"
                f"{', ...' if len(self.labels) > 12 else ''})"
            ) from None

    def channel(self, label: str) -> np.ndarray:
        """Samples of one channel: shape (n_frames,) or (n_frames, 3)."""
        return self.values[:, self.index(label)]

    def unit(self, label: str) -> str:
        return self.units[self.index(label)]

    def select(self, labels: Iterable[str]) -> "TimeSeries":
        """A new TimeSeries with only ``labels``, in that order."""
        labels = list(labels)
        idx = [self.index(x) for x in labels]
        return replace(
            self,
            values=self.values[:, idx],
            labels=tuple(labels),
            units=tuple(self.units[i] for i in idx),
        )

    def between(self, start: float, stop: float) -> "TimeSeries":
        """Samples with ``start <= time <= stop`` (a small tolerance of 1e-9 s is applied)."""
        keep = (self.time >= start - 1e-9) & (self.time <= stop + 1e-9)
        if not keep.any():
            raise ValueError(
                f"no samples of {self.name or 'time series'} between {start} and {stop} s "
                f"(it spans {self.time[0]} to {self.time[-1]} s)"
            )
        return replace(self, time=self.time[keep], values=self.values[keep])

    def with_values(
        self,
        values,
        *,
        labels: Sequence[str] | None = None,
        units: Sequence[str] | str | None = None,
        time=None,
        **changes,
    ) -> "TimeSeries":
        """A new TimeSeries with new values (and optionally new labels, units, time)."""
        return replace(
            self,
            values=values,
            labels=self.labels if labels is None else tuple(labels),
            units=self.units if units is None else units,
            time=self.time if time is None else time,
            **changes,
        )

    def __repr__(self) -> str:
        span = f"{self.time[0]:.4g}-{self.time[-1]:.4g} s" if self.n_frames else "empty"
        rate = f", {self.rate:.6g} Hz" if self.rate else ""
        return (
            f"TimeSeries({self.name + ': ' if self.name else ''}{self.n_channels} channels x "
            f"{self.n_frames} frames, {span}{rate}, frame={self.frame!r})"
        )
