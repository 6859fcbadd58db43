"""Figures of the report (matplotlib, imported lazily; no pyplot state).

They draw what they are given (:mod:`myoforce.report.content`): a :class:`~myoforce.report.content.Panel`
against time (s) with the stance of its side shaded, or over the gait cycle (0-100 %) as mean ± SD
with stance (0 to the mean foot off) shaded. Units are on every axis, as the content states them.
"""

from __future__ import annotations

import base64
import io
from typing import Mapping, Sequence

import numpy as np

__all__ = [
    "method_colors", "new_axes", "shade_stance", "shade_stance_cycle", "plot_panel", "panels_figure",
    "figure_xlim", "plot_metric_matrix", "plot_compute_time", "to_png_base64", "CYCLE_LABEL", "TIME_LABEL",
]

EMG_COLOR = "0.55"
STANCE_COLOR = "#e8eef7"
BAND_COLOR = "#f6d9a8"
TIME_LABEL = "time (s)"
CYCLE_LABEL = "gait cycle (%)"


def _figure(figsize):
    from matplotlib.figure import Figure

    return Figure(figsize=figsize, layout="constrained")


def new_axes(figsize=(6.0, 3.5)):
    """A new figure with one axes (no pyplot, so nothing global is touched)."""
    return _figure(figsize).add_subplot()


def _legend_entries(axes) -> tuple[list, list]:
    """Legend handles and labels of several axes, each label once, in order of appearance."""
    handles, labels = [], []
    for ax in axes:
        for h, lab in zip(*ax.get_legend_handles_labels()):
            if lab not in labels and not lab.startswith("_"):
                handles.append(h)
                labels.append(lab)
    return handles, labels


def method_colors(methods: Sequence[str]) -> dict[str, tuple]:
    """One stable colour per method (matplotlib's tab10, then tab20)."""
    from matplotlib import colormaps

    cmap = colormaps["tab10" if len(methods) <= 10 else "tab20"]
    return {m: cmap(i % cmap.N) for i, m in enumerate(methods)}


def shade_stance(ax, stance: Sequence[tuple[float, float]] = (), side: str | None = None) -> None:
    """Shade stance intervals (s) lightly; labelled once."""
    label = f"stance ({side.lower()})" if side else "stance"
    for i, (a, b) in enumerate(stance):
        ax.axvspan(a, b, color=STANCE_COLOR, zorder=0, lw=0, label=label if i == 0 else None)


def shade_stance_cycle(ax, foot_off: float | None, side: str | None = None) -> None:
    """Shade stance, 0 % to the mean foot off (% of the cycle); swing is left white."""
    if foot_off is None:
        return
    ax.axvspan(0.0, foot_off, color=STANCE_COLOR, zorder=0, lw=0,
               label=f"stance ({side.lower()})" if side else "stance")
    ax.axvline(foot_off, color="0.6", lw=0.6, ls=":", zorder=0)


def _draw_time(ax, tr, color):
    if tr.time is None or tr.values is None:
        return
    if tr.role == "emg":
        ax.fill_between(tr.time, 0, np.nan_to_num(tr.values), color=EMG_COLOR, alpha=0.35, lw=0, label=tr.label)
    elif tr.role in ("id", "measured"):
        ax.plot(tr.time, tr.values, color="k", lw=1.8, ls="--", label=tr.label)
    elif tr.role == "kinematics":
        ax.plot(tr.time, tr.values, color="k", lw=1.6, label=tr.label)
    else:
        ax.plot(tr.time, tr.values, color=color, lw=1.2, label=tr.label)


def _draw_cycle(ax, tr, color):
    c = tr.cycle
    if c is None:
        return
    lo, hi = c.mean - c.sd, c.mean + c.sd
    has_sd = np.isfinite(c.sd).any()
    if tr.role == "emg":
        ax.fill_between(c.percent, 0, np.nan_to_num(c.mean), color=EMG_COLOR, alpha=0.35, lw=0, label=tr.label)
        if has_sd:
            ax.plot(c.percent, hi, color=EMG_COLOR, lw=0.6, ls=":")
        return
    col, ls, lw = ((("k", "--", 1.8) if tr.role in ("id", "measured") else ("k", "-", 1.6))
                   if tr.role in ("id", "kinematics", "measured") else (color, "-", 1.2))
    if has_sd:
        ax.fill_between(c.percent, lo, hi, color=col if col != "k" else "0.5", alpha=0.18, lw=0)
    ax.plot(c.percent, c.mean, color=col, lw=lw, ls=ls, label=tr.label)


def plot_panel(panel, *, ax=None, x: str = "time", colors=None, stance=(), foot_off=None, xlim=None):
    """Draw one :class:`~myoforce.report.content.Panel` on ``ax`` against time or over the gait cycle.

    Parameters
    ----------
    panel : Panel
    x : {"time", "cycle"}
    colors : mapping method -> colour, optional
    stance : sequence of (float, float), s
        Stance intervals of the panel's side (``x="time"``).
    foot_off : float, optional, %
        Mean foot off of the panel's side (``x="cycle"``).
    xlim : (float, float), optional
        The time axis (default: the traces' span); the cycle axis is always 0-100 %.
    """
    ax = ax if ax is not None else new_axes()
    colors = colors or method_colors([t.label for t in panel.traces if t.role == "method"])
    cycle = x == "cycle"
    if cycle:
        shade_stance_cycle(ax, foot_off, panel.side)
    else:
        shade_stance(ax, stance, panel.side)
    if panel.band is not None:
        ax.axhspan(panel.band.low, panel.band.high, color=BAND_COLOR, alpha=0.6, lw=0, zorder=0.5,
                   label=panel.band.label)
    for tr in panel.traces:
        color = colors.get(tr.label.removesuffix(" muscles"), "tab:blue")
        (_draw_cycle if cycle else _draw_time)(ax, tr, color)
    for k, bar in enumerate(panel.onoff):
        y = -0.07 * (k + 1)
        col = "k" if bar.role == "emg" else colors.get(bar.label, "tab:blue")
        for a, b in (bar.cycle_intervals if cycle else bar.time_intervals):
            ax.plot([a, b], [y, y], color=col, lw=2.6, solid_capstyle="butt")
    if panel.onoff:
        ax.axhline(0, color="0.75", lw=0.5)
    if cycle:
        ax.set_xlim(0.0, 100.0)
        ax.set_xlabel(CYCLE_LABEL, fontsize=8)
    else:
        if xlim is None:
            ts = [t.time for t in panel.traces if t.time is not None and len(t.time)]
            xlim = (min(float(t[0]) for t in ts), max(float(t[-1]) for t in ts)) if ts else None
        if xlim is not None and xlim[1] > xlim[0]:
            ax.set_xlim(*xlim)
        ax.set_xlabel(TIME_LABEL, fontsize=8)
    if panel.ylim is not None:
        ax.set_ylim(*panel.ylim)
    ax.set_title(panel.title, fontsize=9)
    ax.set_ylabel(panel.ylabel, fontsize=7.5)
    ax.tick_params(labelsize=7)
    return ax


def panels_figure(panels, *, x: str = "time", stance: Mapping[str, Sequence] | None = None,
                  foot_off: Mapping[str, float | None] | None = None, ncols: int = 3, xlim=None,
                  methods: Sequence[str] | None = None):
    """Small multiples of ``panels`` (one axes each), one legend above.

    ``stance``: side -> stance intervals (s); ``foot_off``: side -> mean foot off (%).
    """
    from matplotlib.figure import Figure

    n = len(panels)
    ncols = max(1, min(ncols, n))
    nrows = max(1, int(np.ceil(n / ncols)))
    row_h = 2.3 if ncols >= 4 else 2.8
    height = row_h * nrows + 0.7
    # fixed margins, not constrained layout: with tens of panels the layout engine costs more than drawing
    fig = Figure(figsize=(11.0, height))
    fig.subplots_adjust(left=0.075 if ncols >= 4 else 0.07, right=0.99, bottom=0.45 / height,
                        top=1.0 - 0.62 / height, wspace=0.42, hspace=0.48 * 2.8 / row_h)
    axes = fig.subplots(nrows, ncols, squeeze=False)
    names = list(methods) if methods else list(dict.fromkeys(
        t.label.removesuffix(" muscles") for p in panels for t in p.traces if t.role == "method"))
    colors = method_colors(names)
    for k, p in enumerate(panels):
        ax = axes.flat[k]
        plot_panel(p, ax=ax, x=x, colors=colors, stance=(stance or {}).get(p.side, ()),
                   foot_off=(foot_off or {}).get(p.side), xlim=xlim)
        if k < n - ncols:
            ax.set_xlabel("")
    for ax in list(axes.flat)[n:]:
        ax.set_visible(False)
    handles, labels = _legend_entries(list(axes.flat)[:n])
    if labels:
        fig.legend(handles, labels, loc="upper center", bbox_to_anchor=(0.5, 1.0), ncols=min(len(labels), 6),
                   fontsize=8, frameon=False)
    return fig


def figure_xlim(fig) -> tuple[float, float]:
    """The x range of a figure's visible axes (their union), as drawn."""
    lims = [ax.get_xlim() for ax in fig.axes if ax.get_visible() and ax.has_data()]
    if not lims:
        return (float("nan"), float("nan"))
    return float(min(a for a, _ in lims)), float(max(b for _, b in lims))


def plot_metric_matrix(values, methods: Sequence[str], muscles: Sequence[str], *, label="Pearson r", vmin=-1.0,
                       vmax=1.0, ax=None, cmap="RdBu_r"):
    """Heat map of a per-muscle metric, methods as rows, muscles as columns, values printed.

    Parameters
    ----------
    values : ndarray of shape (n_methods, n_muscles)
        NaN where undefined (drawn blank).
    """
    values = np.asarray(values, dtype=float)
    if ax is None:
        ax = new_axes((min(11.0, 1.2 + 0.6 * len(muscles)), 0.9 + 0.42 * len(methods)))
    im = ax.imshow(np.ma.masked_invalid(values), cmap=cmap, vmin=vmin, vmax=vmax, aspect="auto")
    ax.set_xticks(range(len(muscles)), [m.removesuffix("_r").removesuffix("_l") for m in muscles],
                  rotation=45, ha="right", fontsize=7)
    ax.set_yticks(range(len(methods)), methods, fontsize=8)
    for i in range(values.shape[0]):
        for j in range(values.shape[1]):
            if np.isfinite(values[i, j]):
                ax.text(j, i, f"{values[i, j]:.2f}", ha="center", va="center", fontsize=6.5,
                        color="white" if abs(values[i, j]) > 0.6 * max(abs(vmin), abs(vmax)) else "black")
    ax.figure.colorbar(im, ax=ax, label=label, shrink=0.9)
    ax.set_xlabel("muscle", fontsize=8)
    return ax


def plot_compute_time(methods: Sequence[str], seconds: Sequence[float], statuses: Sequence[str], *, ax=None):
    """Horizontal bars of compute time (s, log scale); failed methods hatched and labelled."""
    if ax is None:
        ax = new_axes((6.5, max(1.4, 0.6 + 0.32 * len(methods))))
    colors = method_colors(list(methods))
    y = np.arange(len(methods))
    s = np.maximum(np.asarray(seconds, dtype=float), 1e-4)
    for k, (m, st) in enumerate(zip(methods, statuses)):
        ax.barh(k, s[k], color="white" if st == "failed" else colors[m], edgecolor=colors[m],
                hatch="//" if st == "failed" else None)
        ax.text(s[k] * 1.08, k, f"{seconds[k]:.3g} s" + ("  (failed)" if st == "failed" else ""),
                va="center", fontsize=7)
    ax.set_yticks(y, methods, fontsize=8)
    ax.invert_yaxis()
    ax.set_xscale("log")
    ax.set_xlim(min(1e-3, s.min() / 2), s.max() * 8)
    ax.set_xlabel("compute time (s, log scale)", fontsize=8)
    ax.tick_params(labelsize=7)
    return ax


def to_png_base64(fig, dpi: int = 100) -> str:
    """The figure as a base64-encoded PNG (for ``<img src="data:image/png;base64,...">``)."""
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi, facecolor="white")
    return base64.b64encode(buf.getvalue()).decode("ascii")
