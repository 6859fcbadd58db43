"""On/off intervals of an EMG envelope or an activation: an amplitude threshold on the envelope.

Method (docs/report.md, "EMG on/off"): a sample is *on* when the signal exceeds ``threshold`` times
its own peak over the trial (default 0.2, ``metrics.onoff_threshold``: the same state as the on/off
concordance metric); on and off runs shorter than ``min_duration`` (30 ms) are absorbed by their
neighbours (an off gap shorter than 30 ms inside a burst is bridged first, then on bursts shorter
than 30 ms are dropped). This is the single-threshold family of onset detectors applied to the
linear envelope that Hodges & Bui (1996) compared, with the threshold relative to the trial peak
instead of to a resting baseline, because a walking trial has no rest period.

Reference: Hodges PW, Bui BH (1996). A comparison of computer-based methods for the determination of
onset of muscle contraction using electromyography. Electroencephalogr Clin Neurophysiol
101(6):511-519. doi:10.1016/S0921-884X(96)95190-5
"""

from __future__ import annotations

import numpy as np

__all__ = ["onoff_intervals", "MIN_DURATION_S"]

MIN_DURATION_S = 0.030  #: shortest on burst and shortest off gap kept, s


def _runs(mask: np.ndarray) -> list[tuple[int, int]]:
    edges = np.diff(np.concatenate([[0], mask.astype(np.int8), [0]]))
    return list(zip(np.flatnonzero(edges == 1), np.flatnonzero(edges == -1)))


def onoff_intervals(x, values, *, threshold: float = 0.2, min_duration: float = MIN_DURATION_S,
                    reference: float | None = None) -> list[tuple[float, float]]:
    """(on, off) intervals of ``values`` on the axis ``x`` (s, or % of the cycle).

    Parameters
    ----------
    x : ndarray of shape (n,)
        Increasing sample positions.
    values : ndarray of shape (n,)
        The envelope (or activation); NaN counts as off.
    threshold : float in (0, 1)
        Fraction of the peak (or of ``reference``).
    min_duration : float
        On bursts and off gaps shorter than this (in the unit of ``x``) are absorbed.
    reference : float, optional
        The level the threshold is a fraction of (default the peak of ``values``).

    Returns
    -------
    list of (float, float)
        From the first sample above to the last sample above of each burst.
    """
    x = np.asarray(x, dtype=float)
    v = np.nan_to_num(np.asarray(values, dtype=float), nan=-np.inf)
    if not 0 < threshold < 1:
        raise ValueError(f"threshold must be in (0, 1), got {threshold}")
    peak = float(np.max(v)) if reference is None else float(reference)
    if x.size < 2 or not np.isfinite(peak) or peak <= 0:
        return []
    on = v > threshold * peak
    for i0, i1 in _runs(~on):  # bridge short gaps inside a burst
        if 0 < i0 and i1 < on.size and x[i1] - x[i0 - 1] < min_duration:
            on[i0:i1] = True
    out = []
    for i0, i1 in _runs(on):
        if x[i1 - 1] - x[i0] >= min_duration:
            out.append((float(x[i0]), float(x[i1 - 1])))
    return out
