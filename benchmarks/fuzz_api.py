"""Run one myoforce reader on one file, as the input fuzz harness does (one process per case).

    python benchmarks/fuzz_api.py read_c3d FILE

prints a one-line JSON summary of what was read (shapes, largest magnitude, time span, whether a
value is non-finite without a declared meaning) and exits 0, or prints the one error line the
``myoforce`` command line would print and exits with its exit status.
"""

from __future__ import annotations

import json
import sys

import numpy as np


def _series(ts):
    if ts is None:
        return None
    v = np.asarray(ts.values, dtype=float)
    finite = v[np.isfinite(v)]
    nan = bool(np.isnan(v).any())
    return {
        "shape": list(v.shape),
        "maxabs": float(np.abs(finite).max()) if finite.size else 0.0,
        "t0": float(ts.time[0]) if ts.n_frames else None,
        "t1": float(ts.time[-1]) if ts.n_frames else None,
        "nan_fraction": float(np.isnan(v).mean()) if v.size else 0.0,
        # non-finite without a declared meaning: an infinite value, or NaN while `missing` is empty
        "nonfinite": bool(np.isinf(v).any() or (nan and not getattr(ts, "missing", ""))),
        "labels": len(ts.labels),
    }


def run(function: str, path: str) -> dict:
    import myoforce.io as mio

    if function == "read_c3d":
        trial = mio.read_c3d(path)
        out = {k: _series(getattr(trial, k)) for k in ("markers", "analogs", "emg")}
        out["plates"] = len(trial.force_plates)
        out["plate_series"] = [_series(p.force) for p in trial.force_plates]
        out["events"] = len(trial.events.times)
        return out
    if function in ("read_trc", "read_sto", "read_analog_csv"):
        return {"series": _series(getattr(mio, function)(path))}
    if function == "load_model":
        from myoforce.model.osim import load_model

        m = load_model(path)
        return {"bodies": len(m.bodies), "coordinates": len(m.coordinates), "muscles": len(m.muscles),
                "mass": m.mass, "nonfinite": not np.isfinite(m.mass)}
    if function == "read_muscle_parameters":
        from myoforce.model.muscle_parameters import read_muscle_parameters

        p = read_muscle_parameters(path)
        values = np.array([getattr(p, f) for f in ("max_isometric_force", "optimal_fiber_length",
                                                    "tendon_slack_length")], dtype=float)
        return {"muscles": len(p.names), "nonfinite": not np.isfinite(values).all()}
    if function == "read_ik_tasks":
        from myoforce.model.ik import read_ik_tasks

        t = read_ik_tasks(path)
        w = list(t.marker_weights.values()) + [x[1] for x in t.coordinate_tasks.values()]
        return {"markers": len(t.marker_weights), "nonfinite": not np.isfinite(np.array(w, dtype=float)).all()}
    if function == "read_actuators_xml":
        from myoforce.solvers import read_actuators_xml

        acts = read_actuators_xml(path)
        return {"actuators": len(acts),
                "nonfinite": not all(np.isfinite(a.optimal_force) for a in acts)}
    raise SystemExit(f"unknown function {function!r}")


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    function, path = argv
    from myoforce.cli import error_line, exit_code, report_warnings

    try:
        with report_warnings(f"api-{function}"):  # one line per warning, as the command line prints them
            summary = run(function, path)
    except Exception as exc:  # the one line the command line would print
        print(error_line(f"api-{function}", exc), file=sys.stderr)
        return exit_code(exc)
    print(json.dumps(summary, allow_nan=True))
    return 0


if __name__ == "__main__":
    sys.exit(main())
