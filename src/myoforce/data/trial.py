"""Trial: everything one capture holds (markers, analogs, EMG, force plates, events, subject)."""

from __future__ import annotations

import math

from dataclasses import dataclass, field, replace
from types import MappingProxyType
from typing import Any, Mapping

import numpy as np

from .events import Events
from .timeseries import TimeSeries

__all__ = ["ForcePlate", "Subject", "ProvenanceStep", "Trial"]


@dataclass(frozen=True, eq=False)
class ForcePlate:
    """One force platform, its geometry and its loads in the lab frame.

    Parameters
    ----------
    name : str
        ``"FP1"``, ``"FP2"`` ... in the order of the C3D FORCE_PLATFORM group.
    plate_type : int
        C3D force-platform type (2, 3 or 4).
    corners : ndarray of shape (4, 3), m
        Plate corners in the lab frame, in the order of FORCE_PLATFORM:CORNERS.
    origin : ndarray of shape (3,), m
        FORCE_PLATFORM:ORIGIN (C3D convention): the vector from the transducer origin to the
        plate's top-surface centre, in the plate's own axes (z <= 0: the surface lies above the
        origin and plate z points down). A file's positive z is stored here negated.
    force : TimeSeries
        ``Fx, Fy, Fz`` (N) applied **by the plate on the subject**, lab frame, on the analog clock.
    moment : TimeSeries
        ``Mx, My, Mz`` (N·m) of that force about the plate's top-surface centre, lab frame.
    cop : TimeSeries
        Centre of pressure ``COPx, COPy, COPz`` (m), lab frame; NaN where the vertical force is
        below ``threshold``.
    free_moment : TimeSeries
        ``Tz`` (N·m): moment about the plate normal through the COP; NaN where COP is undefined.
    threshold : float, N
        Vertical-force magnitude below which the COP is undefined.
    """

    name: str
    plate_type: int
    corners: np.ndarray
    origin: np.ndarray
    force: TimeSeries
    moment: TimeSeries
    cop: TimeSeries
    free_moment: TimeSeries
    threshold: float

    def __post_init__(self):
        corners = np.array(self.corners, dtype=float)
        origin = np.array(self.origin, dtype=float).reshape(-1)
        if corners.shape != (4, 3):
            raise ValueError(f"ForcePlate {self.name}: corners must be (4, 3), got {corners.shape}")
        if origin.shape != (3,):
            raise ValueError(f"ForcePlate {self.name}: origin must have 3 values, got {origin.shape}")
        for ts_name in ("force", "moment", "cop", "free_moment"):
            ts = getattr(self, ts_name)
            if not isinstance(ts, TimeSeries):
                raise TypeError(f"ForcePlate {self.name}: {ts_name} must be a TimeSeries")
            if ts.n_frames != self.force.n_frames:
                raise ValueError(
                    f"ForcePlate {self.name}: {ts_name} has {ts.n_frames} frames, "
                    f"force has {self.force.n_frames}"
                )
        corners.setflags(write=False)
        origin.setflags(write=False)
        object.__setattr__(self, "corners", corners)
        object.__setattr__(self, "origin", origin)

    @property
    def center(self) -> np.ndarray:
        """Centre of the plate's top surface (mean of the corners), lab frame, m."""
        return self.corners.mean(axis=0)


@dataclass(frozen=True)
class Subject:
    """Who was measured. Mass in kg and height in m; None when unknown."""

    name: str = ""
    mass: float | None = None
    height: float | None = None


@dataclass(frozen=True)
class ProvenanceStep:
    """One processing step: what was done, with which parameters."""

    step: str
    parameters: Mapping[str, Any] = field(default_factory=dict)

    def __post_init__(self):
        object.__setattr__(self, "parameters", MappingProxyType(dict(self.parameters)))

    def as_dict(self) -> dict:
        """``{"step", "parameters"}``, JSON-ready: a non-finite float (``constraint_weight=inf``)
        becomes the string ``"inf"``, ``"-inf"`` or ``"nan"`` (JSON has no such numbers)."""
        return {"step": self.step, "parameters": _json_safe(dict(self.parameters))}


def _json_safe(x):
    if isinstance(x, float) and not math.isfinite(x):
        return "nan" if math.isnan(x) else ("inf" if x > 0 else "-inf")
    if isinstance(x, Mapping):
        return {k: _json_safe(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return type(x)(_json_safe(v) for v in x) if isinstance(x, list) else [_json_safe(v) for v in x]
    if isinstance(x, np.ndarray):
        return _json_safe(x.tolist())
    if isinstance(x, np.floating):
        return _json_safe(float(x))
    return x


@dataclass(frozen=True, eq=False)
class Trial:
    """What one capture holds, in SI units on the capture's own clock.

    Parameters
    ----------
    markers : TimeSeries or None
        Marker positions, values of shape (n_frames, n_markers, 3), m, lab frame.
    analogs : TimeSeries or None
        Every analog channel (force-plate channels, EMG, others) in SI units, analog clock.
    emg : TimeSeries or None
        The analog channels recognised as EMG (V), analog clock.
    force_plates : tuple of ForcePlate
    events : Events
    subject : Subject
    provenance : tuple of ProvenanceStep
        Every step that made this trial, starting with the file it was read from.
    source : str
        The file the trial was read from ("" when built in memory).
    """

    markers: TimeSeries | None = None
    analogs: TimeSeries | None = None
    emg: TimeSeries | None = None
    force_plates: tuple[ForcePlate, ...] = ()
    events: Events = field(default_factory=Events)
    subject: Subject = field(default_factory=Subject)
    provenance: tuple[ProvenanceStep, ...] = ()
    source: str = ""

    def __post_init__(self):
        for name in ("markers", "analogs", "emg"):
            ts = getattr(self, name)
            if ts is not None and not isinstance(ts, TimeSeries):
                raise TypeError(f"Trial.{name} must be a TimeSeries or None, got {type(ts).__name__}")
        if self.markers is not None and not self.markers.is_vector:
            raise ValueError("Trial.markers must hold 3-D channels: values (n_frames, n_markers, 3)")
        object.__setattr__(self, "force_plates", tuple(self.force_plates))
        object.__setattr__(self, "provenance", tuple(self.provenance))

    def with_step(self, step: str, parameters: Mapping[str, Any] | None = None, **changes) -> "Trial":
        """A new Trial with ``changes`` applied and the step appended to ``provenance``."""
        prov = self.provenance + (ProvenanceStep(step, parameters or {}),)
        return replace(self, provenance=prov, **changes)
