"""The analysed side of a trial, its gait cycles and stance phases, and curves over 0-100 % of the cycle.

Rules (docs/report.md, "Analysed side"):

* **Sides of a model**: the sides that have a foot body (``calcn_r``/``foot_r``/``talus_r``/``toes_r``
  and the same with ``_l``); a model without foot bodies: the sides its muscles' names end with
  (``_r``/``_l``); neither: both sides.
* **Default side** (``--side`` not given, or ``auto``): a one-leg model's side; for a two-leg model
  every side with at least one complete gait cycle (two foot strikes of that side inside the
  analysed time span), in the order right, left; when neither side has a complete cycle, both.
* ``--side r|l|both`` is taken as given; a side the model has no leg for is an error.
* **Which side a channel belongs to**: the side its name carries as a ``_r``/``_l`` (or ``r_``/``l_``)
  part (``hip_flexion_r``, ``knee_r_on_tibia_r_in_tibia_r``, ``R_Soleus``); channels without one
  (``pelvis_tilt``, ``lumbar_extension``) belong to the first analysed side.
* **Stance** of a side: from each of its foot strikes to its next foot off; a foot off with no
  strike before it inside the span starts at the span's start, a last strike with no foot off after
  it ends at the span's end.
* **Cycle curves**: every complete cycle of the channel's side inside the span, time-normalized to
  101 samples (0, 1, ..., 100 % of the cycle, :func:`myoforce.signal.cycles.time_normalize`, linear),
  mean and sample SD (ddof = 1; undefined, NaN, with a single cycle) over the cycles, NaN samples
  (frames a method did not solve) left out of the mean.
"""

from __future__ import annotations

import contextlib
import re
import warnings
from dataclasses import dataclass
from typing import Iterable, Sequence

import numpy as np

from ..data import Events, TimeSeries
from ..data.events import FOOT_OFF, FOOT_STRIKE
from ..report.content import CycleCurve

__all__ = ["SIDE_NAMES", "SideChoice", "side_of", "model_sides", "choose_sides",
           "complete_cycles", "stance_intervals", "cycle_stats", "mean_foot_off"]

#: ``--side`` values -> the sides analysed (Events contexts)
SIDE_NAMES = {"r": ("Right",), "l": ("Left",), "both": ("Right", "Left")}

_SIDE_PART = re.compile(r"(?:^|_)([rl])(?:_|$)", re.IGNORECASE)
_FOOT = re.compile(r"^(calcn|foot|talus|toes)_([rl])$")


def side_of(name: str) -> str | None:
    """``"Right"``/``"Left"`` from a ``_r``/``_l`` (or leading ``r_``/``l_``) part of ``name``, else None."""
    m = _SIDE_PART.search(name)
    if m is None:
        return None
    return "Right" if m.group(1).lower() == "r" else "Left"


def model_sides(body_names: Iterable[str], muscle_names: Iterable[str] = ()) -> tuple[str, ...]:
    """The legs of a model, ``("Right", "Left")`` order (module docstring)."""
    feet = {("Right" if m.group(2) == "r" else "Left") for m in map(_FOOT.match, body_names) if m}
    if not feet:
        feet = {s for s in map(side_of, muscle_names) if s is not None}
    return tuple(s for s in ("Right", "Left") if s in feet) or ("Right", "Left")


@dataclass(frozen=True)
class SideChoice:
    """The analysed sides and the sentence saying why (for the report and metrics.json)."""

    sides: tuple[str, ...]
    rule: str
    requested: str | None = None

    def as_dict(self) -> dict:
        return {"sides": list(self.sides), "rule": self.rule, "requested": self.requested}


def complete_cycles(events: Events, side: str, span: tuple[float, float]):
    """The complete gait cycles (:class:`~myoforce.signal.cycles.GaitCycle`) of ``side`` inside ``span`` (s)."""
    from ..signal.cycles import gait_cycles

    t0, t1 = span
    return tuple(c for c in gait_cycles(events, side) if c.start >= t0 - 1e-9 and c.stop <= t1 + 1e-9)


def choose_sides(requested: str | None, legs: Sequence[str], events: Events,
                 span: tuple[float, float]) -> SideChoice:
    """The analysed sides (module docstring).

    Parameters
    ----------
    requested : {"r", "l", "both", "auto"} or None
    legs : sequence of str
        :func:`model_sides` of the model.
    events : Events
    span : (float, float), s
        The frames analysed.

    Raises
    ------
    ValueError
        An unknown ``requested``, or a side the model has no leg for.
    """
    legs = tuple(legs)
    if requested not in (None, "auto"):
        if requested not in SIDE_NAMES:
            raise ValueError(f"side must be one of r, l, both or auto, got {requested!r}")
        missing = [s for s in SIDE_NAMES[requested] if s not in legs]
        if missing:
            raise ValueError(f"side {requested!r}: the model has no {' or '.join(missing).lower()} leg "
                             f"(its legs: {', '.join(legs).lower()})")
        return SideChoice(SIDE_NAMES[requested], f"as requested (side = {requested})", requested)
    if len(legs) == 1:
        return SideChoice(legs, f"the model's only leg ({legs[0].lower()})", requested)
    with_cycles = tuple(s for s in legs if complete_cycles(events, s, span))
    if with_cycles:
        n = {s: len(complete_cycles(events, s, span)) for s in with_cycles}
        return SideChoice(with_cycles, "every side of the model with a complete gait cycle in the trial ("
                          + ", ".join(f"{s.lower()}: {n[s]}" for s in with_cycles) + ")", requested)
    return SideChoice(legs, "both legs of the model (no side has a complete gait cycle in the trial)", requested)


def stance_intervals(events: Events, side: str, span: tuple[float, float] | None = None) -> list[tuple[float, float]]:
    """(start, end) of every stance of ``side`` (module docstring), s; only whole intervals without ``span``."""
    strikes = np.sort(events.select(FOOT_STRIKE, side))
    offs = np.sort(events.select(FOOT_OFF, side))
    out = []
    if span is not None and offs.size and (not strikes.size or offs[0] < strikes[0]) and offs[0] > span[0]:
        out.append((float(span[0]), float(offs[0])))
    for k, t in enumerate(strikes):
        nxt = strikes[k + 1] if k + 1 < strikes.size else np.inf
        later = offs[(offs > t) & (offs < nxt)]
        if later.size:
            out.append((float(t), float(later[0])))
        elif span is not None and k + 1 == strikes.size and t < span[1]:
            out.append((float(t), float(span[1])))
    if span is not None:
        out = [(max(a, span[0]), min(b, span[1])) for a, b in out if b > span[0] and a < span[1]]
    return out


def mean_foot_off(cycles) -> tuple[float | None, float | None]:
    """Mean and SD (ddof 1, None for one cycle) of the foot off in % of the cycle; (None, None) without one."""
    fo = [100.0 * c.stance_fraction for c in cycles if c.stance_fraction is not None]
    if not fo:
        return None, None
    return float(np.mean(fo)), (float(np.std(fo, ddof=1)) if len(fo) > 1 else None)


def cycle_stats(time: np.ndarray, values: np.ndarray, cycles) -> CycleCurve | None:
    """Mean ± SD of one channel over ``cycles`` (module docstring); None without a cycle inside ``time``.

    Parameters
    ----------
    time : ndarray of shape (n_frames,), s
    values : ndarray of shape (n_frames,)
        NaN where undefined (an unsolved frame).
    cycles : sequence of GaitCycle
    """
    from ..signal.cycles import N_CYCLE_SAMPLES, time_normalize

    time = np.asarray(time, dtype=float)
    values = np.asarray(values, dtype=float)
    if time.size < 2:
        return None
    ts = TimeSeries(time, values.reshape(-1, 1), ["x"], "1")
    rows = [time_normalize(ts, c).values[:, 0] for c in cycles
            if c.start >= time[0] - 1e-9 and c.stop <= time[-1] + 1e-9]
    if not rows:
        return None
    stack = np.vstack(rows)
    with _quiet():
        mean = np.nanmean(stack, axis=0)
        sd = np.nanstd(stack, axis=0, ddof=1) if len(rows) > 1 else np.full(stack.shape[1], np.nan)
    return CycleCurve(np.linspace(0.0, 100.0, N_CYCLE_SAMPLES), mean, sd, len(rows))


@contextlib.contextmanager
def _quiet():
    """No "mean of empty slice" warning where every cycle is NaN at a sample (that sample stays NaN)."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        yield
