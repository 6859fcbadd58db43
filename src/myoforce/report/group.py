"""The group report of a batch: ONE self-contained HTML file (figures embedded as base64 PNG).

It draws a :class:`GroupContent` (computed by :mod:`myoforce.pipeline.batch.group` from the trial
folders): per method, mean ± SD over every gait cycle of every subject of the activations beside
the EMG envelopes and of the joint contact forces in body weights; the inverse-dynamics joint
moments in N·m/kg; per-subject tables of the metrics; the plausibility flags the trials recorded;
the failed trials with their errors. It computes nothing itself.
"""

from __future__ import annotations

import datetime as _dt
import html
from dataclasses import dataclass, field
from pathlib import Path
from typing import Mapping, Sequence

import numpy as np

__all__ = ["CycleBand", "MethodGroup", "SubjectRow", "GroupContent", "render_group_report", "write_group_report"]


@dataclass(frozen=True, eq=False)
class CycleBand:
    """Mean and SD of one curve over gait cycles, on 0-100 % of the cycle.

    Attributes
    ----------
    mean, sd : ndarray of shape (n_samples,)
        In the curve's unit (``unit``); SD is the sample SD (ddof=1), 0 for one cycle.
    n_cycles : int
    n_subjects : int
    unit : str
    """

    mean: np.ndarray
    sd: np.ndarray
    n_cycles: int
    n_subjects: int
    unit: str = ""


@dataclass(frozen=True, eq=False)
class MethodGroup:
    """One method over the group: activations (1), EMG envelopes (1) and contact forces (BW)."""

    method: str
    activations: Mapping[str, CycleBand] = field(default_factory=dict)
    emg: Mapping[str, CycleBand] = field(default_factory=dict)
    contact_bw: Mapping[str, CycleBand] = field(default_factory=dict)


@dataclass(frozen=True, eq=False)
class SubjectRow:
    """One subject x method row of the per-subject table (means ± SD over the subject's trials)."""

    subject: str
    method: str
    n_trials: int
    n_cycles: int
    frames_solved_percent: float | None
    values: Mapping[str, tuple[float | None, float | None]]   # column -> (mean, SD)


@dataclass(frozen=True, eq=False)
class GroupContent:
    """Everything the group report shows.

    Attributes
    ----------
    title : str
    percent : ndarray of shape (n_samples,)
        0-100 % of the gait cycle.
    moments_per_kg : mapping of str to CycleBand
        Inverse-dynamics moment per coordinate, N*m/kg (N/kg for translations).
    methods : sequence of MethodGroup
    subject_rows : sequence of SubjectRow
    columns : sequence of (key, heading)
        Columns of ``SubjectRow.values``, in order.
    trials : sequence of mapping
        One per trial: subject, trial, status, error_type, error, n_cycles.
    flags : sequence of mapping
        subject, trial, method, text: the plausibility flags of the trials' metrics.json.
    notes : sequence of str
    """

    title: str
    percent: np.ndarray
    moments_per_kg: Mapping[str, CycleBand]
    methods: Sequence[MethodGroup]
    subject_rows: Sequence[SubjectRow]
    columns: Sequence[tuple[str, str]]
    trials: Sequence[Mapping]
    flags: Sequence[Mapping]
    notes: Sequence[str] = ()


def _band(ax, x, band: CycleBand, color, label: str, dashed: bool = False) -> None:
    ax.fill_between(x, band.mean - band.sd, band.mean + band.sd, color=color, alpha=0.18, lw=0)
    ax.plot(x, band.mean, color=color, lw=1.6, ls="--" if dashed else "-", label=label)


def _grid(n: int, ncols: int, cell=(3.1, 2.1)):
    from matplotlib.figure import Figure

    ncols = max(1, min(ncols, n))
    nrows = int(np.ceil(n / ncols))
    fig = Figure(figsize=(cell[0] * ncols + 0.6, cell[1] * nrows + 0.9))
    axes = [fig.add_subplot(nrows, ncols, i + 1) for i in range(n)]
    fig.subplots_adjust(left=0.07, right=0.98, bottom=0.55 / (cell[1] * nrows + 0.9) + 0.05,
                        top=1 - 0.45 / (cell[1] * nrows + 0.9), hspace=0.55, wspace=0.3)
    return fig, axes


def _finish(fig, axes, ylabel: str) -> None:
    for ax in axes:
        ax.set_xlim(0, 100)
        ax.set_xlabel("gait cycle (%)", fontsize=8)
        ax.set_ylabel(ylabel, fontsize=8)
        ax.tick_params(labelsize=7)
    from .figures import _legend_entries

    handles, labels = _legend_entries(axes)
    if handles:
        fig.legend(handles, labels, loc="upper right", fontsize=8, ncol=min(4, len(labels)), frameon=False)


def activation_group_figure(percent, group: MethodGroup, color):
    muscles = list(group.activations)
    fig, axes = _grid(len(muscles), 4)
    for ax, m in zip(axes, muscles):
        if m in group.emg:
            _band(ax, percent, group.emg[m], "0.45", "EMG envelope (mean ± SD)", dashed=True)
        b = group.activations[m]
        _band(ax, percent, b, color, f"{group.method} activation (mean ± SD)")
        ax.set_title(f"{m}  (n={b.n_cycles} cycles, {b.n_subjects} subj.)", fontsize=8)
        ax.set_ylim(bottom=0)
    _finish(fig, axes, "activation / EMG (1)")
    return fig


def contact_group_figure(percent, groups: Sequence[MethodGroup], colors):
    joints = sorted({j for g in groups for j in g.contact_bw})
    fig, axes = _grid(len(joints), 3, cell=(3.8, 2.5))
    for ax, j in zip(axes, joints):
        for g in groups:
            if j in g.contact_bw:
                _band(ax, percent, g.contact_bw[j], colors[g.method], g.method)
        ax.set_title(j, fontsize=8)
    _finish(fig, axes, "contact force (BW)")
    return fig


def moment_group_figure(percent, moments: Mapping[str, CycleBand]):
    coords = list(moments)
    fig, axes = _grid(len(coords), 4)
    for ax, c in zip(axes, coords):
        b = moments[c]
        _band(ax, percent, b, "C0", "inverse dynamics (mean ± SD)")
        ax.axhline(0, color="0.7", lw=0.6)
        ax.set_title(f"{c}  (n={b.n_cycles})", fontsize=8)
        ax.set_ylabel(b.unit, fontsize=8)
    _finish(fig, axes, "")
    for ax, c in zip(axes, coords):
        ax.set_ylabel(f"moment ({moments[c].unit})", fontsize=8)
    return fig


def _fmt(v, digits=3) -> str:
    if v is None or (isinstance(v, float) and not np.isfinite(v)):
        return "–"
    return f"{v:.{digits}g}" if abs(v) < 1e4 else f"{v:.0f}"


def _pm(mean, sd) -> str:
    if mean is None:
        return "–"
    return _fmt(mean) + ("" if sd is None else f" ± {_fmt(sd, 2)}")


def render_group_report(content: GroupContent) -> str:
    """The group report of ``content`` as one HTML string."""
    from matplotlib import colormaps

    from .figures import to_png_base64
    from .html import _CSS, _SCRIPT

    def img(fig, alt, caption):
        return (f"<figure><img alt='{html.escape(alt)}' src='data:image/png;base64,{to_png_base64(fig)}'>"
                f"<figcaption>{caption}</figcaption></figure>")

    cmap = colormaps["tab10"]
    colors = {g.method: cmap(i % 10) for i, g in enumerate(content.methods)}
    x = content.percent
    now = _dt.datetime.now(_dt.timezone.utc).strftime("%Y-%m-%d %H:%M UTC")
    n_ok = sum(t["status"] != "failed" for t in content.trials)
    n_failed = len(content.trials) - n_ok
    subjects = sorted({t["subject"] for t in content.trials})
    p = [f"<header><h1>myoforce — group report</h1><div class='sub'>{html.escape(content.title)} · "
         f"{len(subjects)} subjects · {len(content.trials)} trials ({n_ok} done, {n_failed} failed) · "
         f"{len(content.methods)} methods · generated {now}</div></header><main>",
         "<nav><a href='#trials'>Trials</a><a href='#subjects'>Per subject</a><a href='#activations'>Activations vs EMG</a>"
         "<a href='#moments'>Joint moments</a><a href='#contact'>Contact forces</a><a href='#flags'>Plausibility flags</a></nav>"]
    for note in content.notes:
        p.append(f"<p class='note'>{html.escape(note)}</p>")
    # trials
    p.append("<h2 id='trials'>Trials</h2>")
    if n_failed:
        p.append(f"<div class='note warn' id='failed'><b>{n_failed} of {len(content.trials)} trials failed</b>; "
                 "their errors are below and in batch_summary.json.</div>")
    rows = "".join(
        f"<tr><td class='l'>{html.escape(t['subject'])}</td><td class='l'>{html.escape(t['trial'])}</td>"
        f"<td class='l status-{'failed' if t['status'] == 'failed' else 'ok'}'>{html.escape(t['status'])}</td>"
        f"<td>{t.get('n_cycles', 0)}</td><td class='msg'>"
        f"{html.escape((t.get('error_type') or '') + (': ' if t.get('error') else '') + (t.get('error') or ''))}</td></tr>"
        for t in content.trials)
    p.append("<div class='scroll'><table id='trial-table'><tr><th class='l'>subject</th><th class='l'>trial</th>"
             f"<th class='l'>status</th><th>gait cycles</th><th class='l'>error</th></tr>{rows}</table></div>")
    # subjects
    p.append("<h2 id='subjects'>Per subject</h2><p class='note'>Means ± SD over each subject's trials; r, xcorr and "
             "on/off are the trial means over the muscles with EMG (metrics.json, docs/report.md); peak contact "
             "forces in % body weight.</p>")
    head = "".join(f"<th>{html.escape(h)}</th>" for _, h in content.columns)
    body = "".join(
        f"<tr><td class='l'>{html.escape(r.subject)}</td><td class='l'>{html.escape(r.method)}</td><td>{r.n_trials}</td>"
        f"<td>{r.n_cycles}</td><td>{_fmt(r.frames_solved_percent)}</td>"
        + "".join(f"<td>{_pm(*r.values.get(k, (None, None)))}</td>" for k, _ in content.columns) + "</tr>"
        for r in content.subject_rows)
    p.append("<div class='scroll'><table id='subject-table'><tr><th class='l'>subject</th><th class='l'>method</th>"
             f"<th>trials</th><th>cycles</th><th>frames solved (%)</th>{head}</tr>{body}</table></div>")
    # activations
    p.append("<h2 id='activations'>Activations vs EMG</h2>")
    shown = [g for g in content.methods if g.activations]
    for g in shown:
        p.append(f"<h3>{html.escape(g.method)}</h3>")
        p.append(img(activation_group_figure(x, g, colors[g.method]), f"activations {g.method}",
                     "Mean ± SD over every gait cycle of every subject (foot strike to foot strike of the analysed "
                     "side); dashed grey: the EMG envelopes (peak-normalized per trial) of the same cycles."))
    if not shown:
        p.append("<p class='note'>No method has activations of muscles with EMG on a complete gait cycle.</p>")
    # moments
    p.append("<h2 id='moments'>Joint moments</h2>")
    if content.moments_per_kg:
        p.append(img(moment_group_figure(x, content.moments_per_kg), "joint moments",
                     "Inverse-dynamics generalized forces per kg body mass, mean ± SD over cycles and subjects, "
                     "in OpenSim's sign convention of each coordinate (positive in the direction the coordinate "
                     "increases, e.g. flexion for hip_flexion, dorsiflexion for ankle_angle). The muscles of every "
                     "method balance these with the reserves carrying the rest (their peaks are in each trial's "
                     "report)."))
    else:
        p.append("<p class='note'>No complete gait cycle with joint moments.</p>")
    # contact
    p.append("<h2 id='contact'>Joint contact forces</h2>")
    with_contact = [g for g in content.methods if g.contact_bw]
    if with_contact:
        p.append(img(contact_group_figure(x, with_contact, colors), "contact forces",
                     "Resultant joint reaction force in body weights, mean ± SD over cycles and subjects, per method."))
    else:
        p.append("<p class='note'>No contact forces on a complete gait cycle.</p>")
    # flags
    p.append("<h2 id='flags'>Plausibility flags</h2>")
    if content.flags:
        rows = "".join(f"<tr><td class='l'>{html.escape(f['subject'])}</td><td class='l'>{html.escape(f['trial'])}</td>"
                       f"<td class='l'>{html.escape(f.get('method') or '')}</td><td class='msg'>{html.escape(f['text'])}</td></tr>"
                       for f in content.flags)
        p.append("<div class='scroll'><table id='flag-table'><tr><th class='l'>subject</th><th class='l'>trial</th>"
                 f"<th class='l'>method</th><th class='l'>flag</th></tr>{rows}</table></div>")
    else:
        p.append("<p class='note'>No trial's metrics.json carries plausibility flags.</p>")
    p.append("<footer>Per-trial numbers: batch_summary.csv / batch_summary.json beside this file, and each trial's "
             "folder (metrics.json, report.html, &lt;method&gt;/*.sto).</footer></main>")
    return ("<!DOCTYPE html><html lang='en'><head><meta charset='utf-8'>"
            "<meta name='viewport' content='width=device-width, initial-scale=1'>"
            f"<title>myoforce group report — {html.escape(content.title)}</title><style>{_CSS}</style></head><body>"
            + "".join(p) + f"<script>{_SCRIPT}</script></body></html>")


def write_group_report(path, content: GroupContent) -> Path:
    """Render the group report and write it atomically to ``path``."""
    from ..io.atomic import atomic_write

    path = Path(path)
    text = render_group_report(content)
    with atomic_write(path) as fh:
        fh.write(text)
    return path
