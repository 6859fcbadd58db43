"""The report: ONE self-contained HTML file (figures embedded as base64 PNG).

It lays out a :class:`~myoforce.report.content.ReportContent` and computes nothing. Every number of a
table is rendered from the content's ``metrics`` (the content of ``metrics.json``); each such cell
carries ``data-key="<json/pointer/path>"`` so that the table and the JSON can be checked against each
other. Each figure carries ``data-axis`` (``time``, ``gait-cycle``, ...) and ``data-xlim`` (its x
range as drawn); the gait-cycle table rows carry ``data-side`` and ``data-stance`` (the shaded
intervals, s). No external resource (script, style sheet, font, image) is referenced.
"""

from __future__ import annotations

import datetime as _dt
import html
import json
import re
from pathlib import Path
from typing import Any, Mapping

import numpy as np

__all__ = ["render_report", "write_report", "format_value"]

_CSS = """
:root{--fg:#1f2933;--muted:#616e7c;--line:#d9e2ec;--bg:#f5f7fa;--ok:#1b7a3a;--warn:#9a6700;--bad:#b42318;}
*{box-sizing:border-box}
body{font-family:-apple-system,"Segoe UI",Roboto,"Helvetica Neue",Arial,sans-serif;color:var(--fg);
 margin:0;background:#fff;line-height:1.45;font-size:14px}
header{background:#102a43;color:#fff;padding:22px 40px 18px}
header h1{margin:0 0 4px;font-size:22px;font-weight:600}
header .sub{color:#bcccdc;font-size:13px}
main{max-width:1180px;margin:0 auto;padding:10px 40px 40px}
nav{margin:14px 0 4px;font-size:13px}
nav a{color:#2f6fb0;margin-right:14px;text-decoration:none}
h2{font-size:18px;margin:30px 0 8px;padding-bottom:4px;border-bottom:2px solid var(--line)}
h3{font-size:15px;margin:18px 0 6px}
p.note,div.note{background:var(--bg);border-left:4px solid #829ab1;padding:8px 12px;margin:10px 0;font-size:13px}
div.note.warn{border-left-color:var(--warn)}
table{border-collapse:collapse;margin:8px 0 14px;font-size:12.5px;width:100%}
th,td{border-bottom:1px solid var(--line);padding:4px 7px;text-align:right;white-space:nowrap}
th{background:var(--bg);font-weight:600;text-align:center}
td.l,th.l{text-align:left}
tr:hover td{background:#fafcff}
.status-ok{color:var(--ok);font-weight:600}.status-partial{color:var(--warn);font-weight:600}
.status-failed{color:var(--bad);font-weight:600}
td.msg{white-space:normal;text-align:left;color:var(--muted);font-size:12px;max-width:520px}
figure{margin:10px 0 18px}
figure img{max-width:100%;border:1px solid var(--line);border-radius:4px}
figcaption{color:var(--muted);font-size:12.5px;margin-top:4px}
pre{background:var(--bg);padding:6px 10px;font-size:11.5px;overflow-x:auto;margin:4px 0 10px}
details{margin:4px 0}
summary{cursor:pointer;font-weight:600}
.scroll{overflow-x:auto}
div.flags{border-left-color:var(--bad)}
div.flags li{margin:2px 0}
table.checks td{white-space:normal;text-align:left}
footer{color:var(--muted);font-size:12px;border-top:1px solid var(--line);padding-top:10px;margin-top:30px}
"""


# After load, each image records the size the browser decoded it to (checked by the headless test).
_SCRIPT = ("window.addEventListener('load',function(){for(var i of document.images)"
           "{i.setAttribute('data-decoded',i.naturalWidth+'x'+i.naturalHeight);}"
           "document.body.setAttribute('data-loaded','yes');});")


def format_value(value: Any, digits: int = 3) -> str:
    """How a metrics.json number appears in the report's tables (``—`` for None)."""
    if value is None:
        return "—"
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        return f"{value:.{digits}f}"
    return html.escape(str(value))


_MISSING = object()


def _get(metrics, key: str, default=None):
    node: Any = metrics
    for part in key.split("/"):
        if not isinstance(node, Mapping) or part not in node:
            return default
        node = node[part]
    return node


def _cell(metrics, key: str, digits: int = 3) -> str:
    """A table cell showing metrics[key]; it carries the key only when metrics.json has it."""
    value = _get(metrics, key, _MISSING)
    if value is _MISSING:
        return "<td>—</td>"
    return f'<td data-key="{html.escape(key)}">{format_value(value, digits)}</td>'


def _img(fig, alt: str, caption: str, axis: str, dpi: int = 100) -> str:
    """A figure embedded as PNG; ``data-axis`` and ``data-xlim`` state the x axis as drawn."""
    from .figures import figure_xlim, to_png_base64

    data = to_png_base64(fig, dpi=dpi)
    attrs = f'data-axis="{axis}"'
    if axis in ("time", "gait-cycle"):
        lo, hi = figure_xlim(fig)
        n = sum(1 for ax in fig.axes if ax.get_visible() and ax.has_data())
        attrs += f' data-xlim="{lo:.6g},{hi:.6g}" data-panels="{n}"'
    return (f'<figure {attrs}>'
            f'<img alt="{html.escape(alt)}" src="data:image/png;base64,{data}">'
            f"<figcaption>{caption}</figcaption></figure>")


def _status(status: str) -> str:
    return f'<span class="status-{html.escape(status.split()[0])}">{html.escape(status)}</span>'


def _method_names(metrics) -> list[str]:
    return list(_get(metrics, "methods", {}) or {})


def _contact_joints(metrics) -> list[str]:
    joints: list[str] = []
    for e in (_get(metrics, "methods", {}) or {}).values():
        joints += [j for j in (e.get("peak_contact") or {}) if j not in joints]
    return joints


def _main_joints(joints) -> list[str]:
    """Hip, knee and ankle (the joints validated against implants) for the summary; else all."""
    main = [j for j in joints if re.match(r"^(hip|knee|walker_knee|ankle)(_|$)", j)]
    return main or list(joints)


def _comparison_table(content, metrics) -> str:
    joints = _main_joints(_contact_joints(metrics))
    head = ("<tr><th class='l' rowspan=2>method</th><th rowspan=2>status</th><th rowspan=2>frames solved</th>"
            "<th colspan=4>vs EMG, mean over muscles</th><th rowspan=2>compute time (s)</th>"
            + (f"<th colspan={len(joints)}>peak contact force (%BW)</th>" if joints else "") + "</tr>"
            "<tr><th>r</th><th>max xcorr</th><th>lag (s)</th><th>on/off (%)</th>"
            + "".join(f"<th title='{html.escape(j)}'>{html.escape(j.split('_on_')[0])}</th>" for j in joints) + "</tr>")
    rows = []
    for res in content.methods:
        base = f"methods/{res.method}"
        e = _get(metrics, base, {}) or {}
        solved = (f'<td><span data-key="{base}/frames_solved">{e["frames_solved"]}</span> / '
                  f'<span data-key="{base}/n_frames">{e["n_frames"]}</span></td>') if "frames_solved" in e else "<td>—</td>"
        cells = [f"<td class='l'><b>{html.escape(res.method)}</b></td>", f"<td>{_status(res.status)}</td>", solved]
        cells += [_cell(metrics, f"{base}/mean/{k}") for k in ("r", "xcorr", "lag_s")]
        cells.append(_cell(metrics, f"{base}/mean/concordance_percent", 1))
        cells.append(_cell(metrics, f"{base}/compute_time_s", 3))
        for j in joints:
            cells.append(_cell(metrics, f"{base}/peak_contact/{j}/peak_percent_bw", 0))
        rows.append("<tr>" + "".join(cells) + "</tr>")
    return f"<div class='scroll'><table id='comparison'>{head}{''.join(rows)}</table></div>"


def _peak_table(metrics) -> str:
    joints = _contact_joints(metrics)
    methods = [m for m in _method_names(metrics) if _get(metrics, f"methods/{m}/peak_contact")]
    head = ("<tr><th class='l' rowspan=2>method</th>" + "".join(
        f"<th colspan=2 title='{html.escape(j)}'>{html.escape(j.split('_on_')[0])}</th>" for j in joints)
        + "</tr><tr>" + "<th>N</th><th>%BW</th>" * len(joints) + "</tr>")
    rows = [f"<tr><td class='l'><b>{html.escape(m)}</b></td>" + "".join(
        _cell(metrics, f"methods/{m}/peak_contact/{j}/{k}", 0) for j in joints for k in ("peak_N", "peak_percent_bw"))
        + "</tr>" for m in methods]
    return ("<h3>Peak resultant contact force per joint (whole trial)</h3><div class='scroll'><table id='peak-contact'>"
            f"{head}{''.join(rows)}</table></div>")


def _messages_table(content) -> str:
    rows = "".join(
        f"<tr><td class='l'><b>{html.escape(r.method)}</b></td><td>{_status(r.status)}</td>"
        f"<td class='msg'>{html.escape(r.message) or '—'}</td></tr>" for r in content.methods)
    return f"<table id='messages'><tr><th class='l'>method</th><th>status</th><th class='l'>solver message</th></tr>{rows}</table>"


def _emg_muscles(metrics) -> list[str]:
    out: list[str] = []
    for e in (_get(metrics, "methods", {}) or {}).values():
        out += [m for m in (e.get("muscles") or {}) if m not in out]
    return out


def _muscle_table(metrics, key: str, digits: int, title: str, table_id: str) -> str:
    muscles = _emg_muscles(metrics)
    methods = [m for m in _method_names(metrics) if _get(metrics, f"methods/{m}/muscles")]
    head = "<tr><th class='l'>muscle</th>" + "".join(f"<th>{html.escape(m)}</th>" for m in methods) + "</tr>"
    rows = []
    for mu in muscles:
        rows.append(f"<tr><td class='l'>{html.escape(mu)}</td>"
                    + "".join(_cell(metrics, f"methods/{m}/muscles/{mu}/{key}", digits) for m in methods) + "</tr>")
    return f"<h3>{title}</h3><div class='scroll'><table id='{table_id}'>{head}{''.join(rows)}</table></div>"


def _moment_table(metrics) -> str:
    methods = [m for m in _method_names(metrics) if _get(metrics, f"methods/{m}/moments")]
    coords: list[str] = []
    for m in methods:
        coords += [c for c in _get(metrics, f"methods/{m}/moments") if c not in coords]
    if not coords:
        return ""
    unit = {c: next(_get(metrics, f"methods/{m}/moments/{c}/unit") for m in methods
                    if _get(metrics, f"methods/{m}/moments/{c}")) for c in coords}
    head = ("<tr><th class='l' rowspan=2>method</th>"
            + "".join(f"<th colspan=2>{html.escape(c)} ({html.escape(str(unit[c]).replace('*', '·'))})</th>"
                      for c in coords) + "</tr><tr>" + "<th>RMS(ID − muscles)</th><th>peak |reserve|</th>" * len(coords) + "</tr>")
    rows = []
    for m in methods:
        rows.append(f"<tr><td class='l'><b>{html.escape(m)}</b></td>" + "".join(
            _cell(metrics, f"methods/{m}/moments/{c}/{k}", 2) for c in coords
            for k in ("rms_id_minus_muscles", "peak_abs_reserve")) + "</tr>")
    return ("<h3>Moment balance per coordinate (N·m or N, not per kg)</h3>"
            f"<div class='scroll'><table id='moments'>{head}{''.join(rows)}</table></div>")


def _reference_table(metrics) -> str:
    rows = []
    for m in _method_names(metrics):
        base = f"methods/{m}/contact_vs_reference"
        e = _get(metrics, base)
        if not e:
            continue
        if "error" in e:
            rows.append(f"<tr><td class='l'>{html.escape(m)}</td><td class='msg' colspan=5>{html.escape(e['error'])}</td></tr>")
            continue
        rows.append(f"<tr><td class='l'>{html.escape(m)}</td>" + _cell(metrics, f"{base}/r")
                    + _cell(metrics, f"{base}/rmse_N", 0) + _cell(metrics, f"{base}/rmse_percent_bw", 1)
                    + _cell(metrics, f"{base}/error_at_measured_peak_percent", 1) + "</tr>")
    if not rows:
        return ""
    return ("<h3>Contact force vs measured</h3><table id='reference'><tr><th class='l'>method</th><th>r</th>"
            "<th>RMSE (N)</th><th>RMSE (%BW)</th><th>error at measured peak (%)</th></tr>" + "".join(rows) + "</table>")


def _flags(content, metrics) -> str:
    f = _get(metrics, "flags", {}) or {}
    rules = f.get("rules", {})
    if content.flags:
        items = "".join(f"<li data-flag='{html.escape(x.id)}'>{html.escape(x.message)}</li>" for x in content.flags)
        box = (f"<div class='note warn flags' id='flags'><b>{len(content.flags)} plausibility flag(s)</b> "
               f"(thresholds and sources below and in docs/report.md):<ul style='margin:4px 0'>{items}</ul></div>")
    else:
        box = "<div class='note' id='flags'><b>No plausibility flag raised</b> by the checks below.</div>"
    raised = {x.id for x in content.flags}
    rows = []
    for rid, r in rules.items():
        if rid in raised:
            state = "<span class='status-failed'>raised</span>"
        elif rid in f.get("checked", []):
            state = "<span class='status-ok'>passed</span>"
        else:
            state = f"not checked: {html.escape(str(f.get('not_checked', {}).get(rid, '')))}"
        thr = "per joint" if r.get("threshold") is None else f"{format_value(r['threshold'], 3)} {html.escape(r['unit'])}"
        rows.append(f"<tr><td class='l'>{html.escape(rid)}</td><td class='l'>{state}</td><td>{thr}</td>"
                    f"<td class='l'>{html.escape(r['definition'])}</td><td class='l'>{html.escape(r['source'])}</td></tr>")
    table = ("<details><summary>Plausibility checks: thresholds and sources</summary><table class='checks' id='checks'>"
             "<tr><th class='l'>check</th><th class='l'>result</th><th>threshold</th><th class='l'>definition</th>"
             "<th class='l'>source</th></tr>" + "".join(rows) + "</table></details>")
    return box + table


def _gait(content, metrics) -> str:
    src = next((s["parameters"].get("source") for s in metrics.get("provenance", []) if s.get("step") == "gait_events"),
               None) or _get(metrics, "gait/events_source")
    rows = []
    for s in content.sides:
        cyc = "; ".join(f"{a:.3f}–{b:.3f} s" + (f" (foot off {100 * (fo - a) / (b - a):.0f} %)" if fo is not None else "")
                        for a, b, fo in s.cycles) or "none complete"
        st = ", ".join(f"{a:.3f}–{b:.3f} s" for a, b in s.stance) or "—"
        fo = "—" if s.foot_off_percent is None else f"{s.foot_off_percent:.1f} %"
        rows.append(f"<tr data-side='{s.side}' data-stance='{';'.join(f'{a:.4f}-{b:.4f}' for a, b in s.stance)}'>"
                    f"<td class='l'>{s.side.lower()}</td><td class='l'>{html.escape(cyc)}</td><td class='l'>{st}</td>"
                    f"<td>{fo}</td></tr>")
    return ("<h2 id='gait'>Gait cycles</h2>"
            f"<p class='note'>Analysed side: <b>{html.escape(', '.join(s.side.lower() for s in content.sides))}</b> — "
            f"{html.escape(content.side_rule)}. Events: {html.escape(str(src or 'none'))}.</p>"
            "<table id='cycles' style='width:auto'><tr><th class='l'>side</th><th class='l'>complete cycles</th>"
            "<th class='l'>stance (shaded)</th><th>mean foot off</th></tr>" + "".join(rows) + "</table>")


def _provenance(metrics) -> str:
    vers = metrics.get("versions", {})
    vrows = "".join(f"<tr><td class='l'>{html.escape(k)}</td><td class='l'>{html.escape(str(v))}</td></tr>"
                    for k, v in vers.items())
    steps = []
    for i, s in enumerate(metrics.get("provenance", []), 1):
        params = json.dumps(s.get("parameters", {}), indent=1, default=str)
        steps.append(f"<details><summary>{i}. {html.escape(s['step'])}</summary><pre>{html.escape(params)}</pre></details>")
    times = "".join(f"<tr><td class='l'>{html.escape(k)}</td><td>{v:.3f}</td></tr>"
                    for k, v in metrics.get("stage_seconds", {}).items())
    cfg = html.escape(json.dumps(metrics.get("config", {}), indent=1))
    return (f"<h3>Software</h3><table id='versions' style='width:auto'>{vrows}</table>"
            f"<h3>Processing steps (in order, with every parameter)</h3>{''.join(steps)}"
            f"<h3>Run configuration</h3><pre>{cfg}</pre>"
            f"<h3>Wall-clock time per stage (s)</h3><table style='width:auto'>{times}</table>")


def _section(content, sec) -> list[str]:
    from .figures import panels_figure

    stance = {s.side: s.stance for s in content.sides}
    foot_off = {s.side: s.foot_off_percent for s in content.sides}
    ncols = 4 if sec.id == "activations" else 3
    methods = [m.method for m in content.methods]
    parts = [f"<h2 id='{sec.id}'>{html.escape(sec.title)}</h2>"]
    parts += [f"<p class='note'>{html.escape(n)}</p>" for n in sec.notes]
    side_txt = "; ".join(f"{s.side.lower()}: " + (", ".join(f"{a:.2f}–{b:.2f} s" for a, b in s.stance) or "none")
                         for s in content.sides)
    fig = panels_figure(sec.panels, x="time", stance=stance, ncols=ncols, xlim=content.span, methods=methods)
    parts.append(_img(fig, f"{sec.title} against time", html.escape(sec.caption) + f" Against time; shaded: stance "
                      f"of the panel's side ({html.escape(side_txt)}).", "time"))
    with_cycles = [p for p in sec.panels if any(t.cycle is not None for t in p.traces)]
    if with_cycles:
        n = {s.side: len(s.cycles) for s in content.sides}
        txt = "; ".join(f"{s.side.lower()}: {n[s.side]} cycle(s), stance 0–"
                        + ("?" if s.foot_off_percent is None else f"{s.foot_off_percent:.0f}") + " %"
                        for s in content.sides if n[s.side])
        fig = panels_figure(with_cycles, x="cycle", foot_off=foot_off, ncols=ncols, methods=methods)
        parts.append(_img(fig, f"{sec.title} over the gait cycle", html.escape(sec.caption) + " Over the gait cycle "
                          f"of the panel's side (0–100 %, foot strike to foot strike): mean (line) ± SD (band) over "
                          f"every complete cycle ({html.escape(txt)}); shaded: stance, 0 % to the mean foot off.",
                          "gait-cycle"))
    else:
        parts.append("<p class='note'>No complete gait cycle of the analysed side in the trial: no gait-cycle plot "
                     "(two foot strikes of the side are needed).</p>")
    return parts


def render_report(content) -> str:
    """The report of a :class:`~myoforce.report.content.ReportContent` as one HTML string."""
    from .figures import plot_compute_time, plot_metric_matrix

    metrics = content.metrics
    parts = []
    now = _dt.datetime.now(_dt.timezone.utc).strftime("%Y-%m-%d %H:%M UTC")
    version = html.escape(str(_get(metrics, "versions/myoforce", "")))
    parts.append(f"<header><h1>{html.escape(content.title)}</h1><div class='sub'>"
                 f"trial: {html.escape(content.trial_source)} · model: {html.escape(Path(content.model_path).name)} · "
                 f"{len(content.methods)} methods · {html.escape(content.origin)} · generated {now} · myoforce {version}"
                 f"</div></header><main>")
    nav = [("summary", "Summary"), ("gait", "Gait cycles")] + [(s.id, s.title) for s in content.sections]
    nav += [("timing", "Compute time"), ("provenance", "Provenance")]
    parts.append("<nav>" + "".join(f"<a href='#{i}'>{html.escape(t)}</a>" for i, t in nav) + "</nav>")
    # ---------------------------------------------------------------- summary
    parts.append("<h2 id='summary'>Summary</h2>")
    for note in content.notes:
        parts.append(f"<p class='note'>{html.escape(note)}</p>")
    parts.append(_flags(content, metrics))
    failed = [r for r in content.methods if r.status == "failed"]
    if failed:
        items = "".join(f"<li><b>{html.escape(r.method)}</b>: {html.escape(r.message)}</li>" for r in failed)
        parts.append(f"<div class='note warn' id='failed'><b>{len(failed)} of {len(content.methods)} methods failed</b> "
                     f"({html.escape(', '.join(r.method for r in failed))}):<ul style='margin:4px 0'>{items}</ul></div>")
    if content.methods:
        parts.append(_comparison_table(content, metrics))
        s = metrics.get("settings", {})
        if s and s.get("metric_rate_hz"):
            parts.append(f"<p class='note'>r: Pearson correlation of activation and EMG envelope; max xcorr: maximum "
                         f"normalized cross-correlation within ±{s['max_lag_s'] * 1000:.0f} ms and its lag (positive: "
                         f"activation lags EMG); on/off: % of frames where both are on or both off (threshold "
                         f"{s['onoff_threshold']:.0%} of each signal's own peak). Computed on the "
                         f"{s['metric_rate_hz']:.0f} Hz frames of the whole trial over {len(_emg_muscles(metrics))} "
                         f"muscles with EMG. Compute time: building and solving the method (wall clock)."
                         + (f" Body weight {s['body_weight_N']:.0f} N." if s.get("body_weight_N") else "") + "</p>")
        parts.append("<details><summary>Solver messages of every method</summary>" + _messages_table(content) + "</details>")
    parts.append(_gait(content, metrics))
    # ---------------------------------------------------------------- sections
    for sec in content.sections:
        parts += _section(content, sec)
        if sec.id == "activations":
            muscles = _emg_muscles(metrics)
            methods = [m for m in _method_names(metrics) if _get(metrics, f"methods/{m}/muscles")]
            if muscles and methods:
                for key, label, tid in (("r", "Pearson r", "r"), ("xcorr", "max cross-correlation", "xcorr")):
                    vals = np.array([[_get(metrics, f"methods/{m}/muscles/{mu}/{key}") for mu in muscles]
                                     for m in methods], dtype=float)
                    ax = plot_metric_matrix(vals, methods, muscles, label=f"{label} (1)")
                    parts.append(_img(ax.figure, f"{label} per muscle and method", f"{label} between activation and "
                                      "EMG envelope (whole trial), per muscle (columns) and method (rows).", "muscle"))
                lag = _get(metrics, "settings/max_lag_s", 0.15) * 1000
                parts.append("<details><summary>Per-muscle tables: r, max cross-correlation, its lag, on/off "
                             "concordance</summary>")
                parts.append(_muscle_table(metrics, "r", 3, "Pearson r", "muscle-r"))
                parts.append(_muscle_table(metrics, "xcorr", 3, f"Max cross-correlation within ±{lag:.0f} ms",
                                           "muscle-xcorr"))
                parts.append(_muscle_table(metrics, "lag_s", 3, "Lag of the max cross-correlation (s)", "muscle-lag"))
                parts.append(_muscle_table(metrics, "concordance_percent", 1, "On/off concordance (%)",
                                           "muscle-concordance"))
                parts.append("</details>")
            else:
                parts.append("<p class='note'>No EMG channel is mapped to a model muscle (see [emg.mapping] in "
                             "docs/config.md), or no method produced a solution: no EMG metrics.</p>")
        elif sec.id == "moments":
            parts.append(_moment_table(metrics))
        elif sec.id == "contact":
            parts.append(_peak_table(metrics))
            parts.append(_reference_table(metrics))
    if not any(s.id == "contact" for s in content.sections):
        msgs = sorted({m["contact_message"] for m in (_get(metrics, "methods", {}) or {}).values()
                       if m.get("contact_message")} or {"no contact forces"})
        parts.append("<h2 id='contact'>Joint contact forces</h2>"
                     f"<div class='note warn'><b>No contact forces.</b> {html.escape(' / '.join(msgs))}</div>")
    # ---------------------------------------------------------------- timing
    parts.append("<h2 id='timing'>Compute time</h2>")
    if content.methods:
        ax = plot_compute_time([r.method for r in content.methods], [r.seconds for r in content.methods],
                               [r.status for r in content.methods])
        parts.append(_img(ax.figure, "compute time per method", "Wall-clock time of each method on this trial "
                          "(hatched: failed; the time until it failed).", "seconds"))
    # ---------------------------------------------------------------- provenance
    parts.append("<h2 id='provenance'>Provenance</h2>")
    parts.append(_provenance(metrics))
    parts.append("<footer>Every number in these tables is in metrics.json next to this file (cells carry its key). "
                 "Activations, forces and contact forces of each method are in &lt;method&gt;/*.sto (OpenSim storage, "
                 "units in the header).</footer></main>")
    return ("<!DOCTYPE html><html lang='en'><head><meta charset='utf-8'>"
            "<meta name='viewport' content='width=device-width, initial-scale=1'>"
            f"<title>myoforce report — {html.escape(content.trial_source)}</title><style>{_CSS}</style></head><body>"
            + "".join(parts) + f"<script>{_SCRIPT}</script></body></html>")


def write_report(path, content) -> Path:
    """Render the report and write it atomically to ``path``."""
    from ..io.atomic import atomic_write

    path = Path(path)
    text = render_report(content)
    with atomic_write(path) as fh:
        fh.write(text)
    return path
