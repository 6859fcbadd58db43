"""The tracking report of ``myoforce track``: one self-contained HTML page (figures as base64 PNG).

It draws a :class:`TrackReportContent` that the pipeline filled (no physics here): the measured
data, the initial guess (torque-driven tracking and static optimization) and the muscle-driven
result, with the paper's metrics (Moissenet et al. 2019) for both. Every number of a table is
taken from ``content.metrics`` (the content of ``track.json``'s ``metrics``) and carries
``data-key`` with its JSON path.
"""

from __future__ import annotations

import datetime as _dt
import html
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np

__all__ = ["TrackReportContent", "render_track_report", "write_track_report"]

_COLORS = {"measured": "0.2", "initial guess": "#e08a1e", "result": "#1f5fa8", "EMG": "0.55"}


@dataclass(frozen=True, eq=False)
class TrackReportContent:
    """What the tracking report shows.

    time : (n_nodes,) s; coordinates : names; rotational : (n_coordinates,) bool;
    q_measured, q_guess, q_result : (n_nodes, n_coordinates) rad or m;
    grf_measured, grf_guess, grf_result : (n_nodes, 2) N (x, y);
    emg : mapping muscle -> (n_nodes,) 1, the EMG its excitation tracks;
    guess_activations, result_excitations, result_activations : mapping muscle -> (n_nodes,);
    result_forces : mapping muscle -> (n_nodes,) N; stance : (start, stop) s of the stance;
    metrics : {"initial_guess": ..., "result": ...} (``track_metrics``); summary : status lines.
    """

    title: str
    time: np.ndarray
    coordinates: Sequence[str]
    rotational: np.ndarray
    q_measured: np.ndarray
    q_guess: np.ndarray
    q_result: np.ndarray
    grf_measured: np.ndarray
    grf_guess: np.ndarray
    grf_result: np.ndarray
    emg: Mapping[str, np.ndarray]
    guess_activations: Mapping[str, np.ndarray]
    result_excitations: Mapping[str, np.ndarray]
    result_activations: Mapping[str, np.ndarray]
    result_forces: Mapping[str, np.ndarray]
    stance: tuple[float, float] | None
    metrics: Mapping[str, Any]
    summary: Mapping[str, Any] = field(default_factory=dict)
    notes: Sequence[str] = ()


def _css() -> str:
    from .html import _CSS

    return _CSS


def _fmt(x, digits=2) -> str:
    from .html import format_value

    return format_value(x, digits)


def _cell(metrics, path: str, digits: int = 2) -> str:
    node: Any = metrics
    for part in path.split("/"):
        node = node.get(part) if isinstance(node, Mapping) else None
    return f'<td data-key="{html.escape(path)}">{_fmt(node, digits)}</td>'


def _img(fig, alt: str, caption: str) -> str:
    from .figures import to_png_base64

    return (f'<figure><img alt="{html.escape(alt)}" src="data:image/png;base64,{to_png_base64(fig)}">'
            f"<figcaption>{html.escape(caption)}</figcaption></figure>")


def _grid(n: int, cols: int, height: float = 2.3):
    from matplotlib.figure import Figure

    rows = int(np.ceil(n / cols))
    fig = Figure(figsize=(3.6 * cols, height * rows), layout="constrained")
    return fig, [fig.add_subplot(rows, cols, i + 1) for i in range(n)]


def _shade(ax, stance) -> None:
    if stance is not None:
        ax.axvspan(stance[0], stance[1], color="#e8eef7", zorder=0, lw=0)


def _kinematics_figure(c: TrackReportContent):
    fig, axes = _grid(len(c.coordinates), 3)
    for k, (ax, name) in enumerate(zip(axes, c.coordinates)):
        scale, unit = (180.0 / np.pi, "deg") if c.rotational[k] else (1e3, "mm")
        _shade(ax, c.stance)
        ax.plot(c.time, scale * c.q_measured[:, k], color=_COLORS["measured"], lw=1.4, label="measured (IK)")
        ax.plot(c.time, scale * c.q_guess[:, k], color=_COLORS["initial guess"], lw=1.0, ls="--", label="initial guess")
        ax.plot(c.time, scale * c.q_result[:, k], color=_COLORS["result"], lw=1.2, label="result")
        ax.set_title(name, fontsize=9)
        ax.set_ylabel(unit, fontsize=8)
        ax.tick_params(labelsize=7)
    axes[0].legend(fontsize=7)
    for ax in axes[-3:]:
        ax.set_xlabel("time (s)", fontsize=8)
    return fig


def _grf_figure(c: TrackReportContent):
    fig, axes = _grid(2, 2, 2.6)
    for k, (ax, comp) in enumerate(zip(axes, ("anterior-posterior (x)", "vertical (y)"))):
        _shade(ax, c.stance)
        ax.plot(c.time, c.grf_measured[:, k], color=_COLORS["measured"], lw=1.4, label="measured (plates)")
        ax.plot(c.time, c.grf_guess[:, k], color=_COLORS["initial guess"], lw=1.0, ls="--", label="initial guess")
        ax.plot(c.time, c.grf_result[:, k], color=_COLORS["result"], lw=1.2, label="result")
        ax.set_title(f"GRF {comp}", fontsize=9)
        ax.set_ylabel("N", fontsize=8)
        ax.set_xlabel("time (s)", fontsize=8)
        ax.tick_params(labelsize=7)
    axes[0].legend(fontsize=7)
    return fig


def _muscle_figure(c: TrackReportContent, what: str):
    names = list(c.result_excitations)
    fig, axes = _grid(len(names), 4, 2.0)
    for ax, m in zip(axes, names):
        _shade(ax, c.stance)
        if what == "excitations":
            if m in c.emg:
                ax.fill_between(c.time, 0, c.emg[m], color=_COLORS["EMG"], alpha=0.35, lw=0, label="EMG")
            ax.plot(c.time, c.guess_activations[m], color=_COLORS["initial guess"], lw=1.0, ls="--",
                    label="initial guess (SO activation)")
            ax.plot(c.time, c.result_excitations[m], color=_COLORS["result"], lw=1.2, label="excitation")
            ax.plot(c.time, c.result_activations[m], color=_COLORS["result"], lw=0.8, ls=":", label="activation")
            ax.set_ylim(0, 1.02)
        else:
            ax.plot(c.time, c.result_forces[m], color=_COLORS["result"], lw=1.2)
            ax.set_ylabel("N", fontsize=7)
        ax.set_title(m + ("" if m in c.emg or what != "excitations" else " (no EMG)"), fontsize=8)
        ax.tick_params(labelsize=6)
    if what == "excitations":  # the force panels carry no labelled lines
        axes[0].legend(fontsize=6)
    return fig


def _metrics_table(c: TrackReportContent) -> str:
    rows = [("mean joint-angle RMSE (deg)", "joint_angle_rmse_deg", "1.9"),
            ("pelvis translations RMSE (mm)", "pelvis_translation_rmse_mm", "5.4"),
            ("GRF RMSE (N)", "grf_rmse_N", "17.3"), ("GRF R²", "grf_r2", "0.97"),
            ("excitation CC vs EMG (%)", "excitation_cc_percent", "76.8"),
            ("excitation R² vs EMG", "excitation_r2", "—"),
            ("sagittal marker RMSE (mm)", "marker_rmse_mm", "—")]
    out = ["<table><tr><th class='l'>metric</th><th>initial guess</th><th>result</th>"
           "<th>Moissenet et al. 2019</th></tr>"]
    for label, key, paper in rows:
        out.append(f"<tr><td class='l'>{label}</td>{_cell(c.metrics, 'initial_guess/' + key)}"
                   f"{_cell(c.metrics, 'result/' + key)}<td>{paper}</td></tr>")
    out.append("</table>")
    return "".join(out)


def _coordinate_table(c: TrackReportContent) -> str:
    out = ["<table><tr><th class='l'>coordinate</th><th>unit</th><th>RMSE guess</th><th>RMSE result</th>"
           "<th>R² guess</th><th>R² result</th></tr>"]
    for name in c.coordinates:
        unit = c.metrics.get("result", {}).get("coordinates", {}).get(name, {}).get("unit", "")
        out.append(f"<tr><td class='l'>{html.escape(name)}</td><td>{unit}</td>"
                   f"{_cell(c.metrics, f'initial_guess/coordinates/{name}/rmse')}"
                   f"{_cell(c.metrics, f'result/coordinates/{name}/rmse')}"
                   f"{_cell(c.metrics, f'initial_guess/coordinates/{name}/r2', 3)}"
                   f"{_cell(c.metrics, f'result/coordinates/{name}/r2', 3)}</tr>")
    out.append("</table>")
    return "".join(out)


def _emg_table(c: TrackReportContent) -> str:
    emg = c.metrics.get("result", {}).get("emg", {})
    if not emg:
        return "<p class='note'>No EMG-tracked muscles.</p>"
    out = ["<table><tr><th class='l'>muscle</th><th class='l'>EMG channel</th><th>CC guess (%)</th>"
           "<th>CC result (%)</th><th>R² guess</th><th>R² result</th></tr>"]
    for m, v in emg.items():
        out.append(f"<tr><td class='l'>{html.escape(m)}</td><td class='l'>{html.escape(v['channel'])}</td>"
                   f"{_cell(c.metrics, f'initial_guess/emg/{m}/cc_percent', 1)}"
                   f"{_cell(c.metrics, f'result/emg/{m}/cc_percent', 1)}"
                   f"{_cell(c.metrics, f'initial_guess/emg/{m}/r2', 2)}{_cell(c.metrics, f'result/emg/{m}/r2', 2)}</tr>")
    out.append("</table>")
    return "".join(out)


def render_track_report(content: TrackReportContent) -> str:
    """The tracking report as one HTML document."""
    c = content
    s = c.summary
    status = html.escape(str(s.get("status", "")))
    ok = "status-ok" if s.get("success") else "status-failed"
    lines = "".join(f"<tr><td class='l'>{html.escape(str(k))}</td><td class='l'>{html.escape(str(v))}</td></tr>"
                    for k, v in s.items() if k not in ("violation_report",))
    viol = s.get("violation_report") or ""
    parts = [
        f"<header><h1>{html.escape(c.title)}</h1><div class='sub'>myoforce track · "
        f"{_dt.datetime.now().strftime('%Y-%m-%d %H:%M')}</div></header><main>",
        "<nav><a href='#metrics'>metrics</a><a href='#kinematics'>kinematics</a><a href='#grf'>GRF</a>"
        "<a href='#excitations'>excitations</a><a href='#forces'>forces</a><a href='#run'>run</a></nav>",
        f"<h2 id='metrics'>Tracking errors <span class='{ok}'>{status}</span></h2>",
        "<p class='note'>The paper's metrics (Moissenet et al. 2019: 8 equinus cycles, muscle-driven) for the "
        "initial guess (torque-driven tracking with static-optimization activations) and the result, against "
        "the trial's IK (angles, pelvis), its force plates (GRF, x and y over every node) and its EMG "
        "(excitations of the muscles with EMG; CC = Pearson r).</p>",
        _metrics_table(c), "<h3>Per coordinate</h3>", _coordinate_table(c),
        "<h3>Excitations vs EMG</h3>", _emg_table(c),
        "<h2 id='kinematics'>Kinematics</h2>",
        _img(_kinematics_figure(c), "kinematics", "Coordinates: measured (IK), initial guess and result; stance shaded."),
        "<h2 id='grf'>Ground reaction</h2>",
        _img(_grf_figure(c), "ground reaction", "Ground reaction force on the foot, N."),
        "<h2 id='excitations'>Excitations and activations</h2>",
        _img(_muscle_figure(c, "excitations"), "excitations",
             "EMG (grey), initial-guess activations (dashed), result excitations (solid) and activations (dotted)."),
        "<h2 id='forces'>Musculotendon forces</h2>",
        _img(_muscle_figure(c, "forces"), "forces", "Musculotendon forces of the result, N."),
        "<h2 id='run'>The run</h2>", f"<table>{lines}</table>",
    ]
    if viol:
        parts.append(f"<div class='note warn'><b>Constraint violations</b><pre>{html.escape(viol)}</pre></div>")
    for n in c.notes:
        parts.append(f"<p class='note'>{html.escape(n)}</p>")
    parts.append("</main>")
    return ("<!DOCTYPE html><html lang='en'><head><meta charset='utf-8'>"
            f"<title>{html.escape(c.title)}</title><style>{_css()}</style></head><body>"
            + "".join(parts) + "</body></html>")


def write_track_report(path, content: TrackReportContent) -> Path:
    """Render the tracking report and write it atomically to ``path``."""
    from ..io.atomic import atomic_write

    path = Path(path)
    text = render_track_report(content)
    with atomic_write(path) as fh:
        fh.write(text)
    return path
