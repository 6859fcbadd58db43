"""Numbers of the method-comparison report: muscle-generated moments, joint resultants, metrics."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ..data import JointMoments, MusculotendonGeometry, TimeSeries
from .config import RunConfig

__all__ = ["coordinate_units", "compute_metrics"]


def coordinate_units(moments: JointMoments, coordinates) -> list[str]:
    """Units of ``coordinates`` among the ID channels (N*m when absent)."""
    labels = moments.moments.labels
    return [moments.moments.unit(c) if c in labels else "N*m" for c in coordinates]


# --------------------------------------------------------------------------------------- metrics
def _num(x) -> float | None:
    x = float(x)
    return x if math.isfinite(x) else None


def compute_metrics(methods, emg: TimeSeries | None, geometry, moments: JointMoments | None, config: RunConfig,
                    body_weight: float | None, reference: TimeSeries | None = None) -> dict:
    """Every number of the report's tables (pure NumPy; see ``docs/report.md`` for definitions).

    Per method: status, frames solved, compute time; per mapped muscle Pearson r, maximum
    normalized cross-correlation within ±``max_lag_s`` and its lag, on/off concordance (%) between
    activation and EMG envelope, and their means over muscles; per coordinate the RMS of the
    inverse-dynamics moment minus the muscle moment and the peak reserve; peak contact forces per
    joint (N and %BW); contact vs reference (r, RMSE, error at the measured peak) when given.
    Without ``geometry`` (a folder of stage outputs reported without a model) RMS(ID - muscles) is
    None; without ``moments`` there is no moment table; without ``body_weight`` no %BW.
    """
    from ..validation.metrics import max_cross_correlation, onoff_concordance, pearson_r, relative_peak_error, rmse

    grid = moments.time if moments is not None else next(
        (r.solution.time for r in methods if r.solution is not None), emg.time if emg is not None else np.zeros(0))
    rate = 1.0 / float(np.mean(np.diff(grid))) if len(grid) > 1 else float("nan")
    out = {"methods": {}}
    for res in methods:
        entry: dict[str, Any] = {"status": res.status, "message": res.message,
                                 "compute_time_s": round(res.seconds, 4)}
        sol = res.solution
        if sol is not None:
            entry["frames_solved"] = int(np.count_nonzero(sol.success))
            entry["n_frames"] = int(sol.n_frames)
            per, acc = {}, {"r": [], "xcorr": [], "lag_s": [], "concordance_percent": []}
            if emg is not None:
                both = (sol.time >= emg.time[0] - 1e-9) & (sol.time <= emg.time[-1] + 1e-9)
                for m in emg.labels:
                    if m not in sol.activations.labels:
                        continue
                    a = sol.activations.channel(m)[both]
                    e = _on(emg, m, sol.time[both])
                    row = {}
                    for key, fn in (("r", lambda: pearson_r(a, e)),
                                    ("xcorr", lambda: max_cross_correlation(a, e, rate, max_lag=config.max_lag_s)),
                                    ("concordance_percent", lambda: onoff_concordance(a, e, threshold=config.onoff_threshold))):
                        try:
                            v = fn()
                        except ValueError:  # constant activation: undefined, reported as None
                            v = None
                        if key == "xcorr":
                            row["xcorr"] = None if v is None else _num(v.value)
                            row["lag_s"] = None if v is None else _num(v.lag)
                        else:
                            row[key] = None if v is None else _num(v)
                    per[m] = row
                    for k in acc:
                        if row[k] is not None:
                            acc[k].append(row[k])
            entry["muscles"] = per
            entry["mean"] = {k: (_num(np.mean(v)) if v else None) for k, v in acc.items()}
            mom = {}
            if moments is not None:
                coords = geometry.coordinates if geometry is not None else tuple(
                    c for c in sol.reserve_moments.labels if c in moments.moments.labels)
                tau_m = (sol.muscle_moments(geometry, coordinate_units(moments, geometry.coordinates))
                         if geometry is not None else None)
                for c in coords:
                    if c not in moments.moments.labels:
                        continue
                    tau_id = _on(moments.moments, c, sol.time)
                    reserve = sol.reserve_moments.channel(c) if c in sol.reserve_moments.labels else np.zeros(1)
                    rms = None if tau_m is None else _num(np.sqrt(np.mean((tau_id - tau_m.channel(c)) ** 2)))
                    mom[c] = {"unit": moments.moments.unit(c), "rms_id_minus_muscles": rms,
                              "peak_abs_id": _num(np.max(np.abs(moments.moments.channel(c)))),
                              "peak_abs_reserve": _num(np.max(np.abs(reserve)))}
            entry["moments"] = mom
        if res.contact is not None:
            entry["contact_status"] = res.contact.status
            entry["contact_message"] = res.contact.message
            if res.contact.contact is not None:
                peaks = {}
                for g, mag in res.contact.contact.resultants.items():
                    peaks[g] = {"peak_N": _num(np.max(mag)),
                                "peak_percent_bw": _num(100 * np.max(mag) / body_weight) if body_weight else None}
                entry["peak_contact"] = peaks
                if reference is not None:
                    entry["contact_vs_reference"] = _reference_metrics(res.contact.contact, reference, config,
                                                                       body_weight, pearson_r, rmse, relative_peak_error)
        out["methods"][res.method] = entry
    out["settings"] = {"max_lag_s": config.max_lag_s, "onoff_threshold": config.onoff_threshold,
                       "metric_rate_hz": _num(rate), "body_weight_N": body_weight}
    return out


def _on(ts: TimeSeries, label: str, time: np.ndarray) -> np.ndarray:
    """Channel ``label`` of ``ts`` on ``time`` (the same frames, or linearly interpolated)."""
    v = ts.channel(label)
    if ts.time.shape == np.shape(time) and np.allclose(ts.time, time, atol=1e-9, rtol=0):
        return v
    return np.interp(time, ts.time, v)


def _reference_metrics(contact, reference, config, body_weight, pearson_r, rmse, relative_peak_error) -> dict:
    mags = contact.resultants
    joint = config.reference_joint
    key = next((g for g in mags if joint and g.startswith(joint + "_on_")), None) if joint else None
    if key is None:
        if len(mags) != 1 and joint is None:
            return {"error": f"set contact.reference_joint to one of {sorted(mags)}"}
        key = key or next(iter(mags), None)
    if key is None:
        return {"error": f"no contact-force group for joint {joint!r}"}
    col = config.reference_column or (reference.labels[0] if reference.n_channels == 1 else None)
    if col is None:
        return {"error": f"set contact.reference_column to one of {list(reference.labels)}"}
    ref = reference.channel(col)
    t = contact.time
    keep = (t >= reference.time[0]) & (t <= reference.time[-1])
    if keep.sum() < 3:
        return {"error": "the reference does not overlap the trial in time"}
    est = mags[key][keep]
    r_i = np.interp(t[keep], reference.time, ref)
    return {"estimate": key, "reference_column": col, "n_frames": int(keep.sum()),
            "r": _num(pearson_r(est, r_i)), "rmse_N": _num(rmse(est, r_i)),
            "rmse_percent_bw": _num(100 * rmse(est, r_i) / body_weight),
            "error_at_measured_peak_percent": _num(relative_peak_error(est, r_i))}
