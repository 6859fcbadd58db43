"""What the report draws, computed before it is drawn: the report computes nothing itself.

:func:`myoforce.pipeline.report.report_content` builds a :class:`ReportContent` from a run, and
:func:`myoforce.pipeline.report_folder.run_report` from a folder of stage outputs, through the same
function (:func:`myoforce.pipeline.report.build_content`); :func:`myoforce.report.html.render_report`
only lays it out. Every curve arrives in the unit it is drawn in (deg, N·m/kg, %BW, 1), with its axis
label; every gait-cycle curve arrives as mean and SD over the cycles.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Mapping

import numpy as np

__all__ = ["CycleCurve", "Trace", "OnOff", "Band", "Panel", "Section", "SideInfo", "MethodSummary", "Flag",
           "ReportContent"]


@dataclass(frozen=True, eq=False)
class CycleCurve:
    """One channel over the gait cycle: mean and SD over ``n_cycles`` cycles.

    Attributes
    ----------
    percent : ndarray of shape (101,), % of the gait cycle
    mean, sd : ndarray of shape (101,)
        The channel's unit; ``sd`` is NaN with one cycle.
    n_cycles : int
    """

    percent: np.ndarray
    mean: np.ndarray
    sd: np.ndarray
    n_cycles: int


@dataclass(frozen=True, eq=False)
class Trace:
    """One curve of a panel.

    Attributes
    ----------
    label : str
        Legend entry (a method's name, ``inverse dynamics``, ``EMG envelope``, ``measured``).
    role : {"method", "id", "emg", "measured", "kinematics"}
        How it is drawn: a method's colour; black dashed; a grey area; black dashed; black solid.
    time : ndarray of shape (n,), s, or None
    values : ndarray of shape (n,) or None
        In the panel's unit; NaN is not drawn (frames a method did not solve).
    cycle : CycleCurve or None
    """

    label: str
    role: str
    time: np.ndarray | None = None
    values: np.ndarray | None = None
    cycle: CycleCurve | None = None


@dataclass(frozen=True, eq=False)
class OnOff:
    """On/off bars of one signal: intervals (s) on the time axis and (% of the cycle) on the cycle axis."""

    label: str
    role: str
    time_intervals: tuple[tuple[float, float], ...] = ()
    cycle_intervals: tuple[tuple[float, float], ...] = ()


@dataclass(frozen=True)
class Band:
    """A published reference range drawn as a horizontal band (``low``-``high`` in the panel's unit)."""

    low: float
    high: float
    label: str


@dataclass(frozen=True, eq=False)
class Panel:
    """One axes: a channel (muscle, coordinate, joint) and its curves.

    ``side`` is the side whose stance is shaded; ``ylabel`` carries the unit (and the sign convention).
    """

    key: str
    title: str
    ylabel: str
    side: str | None
    traces: tuple[Trace, ...]
    onoff: tuple[OnOff, ...] = ()
    band: Band | None = None
    ylim: tuple[float, float] | None = None


@dataclass(frozen=True, eq=False)
class Section:
    """A section of the report: its panels drawn against time and over the gait cycle."""

    id: str
    title: str
    caption: str
    panels: tuple[Panel, ...]
    notes: tuple[str, ...] = ()


@dataclass(frozen=True)
class SideInfo:
    """An analysed side: its stance intervals (s), complete cycles (start, stop, foot off; s) and mean
    foot off (% of the cycle, with its SD over cycles; None when unknown)."""

    side: str
    stance: tuple[tuple[float, float], ...]
    cycles: tuple[tuple[float, float, float | None], ...]
    foot_off_percent: float | None = None
    foot_off_sd: float | None = None


@dataclass(frozen=True)
class MethodSummary:
    method: str
    status: str
    message: str
    seconds: float


@dataclass(frozen=True)
class Flag:
    """A raised plausibility flag (docs/report.md, "Plausibility flags")."""

    id: str
    subject: str
    message: str
    value: float | None
    threshold: float | None
    unit: str
    source: str


@dataclass(frozen=True, eq=False)
class ReportContent:
    """Everything the report shows.

    Attributes
    ----------
    title : str
    trial_source, model_path : str
    metrics : mapping
        The content of metrics.json (tables are rendered from it).
    side_rule : str
        Why these sides are analysed.
    sides : tuple of SideInfo
    span : (float, float), s
        The frames analysed.
    sections : tuple of Section
        Kinematics, activations vs EMG, joint moments, contact forces (those with data).
    methods : tuple of MethodSummary
    flags : tuple of Flag
    notes : tuple of str
    body_weight : float or None, N
    origin : str
        ``myoforce run`` or ``myoforce report DIR``.
    """

    title: str
    trial_source: str
    model_path: str
    metrics: Mapping[str, Any]
    side_rule: str
    sides: tuple[SideInfo, ...]
    span: tuple[float, float]
    sections: tuple[Section, ...]
    methods: tuple[MethodSummary, ...]
    flags: tuple[Flag, ...] = ()
    notes: tuple[str, ...] = ()
    body_weight: float | None = None
    origin: str = "myoforce run"
    extra: Mapping[str, Any] = field(default_factory=dict)
