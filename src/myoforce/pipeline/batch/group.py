"""The group report's numbers, from the finished trial folders (:class:`myoforce.report.group.GroupContent`).

Gait cycles: foot strike to the next foot strike of one side (``myoforce.signal.cycles``), from the
events each trial recorded in ``metrics.json`` (the C3D's merged with those detected on the force
plates). A channel named ``*_l`` is cut into left cycles, any other into right cycles; a subject's
``side`` keeps only the channels of that side (and those of no side). Every cycle is time-normalized
to 101 samples (0-100 %, linear interpolation) and the mean ± SD is over all cycles of all trials of
all subjects, each cycle counting once (a trial without a complete cycle adds none, and says so in
the trial table). Frames a method did not solve (solution.json ``success``) are left out of its
curves (NaN, then ``nanmean``).

Moments are the inverse-dynamics ``joint_moments.sto`` divided by the body mass (body weight of
metrics.json / g); contact forces the resultant of each joint's force columns in
``<method>/contact_forces.sto`` divided by the body weight. The per-subject table averages each
trial's metrics over the subject's trials. Plausibility flags: whatever ``flags`` a trial's
metrics.json carries (top level or per method), shown as recorded.
"""

from __future__ import annotations

import json
import warnings
from collections import defaultdict
from pathlib import Path

import numpy as np

from ..config import GRAVITY
from ..run import _safe

__all__ = ["group_content", "write_group_report"]

_MAIN_JOINTS = ("hip", "knee", "walker_knee", "ankle")


def _side(channel: str) -> str:
    return "Left" if channel.endswith("_l") else "Right"


def _keep(channel: str, side: str | None) -> bool:
    if side in (None, "both"):
        return True
    if channel.endswith(("_l", "_r")):
        return channel.endswith("_" + side)
    return True


def _events(metrics: dict):
    from ...data import Events

    ev = metrics.get("events") or []
    return Events([e["time_s"] for e in ev], [e["label"] for e in ev], [e["side"] for e in ev])


def _cycles_of(ts, events, channel_side: str):
    from ...signal.cycles import normalize_cycles

    return normalize_cycles(ts, events, channel_side)


def _curves(ts, events, side, acc: dict, subject: str, scale: float = 1.0, mask=None) -> int:
    """Add every complete cycle of each channel of ``ts`` to ``acc[channel]``; returns the cycles."""
    if ts is None:
        return 0
    values = np.array(ts.values, dtype=float)
    if mask is not None and mask.shape == (values.shape[0],):  # frames the method did not solve
        values[~mask] = np.nan
    values = values * scale
    ts = ts.with_values(values)
    n = 0
    for j, ch in enumerate(ts.labels):
        if not _keep(ch, side):
            continue
        one = ts.select([ch])
        cycles = _cycles_of(one, events, _side(ch))
        for c in cycles:
            acc[ch].append((subject, c.values[:, 0]))
        n = max(n, len(cycles))
    return n


def _bands(acc: dict, unit: str) -> dict:
    from ...report.group import CycleBand

    out = {}
    for ch, items in acc.items():
        arr = np.array([v for _, v in items])
        if arr.size == 0:
            continue
        with warnings.catch_warnings():  # a frame unsolved in every cycle: NaN, not a warning
            warnings.simplefilter("ignore", RuntimeWarning)
            mean = np.nanmean(arr, axis=0)
            sd = np.nanstd(arr, axis=0, ddof=1) if arr.shape[0] > 1 else np.zeros(arr.shape[1])
        out[ch] = CycleBand(mean, np.nan_to_num(sd), arr.shape[0], len({s for s, _ in items}), unit)
    return out


def _read(path: Path):
    from ...io.sto import read_sto

    return read_sto(path, rotational=()) if path.is_file() else None


def _contact(path: Path, body_weight: float):
    """Resultant force per joint (``<joint>_on_<body>_in_<frame>``), in BW, as one TimeSeries."""
    from ...data import TimeSeries

    ts = _read(path)
    if ts is None:
        return None
    roots = [lab[:-3] for lab in ts.labels if lab.endswith("_fx")]
    main = [r for r in roots if r.split("_on_")[0].removesuffix("_r").removesuffix("_l") in _MAIN_JOINTS] or roots
    cols = [np.linalg.norm(ts.select([f"{r}_f{a}" for a in "xyz"]).values, axis=1) / body_weight for r in main]
    labels = [r.split("_on_")[0] for r in main]
    return TimeSeries(ts.time, np.column_stack(cols), labels, "BW", name="contact resultants")


def group_content(manifest, rows: list[dict]):
    """The :class:`~myoforce.report.group.GroupContent` of a batch's summary rows."""
    from ...report.group import GroupContent, MethodGroup, SubjectRow
    from ...signal.cycles import N_CYCLE_SAMPLES

    side_of = {s.name: s.side for s in manifest.subjects}
    methods: list[str] = []
    moments = defaultdict(list)
    act = defaultdict(lambda: defaultdict(list))
    emg = defaultdict(lambda: defaultdict(list))
    contact = defaultdict(lambda: defaultdict(list))
    per_subject = defaultdict(lambda: defaultdict(list))   # (subject, method) -> column -> values
    cycles_of_subject = defaultdict(int)
    trials, flags, notes = [], [], []
    moment_units = {}
    for row in rows:
        entry = {"subject": row["subject"], "trial": row["trial"],
                 "status": "failed" if row["status"] == "failed" else "done",
                 "error_type": row.get("error_type"), "error": row.get("error"), "n_cycles": 0}
        trials.append(entry)
        if row["status"] == "failed":
            continue
        folder = Path(row["folder"])
        metrics = json.loads((folder / "metrics.json").read_text(encoding="utf-8"))
        side = side_of.get(row["subject"])
        events = _events(metrics)
        bw = float(metrics["settings"]["body_weight_N"])
        mass = bw / GRAVITY
        jm = _read(folder / "joint_moments.sto")
        n = _curves(jm, events, side, moments, row["subject"], 1.0 / mass)
        if jm is not None:
            moment_units.update({lab: f"{u}/kg" for lab, u in zip(jm.labels, jm.units)})
        env = _read(folder / "emg_envelopes.sto")
        for f in _flags(metrics, row):
            flags.append(f)
        for m, e in metrics.get("methods", {}).items():
            if m not in methods:
                methods.append(m)
            mdir = folder / _safe(m)
            mask = _success(mdir / "solution.json")
            a = _read(mdir / "activations.sto")
            if a is not None and env is not None:
                a = a.select([c for c in env.labels if c in a.labels])
                _curves(a, events, side, act[m], row["subject"], mask=mask)
                _curves(env, events, side, emg[m], row["subject"])
            c = _contact(mdir / "contact_forces.sto", bw)
            _curves(c, events, side, contact[m], row["subject"], mask=mask)
            vals = per_subject[(row["subject"], m)]
            mean = e.get("mean") or {}
            vals["_trials"].append(1)
            vals["_cycles"].append(n)
            if e.get("n_frames"):
                vals["_solved"].append(100.0 * e.get("frames_solved", 0) / e["n_frames"])
            for k in ("r", "xcorr", "concordance_percent"):
                vals[k].append(mean.get(k))
            for g, pk in (e.get("peak_contact") or {}).items():
                if _keep(g.split("_on_")[0], side):  # the analysed side's joints (and those of no side)
                    vals["peak:" + g.split("_on_")[0]].append(pk.get("peak_percent_bw"))
            vals["compute_time_s"].append(e.get("compute_time_s"))
        entry["n_cycles"] = n
        cycles_of_subject[row["subject"]] += n
        if n == 0:
            notes.append(f"{row['subject']}/{row['trial']}: no complete gait cycle of the analysed side in its "
                         "events; its curves are not in the group means (its metrics are in the tables).")
    groups = [MethodGroup(m, _bands(act[m], "1"), _bands(emg[m], "1"), _bands(contact[m], "BW")) for m in methods]
    moments_b = _bands(moments, "")
    for c, b in list(moments_b.items()):
        moments_b[c] = type(b)(b.mean, b.sd, b.n_cycles, b.n_subjects, moment_units.get(c, ""))
    peak_cols = sorted({k for v in per_subject.values() for k in v if k.startswith("peak:")})
    columns = [("r", "mean r"), ("xcorr", "mean xcorr"), ("concordance_percent", "on/off (%)")]
    columns += [(k, f"peak {k[5:]} (%BW)") for k in peak_cols] + [("compute_time_s", "compute time (s)")]
    subject_rows = []
    for (subject, m), vals in per_subject.items():
        stats = {k: _mean_sd(vals.get(k, [])) for k, _ in columns}
        solved = _mean_sd(vals.get("_solved", []))[0]
        subject_rows.append(SubjectRow(subject, m, len(vals["_trials"]), int(sum(vals["_cycles"])), solved, stats))
    subject_rows.sort(key=lambda r: (r.subject, methods.index(r.method)))
    title = manifest.name or Path(manifest.source).name
    notes.insert(0, "Mean ± SD over every complete gait cycle of every trial of every subject (each cycle counts "
                    "once); channels of the left side are cut into left cycles, the others into right cycles.")
    return GroupContent(title, np.linspace(0.0, 100.0, N_CYCLE_SAMPLES), moments_b, groups, subject_rows, columns,
                        trials, flags, notes)


def _mean_sd(values) -> tuple[float | None, float | None]:
    v = np.array([x for x in values if x is not None], dtype=float)
    if v.size == 0:
        return None, None
    return float(np.mean(v)), (float(np.std(v, ddof=1)) if v.size > 1 else None)


def _success(path: Path):
    try:
        s = json.loads(path.read_text(encoding="utf-8")).get("success")
    except (OSError, ValueError):
        return None
    return None if s is None else np.asarray(s, dtype=bool)


def _flags(metrics: dict, row: dict) -> list[dict]:
    out = []

    def add(obj, method=None):
        items = obj if isinstance(obj, list) else ([obj] if not isinstance(obj, dict) else
                                                  [{"name": k, **(v if isinstance(v, dict) else {"value": v})}
                                                   for k, v in obj.items()])
        for it in items:
            if isinstance(it, dict) and it.get("flagged") is False:
                continue
            text = it if isinstance(it, str) else ", ".join(f"{k}: {v}" for k, v in it.items())
            out.append({"subject": row["subject"], "trial": row["trial"], "method": method, "text": str(text)})

    if metrics.get("flags"):
        add(metrics["flags"])
    for m, e in (metrics.get("methods") or {}).items():
        if e.get("flags"):
            add(e["flags"], m)
    return out


def write_group_report(out, manifest, rows: list[dict]) -> Path:
    """``OUT/group_report.html`` of the batch (atomically)."""
    from ...report.group import write_group_report as write

    return write(Path(out) / "group_report.html", group_content(manifest, rows))
