"""The cohort summary: ``batch_summary.json`` (every trial, nested) and ``batch_summary.csv``.

One CSV row per subject, trial and method (one row with an empty method for a trial that failed
before any method ran). Columns, units in their names::

    subject, trial, trial_status, computed, method, method_status, frames_solved, n_frames,
    compute_time_s, trial_seconds, mean_r, mean_xcorr, mean_lag_s, mean_concordance_percent,
    contact_status, peak_contact_max_percent_bw, peak_contact_joint, error_type, error, folder

``trial_status``: ``ok`` (computed in this run), ``skipped`` (done in an earlier run with the same
record), ``failed``. ``computed``: 1 when computed in this run. The metrics are those of the trial's
``metrics.json`` (docs/report.md). The JSON has, per trial, the method entries of ``metrics.json``
without the per-muscle and per-coordinate detail, the stage times and, for a failed trial, the
error type and message.
"""

from __future__ import annotations

import csv
import io
import json
import time
from pathlib import Path

from .plan import Plan
from .store import trial_record

__all__ = ["summary_rows", "write_summary", "CSV_COLUMNS"]

CSV_COLUMNS = ("subject", "trial", "trial_status", "computed", "method", "method_status", "frames_solved", "n_frames",
               "compute_time_s", "trial_seconds", "mean_r", "mean_xcorr", "mean_lag_s", "mean_concordance_percent",
               "contact_status", "peak_contact_max_percent_bw", "peak_contact_joint", "error_type", "error", "folder")


def summary_rows(plan: Plan, outcomes: dict) -> list[dict]:
    """One row per trial of ``plan``, in manifest order (``outcomes``: what this run computed)."""
    rows = []
    for job in plan.trials:
        res = outcomes.get(job.label)
        row = {"subject": job.subject, "trial": job.trial.name, "side": job.side, "folder": str(job.folder),
               "key": job.key, "computed": res is not None and res["status"] == "ok"}
        if res is not None and res["status"] == "failed":
            row.update(status="failed", error_type=res.get("error_type"), error=res.get("error"),
                       seconds=res.get("seconds"))
            rows.append(row)
            continue
        row["status"] = "ok" if row["computed"] else "skipped"
        record = trial_record(job.folder) or {}
        row["seconds"] = record.get("seconds")
        row["warnings"] = record.get("warnings", [])
        try:
            metrics = json.loads((job.folder / "metrics.json").read_text(encoding="utf-8"))
        except (OSError, ValueError) as exc:  # a finished trial must have it: say so, never hide it
            row.update(status="failed", error_type=type(exc).__name__, error=f"{job.folder}/metrics.json: {exc}")
            rows.append(row)
            continue
        row["methods"] = {m: _method(e) for m, e in metrics.get("methods", {}).items()}
        row["stage_seconds"] = metrics.get("stage_seconds", {})
        row["body_weight_N"] = metrics.get("settings", {}).get("body_weight_N")
        row["notes"] = metrics.get("notes", [])
        if "flags" in metrics:
            row["flags"] = metrics["flags"]
        rows.append(row)
    return rows


def _method(entry: dict) -> dict:
    keep = ("status", "message", "frames_solved", "n_frames", "compute_time_s", "mean", "contact_status",
            "peak_contact", "contact_vs_reference", "flags")
    return {k: entry[k] for k in keep if k in entry}


def _csv_rows(rows: list[dict]):
    for r in rows:
        common = {"subject": r["subject"], "trial": r["trial"], "trial_status": r["status"],
                  "computed": int(bool(r.get("computed"))), "trial_seconds": r.get("seconds"),
                  "error_type": r.get("error_type"), "error": r.get("error"), "folder": r["folder"]}
        methods = r.get("methods") or {}
        if not methods:
            yield common
            continue
        for name, m in methods.items():
            mean = m.get("mean") or {}
            peaks = m.get("peak_contact") or {}
            top = max(peaks.items(), key=lambda kv: kv[1].get("peak_percent_bw") or -1.0, default=(None, {}))
            yield dict(common, method=name, method_status=m.get("status"), frames_solved=m.get("frames_solved"),
                       n_frames=m.get("n_frames"), compute_time_s=m.get("compute_time_s"), mean_r=mean.get("r"),
                       mean_xcorr=mean.get("xcorr"), mean_lag_s=mean.get("lag_s"),
                       mean_concordance_percent=mean.get("concordance_percent"),
                       contact_status=m.get("contact_status"),
                       peak_contact_max_percent_bw=top[1].get("peak_percent_bw"), peak_contact_joint=top[0])


def write_summary(out, manifest, rows: list[dict], *, seconds: float, extra: dict | None = None) -> tuple[Path, Path]:
    """``OUT/batch_summary.csv`` and ``OUT/batch_summary.json``, each written atomically."""
    from ... import __version__
    from ...io.atomic import atomic_write
    from ..outputs import write_json

    out = Path(out)
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=CSV_COLUMNS, extrasaction="ignore", lineterminator="\n")
    w.writeheader()
    for row in _csv_rows(rows):
        w.writerow({k: ("" if row.get(k) is None else row.get(k)) for k in CSV_COLUMNS})
    csv_path = out / "batch_summary.csv"
    with atomic_write(csv_path) as fh:
        fh.write(buf.getvalue())
    counts = {s: sum(r["status"] == s for r in rows) for s in ("ok", "skipped", "failed")}
    doc = {"manifest": manifest.source, "name": manifest.name, "myoforce": __version__,
           "finished": time.strftime("%Y-%m-%dT%H:%M:%S%z"), "wall_seconds": round(seconds, 3),
           "n_trials": len(rows), "counts": counts, **(extra or {}), "trials": rows}
    json_path = write_json(out / "batch_summary.json", doc)
    return csv_path, json_path
